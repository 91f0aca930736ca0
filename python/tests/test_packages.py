"""Robots from ROS description packages (issue 37), on the real vendor meshes.

``example-robot-data`` (installed by the test command) lays out the package
the shared URDFs come from under ``site-packages/cmeel.prefix/share``. The
shared ``ur5_robot.urdf`` and ``panda.urdf`` name their meshes
``package://example-robot-data/...``. delayref must resolve them as
Pinocchio does with the same ``package_dirs`` (its reading is committed in
``data/packages_pinocchio.json``, made by ``scripts/pinocchio_packages.py``)
and through ``AMENT_PREFIX_PATH``, and the dynamics must be Pinocchio's.
"""

import json
import pathlib
import sysconfig
import warnings

import numpy as np
import pytest

import delayref

PINOCCHIO = json.loads((pathlib.Path(__file__).parent / "data" / "packages_pinocchio.json").read_text())


@pytest.fixture(scope="module")
def prefix() -> pathlib.Path:
    p = pathlib.Path(sysconfig.get_paths()["purelib"]) / "cmeel.prefix"
    assert (p / "share" / "example-robot-data" / "package.xml").is_file(), (
        f"example-robot-data is not installed in {p}: the test command installs it"
    )
    return p


def meshes(model, role):
    """(link, file relative to share/) of the model's meshes of one role."""
    return [(link, f) for (link, r, _, f) in model.meshes if r == role]


@pytest.mark.parametrize("robot", ["ur5", "panda"])
def test_the_vendor_meshes_resolve_as_pinocchio_resolves_them(robot, prefix, shared):
    ref = PINOCCHIO["robots"][robot]
    share = prefix / "share"
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        model = delayref.Model.from_urdf(shared / "robots" / ref["urdf"], package_dirs=[share],
                                         require_meshes=True)
    for role in ["collision", "visual"]:
        ours = [(link, str(pathlib.Path(f).resolve().relative_to(share.resolve())))
                for (link, f) in meshes(model, role)]
        theirs = [(g["link"], g["mesh"]) for g in ref[role] if g["mesh"]]
        assert ours == theirs, role
    if robot == "ur5":
        stl = [f for (_, f) in meshes(model, "collision") if str(f).endswith(".stl")]
        assert len(stl) == 7
    assert model.joint_names == ref["joint_names"]
    for s in ref["samples"]:
        q, v, a = (np.array(s[k]) for k in "qva")
        np.testing.assert_allclose(delayref.rnea(model, q, v, a), s["tau"], rtol=0, atol=1e-9)
        np.testing.assert_allclose(delayref.crba(model, q), s["M"], rtol=0, atol=1e-9)
        np.testing.assert_allclose(delayref.gravity_torques(model, q), s["g"], rtol=0, atol=1e-9)


def test_ament_prefix_path_resolves_the_shared_urdfs(prefix, shared, monkeypatch):
    monkeypatch.delenv("ROS_PACKAGE_PATH", raising=False)
    monkeypatch.setenv("AMENT_PREFIX_PATH", f"{prefix.parent / 'no_such_prefix'}:{prefix}")
    for file in ["ur5_robot.urdf", "panda.urdf"]:
        with warnings.catch_warnings():
            warnings.simplefilter("error")
            model = delayref.Model.from_urdf(shared / "robots" / file)
        files = [f for (_, _, _, f) in model.meshes]
        assert files and all(f is not None and str(f).startswith(str(prefix)) for f in files), file


