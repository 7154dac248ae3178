//! Navigation for ATLANTIS (Gat 1991, 5.3.1, 5.3.3 and 5.4.3.2): Navigation Templates and the
//! gradient that combines them, spin assignment, the tactical planner that keeps a
//! non-holonomic robot out of turns it cannot make, the strategic planner that proposes spin
//! changes, and the grid planner that finds recovery paths after a collision.
//!
//! Everything here works on what the robot believes (its pose estimate and the boulders it has
//! seen or bumped into); nothing reads ground truth. Geometry is nalgebra's: points, vectors,
//! rotations and rigid transforms of poses and footprints.
#![warn(missing_docs)]

pub mod corridor_graph;
pub mod error;
pub mod geometry;
pub mod grid;
pub mod nat;
pub mod spin;
pub mod strategic;
pub mod tactical;
pub mod vision;

pub use error::NavError;
pub use geometry::{Footprint, Pose};
pub use nat::{Boulder, Gradient, NatField, Spin, Substrate};
