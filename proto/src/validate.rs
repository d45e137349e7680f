//! Semantic checks on decoded messages: finiteness, ranges, consistent sizes.

use thiserror::Error;

/// A decoded message that cannot be trusted, naming the field that is wrong.
#[derive(Debug, Clone, PartialEq, Error)]
#[error("field `{field}`: {reason}")]
pub struct ValidationError {
    pub field: &'static str,
    pub reason: String,
}

impl ValidationError {
    pub fn new(field: &'static str, reason: impl Into<String>) -> Self {
        Self { field, reason: reason.into() }
    }
}

/// Implemented by every message: `Ok` only when every field holds a usable value.
pub trait Validate {
    fn validate(&self) -> Result<(), ValidationError>;
}

/// Fails unless `v` is finite.
pub fn finite(field: &'static str, v: f64) -> Result<(), ValidationError> {
    if v.is_finite() { Ok(()) } else { Err(ValidationError::new(field, format!("{v} is not finite"))) }
}

/// Fails unless `lo <= v <= hi` (which also rejects NaN).
pub fn in_range(field: &'static str, v: f64, lo: f64, hi: f64) -> Result<(), ValidationError> {
    if (lo..=hi).contains(&v) {
        Ok(())
    } else {
        Err(ValidationError::new(field, format!("{v} is outside [{lo}, {hi}]")))
    }
}

/// Fails when a list is longer than `max`.
pub fn at_most(field: &'static str, len: usize, max: usize) -> Result<(), ValidationError> {
    if len <= max { Ok(()) } else { Err(ValidationError::new(field, format!("{len} items, limit {max}"))) }
}

/// Largest coordinate magnitude accepted anywhere, metres: far beyond any city, small enough that squared
/// distances never overflow.
pub const MAX_COORDINATE_M: f64 = 1.0e6;

/// Fails unless every coordinate is finite and within ±[`MAX_COORDINATE_M`].
pub fn world_point(field: &'static str, p: &crate::Point3) -> Result<(), ValidationError> {
    for v in [p.x, p.y, p.z] {
        in_range(field, v, -MAX_COORDINATE_M, MAX_COORDINATE_M)?;
    }
    Ok(())
}

/// Fails unless x, y are within ±[`MAX_COORDINATE_M`] and yaw is finite.
pub fn monitor_pose(field: &'static str, p: &crate::MonitorPose) -> Result<(), ValidationError> {
    in_range(field, p.x, -MAX_COORDINATE_M, MAX_COORDINATE_M)?;
    in_range(field, p.y, -MAX_COORDINATE_M, MAX_COORDINATE_M)?;
    finite(field, p.yaw)
}