def test_a_mesh_not_found_is_a_warning_naming_the_places_searched(shared, tmp_path, monkeypatch):
    monkeypatch.delenv("ROS_PACKAGE_PATH", raising=False)
    monkeypatch.delenv("AMENT_PREFIX_PATH", raising=False)
    with pytest.warns(UserWarning) as caught:
        model = delayref.Model.from_urdf(shared / "robots" / "ur5_robot.urdf", package_dirs=tmp_path)
    texts = [str(w.message) for w in caught]
    # 7 collision and 7 visual meshes, each named with where it was looked for.
    assert len(texts) == 14
    forearm = [t for t in texts if t.startswith("link 'forearm_link': collision mesh 'package://")]
    assert len(forearm) == 1, texts
    assert f"package directory: {tmp_path}/example-robot-data/robots/ur_description" in forearm[0]
    assert all(f is None for (_, _, _, f) in model.meshes)
    with pytest.raises(delayref.ModelError, match="base_link': collision mesh"):
        delayref.Model.from_urdf(shared / "robots" / "ur5_robot.urdf", package_dirs=[tmp_path],
                                 require_meshes=True)
    with pytest.raises(TypeError, match="package_dirs"):
        delayref.Model.from_urdf(shared / "robots" / "ur5_robot.urdf", package_dirs=3)


def _icosphere(radius, levels):
    """Vertices on the sphere and outward triangles (as tests/common/meshes.rs)."""
    t = (1.0 + 5.0 ** 0.5) / 2.0
    v = [np.array(p, dtype=float) / np.linalg.norm(p) for p in [
        (-1, t, 0), (1, t, 0), (-1, -t, 0), (1, -t, 0), (0, -1, t), (0, 1, t),
        (0, -1, -t), (0, 1, -t), (t, 0, -1), (t, 0, 1), (-t, 0, -1), (-t, 0, 1)]]
    f = [(0, 11, 5), (0, 5, 1), (0, 1, 7), (0, 7, 10), (0, 10, 11), (1, 5, 9), (5, 11, 4),
         (11, 10, 2), (10, 7, 6), (7, 1, 8), (3, 9, 4), (3, 4, 2), (3, 2, 6), (3, 6, 8),
         (3, 8, 9), (4, 9, 5), (2, 4, 11), (6, 2, 10), (8, 6, 7), (9, 8, 1)]
    for _ in range(levels):
        mid, nxt = {}, []

        def m(a, b):
            key = (min(a, b), max(a, b))
            if key not in mid:
                p = v[a] + v[b]
                v.append(p / np.linalg.norm(p))
                mid[key] = len(v) - 1
            return mid[key]
        for a, b, c in f:
            ab, bc, ca = m(a, b), m(b, c), m(c, a)
            nxt += [(a, ab, ca), (b, bc, ab), (c, ca, bc), (ab, bc, ca)]
        f = nxt
    return np.array(v) * radius, f


def cart_package(root: pathlib.Path):
    """The paper's cart as a ROS package: its 0.2 m box as STL and its 1 cm
    tool sphere as an OBJ icosphere (1280 triangles), named by package://
    from a URDF outside the package. Returns (URDF, the package's folder)."""
    pkg = root / "cart_description"
    (pkg / "meshes").mkdir(parents=True)
    (pkg / "package.xml").write_text('<package format="3"><name>cart_description</name></package>\n')
    import struct
    corners = [np.array([sx, sy, sz]) * 0.1 for sz in (-1, 1) for sy in (-1, 1) for sx in (-1, 1)]
    quads = [(0, 4, 6, 2), (1, 3, 7, 5), (0, 1, 5, 4), (2, 6, 7, 3), (0, 2, 3, 1), (4, 5, 7, 6)]
    tris = [t for q in quads for t in ((q[0], q[1], q[2]), (q[0], q[2], q[3]))]
    stl = bytearray(80) + struct.pack("<I", len(tris))
    for t in tris:
        stl += struct.pack("<3f", 0, 0, 0) + b"".join(struct.pack("<3f", *corners[i]) for i in t) + b"\0\0"
    (pkg / "meshes" / "cart.stl").write_bytes(bytes(stl))
    v, f = _icosphere(0.01, 3)
    obj = "".join(f"v {float(a)!r} {float(b)!r} {float(c)!r}\n" for a, b, c in v) + "".join(f"f {a + 1} {b + 1} {c + 1}\n" for a, b, c in f)
    (pkg / "meshes" / "tool.obj").write_text(obj)
    paper = (pathlib.Path(__file__).resolve().parents[2] / "robots" / "paper_sdof.urdf").read_text()
    urdf_text = paper.replace('<box size="0.2 0.2 0.2"/>', '<mesh filename="package://cart_description/meshes/cart.stl"/>')
    urdf_text = urdf_text.replace('<sphere radius="0.01"/>', '<mesh filename="package://cart_description/meshes/tool.obj"/>')
    assert urdf_text.count("package://") == 2
    urdf = root / "cart.urdf"
    urdf.write_text(urdf_text)
    return urdf, pkg


