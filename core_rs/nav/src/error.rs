//! Errors of the navigation kernels: one code each, with the offending input named.

use std::fmt;

/// What a navigation kernel refuses. Each variant has a stable snake_case code
/// ([`NavError::code`]) that the Python side carries as `NavigationError.code`.
#[derive(Clone, Debug, PartialEq)]
#[non_exhaustive]
pub enum NavError {
    /// A number that must be finite was NaN or infinite (`non_finite`).
    NonFinite {
        /// Which input, e.g. "boulder 3 radius".
        what: Box<str>,
    },
    /// A length that must be positive was zero or negative (`not_positive`).
    NotPositive {
        /// Which input.
        what: Box<str>,
        /// The value given.
        value: f64,
    },
    /// A trajectory substrate needs at least two points (`short_trajectory`).
    ShortTrajectory {
        /// Points given.
        points: usize,
    },
    /// The grid planner's area would need more cells than it allows (`grid_too_large`).
    GridTooLarge {
        /// Cells the area would need.
        cells: usize,
        /// The bound.
        limit: usize,
    },
    /// The grid planner found no path (`no_path`).
    NoPath {
        /// Why: the start or goal is blocked, or nothing connects them.
        reason: Box<str>,
    },
}

impl NavError {
    /// The stable code of this error.
    pub fn code(&self) -> &'static str {
        match self {
            NavError::NonFinite { .. } => "non_finite",
            NavError::NotPositive { .. } => "not_positive",
            NavError::ShortTrajectory { .. } => "short_trajectory",
            NavError::GridTooLarge { .. } => "grid_too_large",
            NavError::NoPath { .. } => "no_path",
        }
    }
}

impl fmt::Display for NavError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            NavError::NonFinite { what } => write!(f, "{what} must be a finite number"),
            NavError::NotPositive { what, value } => {
                write!(f, "{what} must be positive, got {value}")
            }
            NavError::ShortTrajectory { points } => {
                write!(f, "a trajectory needs at least two points, got {points}")
            }
            NavError::GridTooLarge { cells, limit } => write!(
                f,
                "the grid would need {cells} cells, more than the planner's bound of {limit}"
            ),
            NavError::NoPath { reason } => write!(f, "no recovery path: {reason}"),
        }
    }
}

impl std::error::Error for NavError {}

/// `Ok(x)` when `x` is finite, else [`NavError::NonFinite`] naming it.
pub fn finite(x: f64, what: &str) -> Result<f64, NavError> {
    if x.is_finite() {
        Ok(x)
    } else {
        Err(NavError::NonFinite { what: what.into() })
    }
}

/// `Ok(x)` when `x` is finite and positive.
pub fn positive(x: f64, what: &str) -> Result<f64, NavError> {
    finite(x, what)?;
    if x > 0.0 {
        Ok(x)
    } else {
        Err(NavError::NotPositive {
            what: what.into(),
            value: x,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn codes_and_messages_name_the_input() {
        let e = positive(-1.0, "clearance").unwrap_err();
        assert_eq!(e.code(), "not_positive");
        assert!(e.to_string().contains("clearance"));
        assert_eq!(finite(f64::NAN, "x").unwrap_err().code(), "non_finite");
        assert_eq!(finite(2.0, "x"), Ok(2.0));
    }
}
