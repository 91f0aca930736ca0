"""Every public name has a docstring, and the stubs name every public name."""

import inspect
import pathlib

import delayref


def public(obj):
    return [n for n in dir(obj) if not n.startswith("_")]


def test_every_public_name_is_documented():
    missing = []
    for name in delayref.__all__:
        if name.startswith("__"):
            continue
        obj = getattr(delayref, name)
        if not (obj.__doc__ or "").strip():
            missing.append(name)
        if inspect.isclass(obj) and not issubclass(obj, BaseException):
            for attr in public(obj):
                if not (getattr(obj, attr).__doc__ or "").strip():
                    missing.append(f"{name}.{attr}")
    assert not missing, f"undocumented: {missing}"


def test_the_stubs_cover_the_module():
    stub = (pathlib.Path(delayref.__file__).parent / "_core.pyi").read_text()
    for name in delayref.__all__:
        if name.startswith("__"):
            continue
        obj = getattr(delayref, name)
        kind = "class" if inspect.isclass(obj) else "def"
        assert f"{kind} {name}" in stub, f"{name} is not in _core.pyi"
        if inspect.isclass(obj) and not issubclass(obj, BaseException):
            for attr in public(obj):
                assert f"def {attr}(" in stub, f"{name}.{attr} is not in _core.pyi"
