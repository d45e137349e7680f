//! The project's figures: charts, the detection overlay and the shared palette.

pub mod chart;
pub mod overlay;
pub mod palette;
