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
