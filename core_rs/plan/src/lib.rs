//! The task planner's fuel-free relaxation, a bound for the exact search of
//! `atlantis.deliberative.task_search`.
//!
//! The search walks the robot's steps (collect at a quarry, deliver at a site, unload and
//! refuel at home) with every rule of the problem. This crate walks the same steps with the
//! same costs but forgets the fuel, and the rocks aboard only by destination (once collected a
//! rock's colour no longer matters), and computes by dynamic programming the least time to
//! finish from every situation it can reach. Every plan of the problem is a walk of the
//! relaxation with the same cost or more (a refuel it pays may be free here, and no step it
//! can take is refused here), so the relaxation's value is at most the time the plan still
//! takes: a lower bound, and a tight one where fuel seldom binds.

pub mod relaxed;

pub use relaxed::{Problem, Quarry, RelaxError, Relaxation};
