"""Shared paths for the Python tests. Missing prerequisites fail, never skip."""

import os
import pathlib

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[2]
SHARED = ROOT.parent / "shared"
SCENARIOS = sorted(p for p in (ROOT / "scenarios").glob("*.toml"))


def delayref_binary() -> pathlib.Path:
    """The `delayref` command built by `cargo test --release` (or $DELAYREF_BIN)."""
    path = pathlib.Path(os.environ.get("DELAYREF_BIN", ROOT / "target" / "release" / "delayref"))
    assert path.is_file(), f"{path} is missing: build it with `cargo build --release` first"
    return path


@pytest.fixture(scope="session")
def shared() -> pathlib.Path:
    assert (SHARED / "robots").is_dir(), f"{SHARED} is missing beside the checkout"
    return SHARED


def pytest_configure(config):
    # The shared URDFs name their meshes package://example-robot-data/...;
    # most tests load them for their dynamics alone, with no package given,
    # and each load warns once per mesh (as it should). Those warnings are
    # expected here and left out of the summary; test_packages.py checks
    # them (pytest.warns and warnings.catch_warnings override this filter).
    config.addinivalue_line(
        "filterwarnings",
        # (The filter's fields are split at colons: "." stands for the URI's.)
        r"ignore:link '.*'. (collision|visual) mesh 'package.//example-robot-data/.*' not found:UserWarning",
    )
