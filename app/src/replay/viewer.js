// delayref's replay viewer: draws the scene that `delayref replay` computed
// (every pose, contact point and normal comes from Rust; no kinematics
// here). World frame: z up, metres, seconds, newtons. Reads the JSON in
// <script id="scene">, uses three.js r147 (vendored, `vendor/three-0.147.0`)
// and its OrbitControls. `window.delayrefReplay` is the test hook; with a
// URL hash `#t=SECONDS` the page renders that time once, without animating,
// and writes the hook's report into the "hook" element for `--dump-dom`.
(function () {
  "use strict";

  const scene = JSON.parse(document.getElementById("scene").textContent);
  const hash = new URLSearchParams(location.hash.slice(1));
  const still = hash.has("t");

  function floats(b64) {
    const bin = atob(b64);
    const bytes = new Uint8Array(bin.length);
    for (let i = 0; i < bin.length; i++) bytes[i] = bin.charCodeAt(i);
    return new Float32Array(bytes.buffer);
  }

  // ---- renderer, camera, lights ---------------------------------------
  const view = document.getElementById("view");
  const renderer = new THREE.WebGLRenderer({ antialias: true, preserveDrawingBuffer: true });
  renderer.setPixelRatio(1);
  renderer.setClearColor(0xf4f5f7);
  view.appendChild(renderer.domElement);
  const world = new THREE.Scene();
  const camera = new THREE.PerspectiveCamera(40, 1, 0.01, 100);
  camera.up.set(0, 0, 1);
  world.add(new THREE.HemisphereLight(0xffffff, 0x8090a0, 0.75));
  const sun = new THREE.DirectionalLight(0xffffff, 0.7);
  sun.position.set(1.5, -2, 3);
  world.add(sun);
  world.add(new THREE.AxesHelper(0.1));

  // ---- the robot's shapes ----------------------------------------------
  const meshes = scene.meshes.map(function (m) {
    const g = new THREE.BufferGeometry();
    g.setAttribute("position", new THREE.BufferAttribute(floats(m.positions), 3));
    g.computeVertexNormals();
    return g;
  });

  function geometryOf(s) {
    switch (s.kind) {
      case "box": return new THREE.BoxGeometry(2 * s.size[0], 2 * s.size[1], 2 * s.size[2]);
      case "sphere": return new THREE.SphereGeometry(s.size[0], 32, 16);
      case "cylinder": {
        const g = new THREE.CylinderGeometry(s.size[0], s.size[0], s.size[1], 32);
        g.rotateX(Math.PI / 2); // three.js cylinders run along y, URDF's along z
        return g;
      }
      case "capsule": {
        const g = new THREE.CapsuleGeometry(s.size[0], s.size[1], 8, 24);
        g.rotateX(Math.PI / 2);
        return g;
      }
      case "segment": {
        // A bone of the skeleton, drawn where a mesh is missing.
        const g = new THREE.CylinderGeometry(s.size[0], s.size[0], s.size[1], 12);
        g.rotateX(Math.PI / 2);
        return g;
      }
      case "mesh": return meshes[s.mesh];
      default: return new THREE.OctahedronGeometry(0.03); // placeholder
    }
  }

  const palette = [0xb8bec8, 0xe08a2c];
  function robot(run, ghost) {
    const group = new THREE.Group();
    const parts = scene.shapes.map(function (s, i) {
      const placeholder = s.kind === "placeholder";
      const bone = s.kind === "segment";
      const mat = new THREE.MeshStandardMaterial({
        color: ghost ? 0x3aa655 : placeholder ? 0xd02090 : bone ? 0x39424e : palette[i % 2],
        roughness: 0.55,
        metalness: 0.1,
        transparent: ghost,
        opacity: ghost ? 0.45 : 1,
        wireframe: placeholder,
      });
      const mesh = new THREE.Mesh(geometryOf(s), mat);
      mesh.matrixAutoUpdate = false;
      group.add(mesh);
      return mesh;
    });
    world.add(group);
    return { group: group, parts: parts };
  }

  // ---- the environment ---------------------------------------------------
  const environment = scene.objects.map(function (o) {
    let g;
    const span = scene.extent;
    switch (o.kind) {
      case "plane": g = new THREE.BoxGeometry(span, span, 0.004); g.translate(0, 0, -0.002); break;
      case "box": g = new THREE.BoxGeometry(2 * o.size[0], 2 * o.size[1], 2 * o.size[2]); break;
      case "sphere": g = new THREE.SphereGeometry(o.size[0], 32, 16); break;
      case "mesh": g = meshes[o.mesh]; break;
      case "bore": {
        // size: radius, depth, chamfer, outer radius; the profile revolved
        // about the bore's axis (three.js lathes about y, the bore's is z).
        const [r, d, c, out] = o.size, base = -d - 0.005;
        const profile = [[0, base], [out, base], [out, 0], [r + c, 0], [r, -c], [r, -d], [0, -d]]
          .map(function (p) { return new THREE.Vector2(p[0], p[1]); });
        g = new THREE.LatheGeometry(profile, 64);
        g.rotateX(Math.PI / 2);
        break;
      }
      default: g = new THREE.CylinderGeometry(o.size[0], o.size[0], o.size[1], 32); g.rotateX(Math.PI / 2);
    }
    const mesh = new THREE.Mesh(g, new THREE.MeshStandardMaterial({
      color: o.kind === "plane" ? 0x9fb7c9 : 0x8c6b4f, roughness: 0.8, transparent: true, opacity: 0.7,
      side: o.kind === "bore" || o.kind === "mesh" ? THREE.DoubleSide : THREE.FrontSide,
    }));
    mesh.position.fromArray(o.position);
    mesh.quaternion.fromArray(o.quaternion);
    world.add(mesh);
    return { mesh: mesh, active: o.active };
  });

  function line(points, color, dashed) {
    const g = new THREE.BufferGeometry();
    g.setAttribute("position", new THREE.BufferAttribute(points, 3));
    const m = dashed
      ? new THREE.LineDashedMaterial({ color: color, dashSize: 0.01, gapSize: 0.006 })
      : new THREE.LineBasicMaterial({ color: color });
    const l = new THREE.Line(g, m);
    if (dashed) l.computeLineDistances();
    world.add(l);
    return l;
  }
  line(floats(scene.planned), 0x777777, true);

  // ---- the runs ----------------------------------------------------------
  const colors = [
    { tool: 0xe07b00, reference: 0x1f5fbf, force: 0xc0392b },
    { tool: 0x2e9e4a, reference: 0x6a3d9a, force: 0x117a65 },
  ];
  const runs = scene.runs.map(function (r, k) {
    const run = {
      label: r.label,
      t: floats(r.t),
      poses: floats(r.poses),
      contacts: floats(r.contacts),
      ncontacts: r.contact_names.length,
      plot: { t: floats(r.plot.t), forces: r.plot.forces.map(function (f) { return { name: f.name, v: floats(f.values) }; }),
        l: floats(r.plot.l), T: floats(r.plot.T) },
      robot: robot(r, k > 0),
      arrows: r.contact_names.map(function () {
        const a = new THREE.ArrowHelper(new THREE.Vector3(0, 0, 1), new THREE.Vector3(), 0.1, colors[k].force, 0.02, 0.012);
        world.add(a);
        return a;
      }),
    };
    line(floats(r.reference), colors[k].reference, false);
    line(floats(r.tool), colors[k].tool, false);
    return run;
  });
  const first = runs[0];
  const duration = first.t[first.t.length - 1];

  // ---- one time ----------------------------------------------------------
  const matrix = new THREE.Matrix4();
  const quaternion = new THREE.Quaternion();
  const position = new THREE.Vector3();
  const unit = new THREE.Vector3(1, 1, 1);
  let now = 0;

  function frameAt(run, t) {
    const ts = run.t;
    let lo = 0, hi = ts.length - 1;
    while (lo < hi) { const mid = (lo + hi + 1) >> 1; if (ts[mid] <= t) lo = mid; else hi = mid - 1; }
    return lo;
  }

  function setTime(t) {
    now = Math.min(Math.max(t, 0), duration);
    runs.forEach(function (run) {
      const f = frameAt(run, now);
      const n = run.robot.parts.length;
      run.robot.parts.forEach(function (part, i) {
        const o = 7 * (f * n + i);
        const p = run.poses;
        position.set(p[o], p[o + 1], p[o + 2]);
        quaternion.set(p[o + 3], p[o + 4], p[o + 5], p[o + 6]);
        part.matrix.compose(position, quaternion, unit);
        part.matrixWorldNeedsUpdate = true;
      });
      run.arrows.forEach(function (arrow, c) {
        const o = 7 * (f * run.ncontacts + c);
        const d = run.contacts;
        const force = d[o + 6];
        arrow.visible = force > 0;
        if (force > 0) {
          // The surface's push on the robot, ending at the contact point
          // (drawn from the environment's side, where the robot hides nothing).
          const n = new THREE.Vector3(d[o + 3], d[o + 4], d[o + 5]);
          const length = Math.max(force * scene.newton, 0.01);
          arrow.position.set(d[o], d[o + 1], d[o + 2]).addScaledVector(n, -length);
          arrow.setDirection(n);
          arrow.setLength(length, Math.min(0.02, 0.4 * length), 0.012);
        }
      });
    });
    environment.forEach(function (e) {
      e.mesh.visible = !e.active || (now >= e.active[0] && now < e.active[1]);
    });
    slider.value = String(now);
    clock.textContent = now.toFixed(3) + " s";
    drawPlot();
    render();
  }

  // ---- controls ----------------------------------------------------------
  const slider = document.getElementById("scrub");
  const clock = document.getElementById("clock");
  const play = document.getElementById("play");
  const speed = document.getElementById("speed");
  slider.max = String(duration);
  slider.step = String(duration / 2000);
  slider.addEventListener("input", function () { playing = false; play.textContent = "▶"; setTime(parseFloat(slider.value)); });
  let playing = false, last = null;
  play.addEventListener("click", function () {
    playing = !playing;
    play.textContent = playing ? "❚❚" : "▶";
    if (playing && now >= duration) setTime(0);
    last = null;
  });
  const controls = new THREE.OrbitControls(camera, renderer.domElement);
  controls.addEventListener("change", render);

  // ---- the plot ----------------------------------------------------------
  const plot = document.getElementById("plot");
  const pen = plot.getContext("2d");
  const forceColors = ["#c0392b", "#2471a3", "#7d3c98", "#1e8449", "#b9770e", "#566573"];
  function drawPlot() {
    const w = plot.width, h = plot.height, half = h / 2;
    pen.clearRect(0, 0, w, h);
    pen.font = "11px sans-serif";
    const x = function (t) { return 40 + (w - 50) * t / duration; };
    function panel(top, series, label) {
      let max = 1e-9, min = 0;
      series.forEach(function (s) { s.v.forEach(function (v) { if (v > max) max = v; if (v < min) min = v; }); });
      const y = function (v) { return top + half - 14 - (half - 24) * (v - min) / (max - min); };
      pen.strokeStyle = "#ccc"; pen.strokeRect(40, top + 6, w - 50, half - 20);
      pen.fillStyle = "#333"; pen.fillText(label + "  (max " + max.toFixed(3) + ")", 44, top + 17);
      series.forEach(function (s, i) {
        pen.strokeStyle = s.color; pen.setLineDash(s.dash ? [4, 3] : []); pen.beginPath();
        s.v.forEach(function (v, j) { const px = x(s.t[j]), py = y(v); if (j) pen.lineTo(px, py); else pen.moveTo(px, py); });
        pen.stroke();
        pen.fillStyle = s.color; pen.fillText(s.name, w - 150, top + 17 + 12 * i);
      });
      pen.setLineDash([]);
    }
    const forces = [], paths = [];
    runs.forEach(function (run, k) {
      run.plot.forces.forEach(function (f, i) {
        forces.push({ name: f.name + (k ? " (B)" : ""), t: run.plot.t, v: f.v, color: forceColors[i % forceColors.length], dash: k > 0 });
      });
      paths.push({ name: "l" + (k ? " (B)" : ""), t: run.plot.t, v: run.plot.l, color: "#1f5fbf", dash: k > 0 });
      paths.push({ name: "T" + (k ? " (B)" : ""), t: run.plot.t, v: run.plot.T, color: "#e07b00", dash: k > 0 });
    });
    panel(0, forces, "contact forces, N");
    panel(half, paths, "path variable l and delay T, s");
    pen.strokeStyle = "#000"; pen.beginPath(); pen.moveTo(x(now), 0); pen.lineTo(x(now), h); pen.stroke();
  }
  plot.addEventListener("click", function (e) {
    const r = plot.getBoundingClientRect();
    playing = false; play.textContent = "▶";
    setTime((e.clientX - r.left - 40) / (plot.width - 50) * duration);
  });

  // ---- layout, camera framing --------------------------------------------
  function resize() {
    plot.width = document.getElementById("plotbox").clientWidth;
    plot.height = 170;
    const w = view.clientWidth, h = view.clientHeight;
    renderer.setSize(w, h);
    camera.aspect = w / h;
    camera.updateProjectionMatrix();
  }
  function frameCamera() {
    // Everything the robot sweeps: its box at eight times of the run.
    const box = new THREE.Box3();
    for (let i = 0; i <= 8; i++) {
      setTime(duration * i / 8);
      first.robot.group.updateMatrixWorld(true);
      box.union(new THREE.Box3().setFromObject(first.robot.group));
    }
    setTime(0);
    scene.objects.forEach(function (o) { if (o.kind !== "plane") box.expandByPoint(new THREE.Vector3().fromArray(o.position)); });
    const sphere = box.getBoundingSphere(new THREE.Sphere());
    const fov = THREE.MathUtils.degToRad(camera.fov) / 2;
    const distance = 1.1 * sphere.radius / Math.sin(Math.min(fov, Math.atan(Math.tan(fov) * camera.aspect)));
    const from = new THREE.Vector3(1.0, -1.6, 0.9).normalize().multiplyScalar(distance);
    camera.position.copy(sphere.center).add(from);
    controls.target.copy(sphere.center);
    controls.update();
  }
  function render() { renderer.render(world, camera); }

  // ---- the test hook -------------------------------------------------------
  function robotBox() {
    first.robot.group.updateMatrixWorld(true);
    const box = new THREE.Box3().setFromObject(first.robot.group);
    const w = renderer.domElement.width, h = renderer.domElement.height;
    let x0 = Infinity, y0 = Infinity, x1 = -Infinity, y1 = -Infinity;
    for (let i = 0; i < 8; i++) {
      const p = new THREE.Vector3(i & 1 ? box.max.x : box.min.x, i & 2 ? box.max.y : box.min.y, i & 4 ? box.max.z : box.min.z).project(camera);
      const px = (p.x + 1) / 2 * w, py = (1 - p.y) / 2 * h;
      x0 = Math.min(x0, px); y0 = Math.min(y0, py); x1 = Math.max(x1, px); y1 = Math.max(y1, py);
    }
    return { x0: x0, y0: y0, x1: x1, y1: y1, canvas: [w, h] };
  }
  window.delayrefReplay = {
    setTime: function (t) { setTime(t); return robotBox(); },
    robotBox: robotBox,
    duration: duration,
    runs: runs.length,
    meshes: scene.shapes.filter(function (s) { return s.kind === "mesh"; }).length,
    meshTriangles: scene.meshes.reduce(function (n, m) { return n + m.triangles; }, 0),
    environmentMeshes: scene.objects.filter(function (o) { return o.kind === "mesh"; }).length,
    placeholders: scene.shapes.filter(function (s) { return s.kind === "placeholder"; }).length,
    bones: scene.shapes.filter(function (s) { return s.kind === "segment"; }).length,
    warnings: scene.warnings,
  };

  // One collapsed line over the scene; the details open on a click.
  const notes = document.getElementById("warnings");
  const list = notes.querySelector("ul");
  scene.warnings.forEach(function (w) { const li = document.createElement("li"); li.textContent = w; list.appendChild(li); });
  const missing = scene.warnings.filter(function (w) { return w.indexOf(" not found ") >= 0; }).length;
  const other = scene.warnings.length - missing;
  const parts = [];
  if (missing) parts.push(missing + (missing === 1 ? " mesh" : " meshes") + " not found");
  if (other) parts.push(other + (other === 1 ? " mesh" : " meshes") + " not readable");
  notes.querySelector("summary").textContent = parts.join(", ");
  notes.style.display = scene.warnings.length ? "block" : "none";

  function report() {
    document.getElementById("hook").textContent = JSON.stringify({
      time: now, box: robotBox(), errors: window.delayrefErrors, meshes: window.delayrefReplay.meshes,
      meshTriangles: window.delayrefReplay.meshTriangles, placeholders: window.delayrefReplay.placeholders,
      bones: window.delayrefReplay.bones,
      environmentMeshes: window.delayrefReplay.environmentMeshes,
      warnings: scene.warnings, runs: runs.length, viewport: [innerWidth, innerHeight],
    });
  }
  resize();
  frameCamera();
  // A headless browser may change the window's size after loading (before
  // its screenshot): draw again, and report again when still.
  window.addEventListener("resize", function () {
    resize();
    setTime(now);
    if (still) report();
  });
  if (still) {
    setTime(parseFloat(hash.get("t")));
    report();
  } else {
    requestAnimationFrame(function tick(ms) {
      if (playing) {
        if (last !== null) {
          const t = now + (ms - last) / 1000 * parseFloat(speed.value);
          setTime(t);
          if (t >= duration) { playing = false; play.textContent = "▶"; }
        }
        last = ms;
      } else last = null;
      requestAnimationFrame(tick);
    });
  }
})();
