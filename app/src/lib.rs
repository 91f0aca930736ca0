//! # delayref-app
//! The application around the [`delayref`] library:
//! * [`cli`]: the `delayref` command line (argument definitions and the
//!   subcommands; `main.rs` runs it);
//! * [`replay`]: the self-contained 3D replay page of a run (three.js);
//! * [`paper_report`]: one case of the paper's experiment as `delayref
//!   paper` reports it, with the paper's figures 3–10.
//!
//! The library carries no argument parser; this crate is where clap, the
//! page's assets and the report's files belong.
#![warn(missing_docs)]

pub mod cli;
pub mod paper_report;
pub mod replay;
