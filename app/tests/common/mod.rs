//! The library's test helpers (`tests/common`), and the one that needs
//! this crate's binary.
#![allow(dead_code, unused_imports)]

#[path = "../../../tests/common/mod.rs"]
mod library;

pub use library::*;

/// Runs the `delayref` command with `args` and returns what it did.
pub fn delayref_cli<S: AsRef<std::ffi::OsStr>>(args: &[S]) -> std::process::Output {
    std::process::Command::new(env!("CARGO_BIN_EXE_delayref"))
        .args(args)
        .output()
        .expect("the delayref binary runs")
}

/// Runs the `delayref` command with `args`, which must succeed (its
/// stderr is the failure's message), and returns what it did.
pub fn delayref_ok<S: AsRef<std::ffi::OsStr> + std::fmt::Debug>(
    args: &[S],
) -> std::process::Output {
    let out = delayref_cli(args);
    assert!(
        out.status.success(),
        "delayref {args:?}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    out
}
