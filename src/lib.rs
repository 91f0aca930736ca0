//! # delayref
//!
//! Force-limited robot control by **Delayed Reference Control** (DRC): the
//! robot tracks a path `x_d = g(l)` whose path variable `l = t − T` is delayed
//! by `T = ∫ c(F) dt`, so the reference stalls, or backs up, when contact
//! force builds.
//!
//! The modules, from the ground up:
//!
//! * [`spatial`]: the spatial algebra underneath, the SO(3) log map and the
//!   small allocation-free linear algebra the loops share;
//! * [`model`]: an immutable [`Model`] loaded from URDF (fixed joints merged,
//!   joints lockable, limits and collision geometry kept);
//! * [`dynamics`]: a preallocated [`Data`] workspace and the algorithms over
//!   both: forward kinematics, world-aligned Jacobians and `J̇ q̇`, RNEA, CRBA,
//!   ABA and energies;
//! * [`path`]: task-space paths `g(l)` in SE(3) with timing laws;
//! * [`control`]: the [`Controller`](control::Controller) contract and the
//!   inner loops (task PD, joint computed torque, operational space);
//! * [`drc`]: delay laws, the path variable and the DRC controller, as a
//!   sequence of stages that each own a block of its state ([`drc::stage`]);
//! * [`qp`]: torque limits as a Clarabel QP;
//! * [`contact`]: penalty contacts against an environment (parry3d);
//! * [`sim`]: the simulator, observers and the recorder, with the plant
//!   model ([`sim::plant`]) and the wrist sensor's model
//!   ([`sim::sensor_model`]: what a real sensor would read);
//! * [`field`]: [`field::FieldPath`], where a setting sits in a cell's
//!   description (`drc.law[0].alpha`), carried by the errors that name one;
//! * [`cell`]: a whole cell assembled once ([`cell::CellBuilder`]), run,
//!   changed and run again;
//! * [`scenario`]: cells from TOML files, with dotted-path overrides (and
//!   `[ros2]`, the ROS 2 node's settings: [`scenario::ros2`]);
//! * [`plan_check`]: the plan checked before a run (reach, ranges, speeds,
//!   accelerations, singularities, torques, collisions), nothing simulated;
//! * [`analysis`]: closed forms, linearisation, the stability analysis and
//!   sweeps of it, with their plots;
//! * [`paper`]: the paper's section-4 experiment as a cell (its report,
//!   the figures and the JSON, is the application crate's, `app/`);
//! * [`sensor_processing`]: what a cell does to a wrist sensor's reading
//!   (tool compensation, tare, payload identification, low-pass); the DRC
//!   runs it as its force-sensing stage;
//! * [`force_estimate`]: the contact force without a wrist sensor, from
//!   measured joint torques (the generalized-momentum observer);
//! * [`robot_interface`]: a controller on a robot: the robot interface, the
//!   fixed-rate loop runner and the simulated robot;
//! * [`robots`]: the bundled URDFs, each with its tool frame and home pose;
//! * [`mcap`]: a run as an MCAP file of ROS 2 messages (Foxglove, `ros2
//!   bag`), or a live log of them (the ROS 2 node's session);
//! * [`ros2_msgs`]: the ROS 2 messages delayref writes and reads, with
//!   their `.msg` definitions;
//! * [`plot`]: PNG line plots (the drawing toolkit; each output's own plots
//!   sit with it: a run's in [`cell`], the analysis's in [`analysis`]).
//!
//! The `delayref` command, the replay page and the paper's report are the
//! application crate's (`app/`, `delayref-app`); the ROS 2 node over DDS
//! is `ros2/`'s (`delayref-ros2`); the Python package is `python/`'s.
//!
//! ## Features
//! All on by default; `default-features = false` leaves the control,
//! dynamics, simulation and analysis core:
//! * `plot`: PNG plots (plotters); without it every plot returns
//!   [`plot::PlotError::no_plot_feature`];
//! * `progress`: `cell::Progress`, a progress bar (indicatif);
//! * `parallel`: sweeps and Monte-Carlo studies on all cores (rayon), with
//!   the same results as in order;
//! * `mesh`: STL, OBJ and Collada files (mesh-loader); without it reading one is
//!   [`contact::mesh::MeshError::NoMeshFeature`];
//! * `mcap`: runs as MCAP files (mcap, cdr-encoding); without it writing
//!   one is [`mcap::McapError::NoMcapFeature`].
//!
//! ## Conventions (used everywhere)
//!
//! * SI units: m, rad, kg, s, N, N·m.
//! * Joint order is the velocity order of [`Model::joint_names`].
//! * Jacobians are world-aligned with rows `vx vy vz wx wy wz`.
//! * Gravity defaults to `(0, 0, −9.81)` m/s².
//!
//! ```
//! use delayref::{dynamics, Data, Model};
//! let model = Model::from_urdf_file(concat!(env!("CARGO_MANIFEST_DIR"), "/robots/ur5e.urdf")).unwrap();
//! let mut data = Data::new(&model);
//! let q = [0.1, -1.2, 1.4, -0.3, 1.2, 0.4];
//! let g = dynamics::gravity_torques(&model, &mut data, &q).unwrap().clone();
//! let m = dynamics::crba(&model, &mut data, &q).unwrap();
//! assert_eq!((m.nrows(), g.len()), (6, 6));
//! ```
#![warn(missing_docs)]

pub mod analysis;
pub mod cell;
pub mod contact;
pub mod control;
pub mod drc;
pub mod dynamics;
pub mod field;
pub mod force_estimate;
pub mod mcap;
pub mod model;
pub mod paper;
pub mod path;
pub mod plan_check;
pub mod plot;
pub mod qp;
pub mod robot_interface;
pub mod robots;
pub mod ros2_msgs;
pub mod scenario;
pub mod sensor_processing;
pub mod sim;
pub mod spatial;

pub use dynamics::Data;
pub use model::Model;
