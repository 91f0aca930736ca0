//! delayref-ros2's tests that need no counting allocator, in one binary
//! (one link of the library and RustDDS, not three):
//! * `preflight`: the node's message types each way with Cyclone DDS;
//! * `wire`: the node against a Cyclone DDS robot;
//! * `core`: `NodeCore` without DDS.
//!
//! The two DDS tests take [`DDS`] in turn: each runs a Cyclone DDS peer on
//! loopback, and the wire test's lockstep wants the cores to itself.
//! (`tests/no_alloc.rs` is its own binary, for its global allocator.)

#[path = "node_tests/common.rs"]
mod common;
#[path = "node_tests/core.rs"]
mod core;
#[path = "node_tests/preflight.rs"]
mod preflight;
#[path = "node_tests/wire.rs"]
mod wire;

/// Held by each DDS test for its whole run.
static DDS: std::sync::Mutex<()> = std::sync::Mutex::new(());

/// The DDS tests' turn (a panicked holder's poison is passed over).
fn dds_turn() -> std::sync::MutexGuard<'static, ()> {
    DDS.lock().unwrap_or_else(|p| p.into_inner())
}
