//! What the DDS tests share: where the crate is, and the test command's
//! Python (with cyclonedds and delayref).

use std::path::PathBuf;

/// This crate's folder.
pub fn crate_dir() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// The test command's Python (`$DELAYREF_VENV`, else the workspace's `.venv`).
pub fn python() -> PathBuf {
    let venv = std::env::var_os("DELAYREF_VENV")
        .map(PathBuf::from)
        .unwrap_or_else(|| crate_dir().join("../.venv"));
    let py = venv.join("bin/python");
    assert!(
        py.is_file(),
        "{} is missing: scripts/test.sh creates it, with cyclonedds and delayref",
        py.display()
    );
    py
}