def test_read_mesh_gives_delayrefs_vertices_and_refuses_a_bad_file(tmp_path):
    _, pkg = cart_package(tmp_path)
    v, f = delayref.read_mesh(pkg / "meshes" / "tool.obj", [2.0])
    assert v.shape == (642, 3) and f.shape == (1280, 3)
    np.testing.assert_allclose(np.linalg.norm(v, axis=1), 0.02, rtol=1e-6)
    (tmp_path / "bad.stl").write_bytes(b"")
    with pytest.raises(ValueError, match="bad.stl"):
        delayref.read_mesh(tmp_path / "bad.stl")
    with pytest.raises(ValueError, match="scale"):
        delayref.read_mesh(pkg / "meshes" / "tool.obj", [1.0, 2.0])


def test_mujoco_touches_with_the_packages_mesh_tool_as_delayref_does(tmp_path):
    import delayref.mujoco as dm
    import mujoco

    urdf, pkg = cart_package(tmp_path)
    paper = (pathlib.Path(__file__).resolve().parents[2] / "scenarios" / "paper_sdof.toml").read_text()
    text = paper.replace('urdf = "../robots/paper_sdof.urdf"', f'urdf = "cart.urdf"\npackages = {{ cart_description = "{pkg.name}" }}')
    s = delayref.Scenario.from_toml(text, base_dir=tmp_path)
    mesh = int(mujoco.mjtGeom.mjGEOM_MESH)
    plant = dm.build(s)
    tool = [g for g in range(plant.model.ngeom) if plant.model.geom_bodyid[g] == plant.tool_body
            and plant.model.geom_type[g] == mesh]
    assert len(tool) == 1 and plant.model.geom_contype[tool[0]] != 0, "the tool's mesh collides"
    # With every link in contact (the default) the cart's box mesh comes
    # over too; with the tool's link only, MuJoCo drops a geom that
    # collides with nothing.
    kinds = [int(t) for t in plant.model.geom_type]
    assert kinds.count(mesh) == 2, "the cart's and the tool's meshes"
    only = delayref.Scenario.from_toml(text.replace('tool = "tool"', 'tool = "tool"\ncontact_links = "tool"'), base_dir=tmp_path)
    kinds = [int(t) for t in dm.build(only).model.geom_type]
    assert kinds.count(mesh) == 1, "the tool's mesh alone"
    r, own = dm.cosimulate(s), s.run()
    t = r.signals["t"]
    inside = (t >= 3.05) & (t < 5.99)
    theirs, ours = r.signals["F_surface"][inside], own.signals["F_surface"][inside]
    assert ours.max() > 2.0, "delayref's mesh tool presses"
    df = np.abs(theirs - ours).max()
    print(f"paper rig, mesh tool: peak {theirs.max():.4f} N (MuJoCo) vs {ours.max():.4f} N (delayref), "
          f"largest difference {df:.5f} N")
    assert df < 0.01 * ours.max(), f"force differs by {df:.4f} N"
    worst = np.abs(r.signals["q0"] - own.signals["q0"]).max() / np.abs(own.signals["q0"]).max()
    assert worst < 0.005
