//! The ATLANTIS simulator: rapier2d holds the ground truth; robots, their sensors and the ALFA
//! control cycle advance together on one simulated clock.
//!
//! | file | what |
//! |---|---|
//! | `world.rs` | world files (the ground truth a run starts from) |
//! | `geometry.rs` | the plane geometry world files are checked with (polygons, obstacles) |
//! | `robot.rs` | robot files (body, drive, sensors, their interfaces) |
//! | `physics.rs` | the rapier2d scene built from a world and a robot; ray casts |
//! | `drive.rs` | drive kinematics: synchro, differential, steered |
//! | `sensors.rs` | sensor models and their failure modes |
//! | `vision.rs` | stereo frames and range scans |
//! | `simulation.rs` | the loop: control cycles, physics steps, sensor polls, logs |
//! | `error.rs` | errors with file, line and column |
#![warn(missing_docs)]

pub mod drive;
pub mod error;
pub mod geometry;
pub mod physics;
pub mod robot;
pub mod sensors;
pub mod simulation;
pub mod vision;
pub mod world;
