//! Every integration test of delayref in one test binary: each file
//! beside this one is a module of it (`cargo test --release --test integration
//! <file>::` runs one file's tests). One binary links the library once,
//! where a binary per file linked it 43 times: the cold build of the
//! test command is the part of CI that grows with the tests.
//!
//! The allocation-counting tests (`no_alloc*.rs`) stay binaries of their
//! own: each installs a counting global allocator.

mod common;

mod approach;
mod arms_drc;
mod bad_urdf;
mod baseline;
mod cell;
mod chatter;
mod contact;
mod curved;
mod data;
mod drc_builder;
mod elastic;
mod every_field;
mod force_estimate;
mod force_stage;
mod identities;
mod ik_failures;
mod inner_loops;
mod k_oracle;
mod loader;
mod mesh;
mod montecarlo;
mod packages;
mod paper_sdof;
mod paths;
mod peg_tight;
mod pinocchio_golden;
mod plan_check;
mod plant;
mod poses;
mod qp;
mod qp_sim;
mod robot_loop;
mod sampled_stability;
mod scenario_set;
mod scenarios;
mod sensor;
mod sensor_loop;
mod sensorless;
mod servo_stream;
mod stability;
mod stiction;
mod stiff_contacts;
mod tool;
mod torque_rate;
mod watchdog;
mod whole_arm;
