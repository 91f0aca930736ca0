//! Every integration test of the `delayref` command in one test binary: each file
//! beside this one is a module of it (`cargo test --release --test cli
//! <file>::` runs one file's tests). One binary links the library once,
//! where a binary per file linked it 10 times: the cold build of the
//! test command is the part of CI that grows with the tests.

mod common;

mod cli_dynamics;
mod cli_paper;
mod montecarlo_cli;
mod replay;
mod replay_browser;
#[cfg(feature = "ros2")]
mod ros2_cli;
mod sampled_stability_cli;
mod scenario_set_cli;
mod scenarios_cli;
mod stability_cli;
mod tool_cli;
