//! Operational areas: where the UAVs may fly. A circle (area #1 of the paper) or a simple polygon (#2, #3)
//! ([`shape`]), and the paper's three areas over the city ([`paper`]). They live here, not in the simulator,
//! because every process needs them: the agent checks its candidates against them, the simulator spawns in
//! them and the launcher draws them.

pub mod paper;
pub mod shape;

pub use paper::{PAPER_AREAS_M2, paper_area, paper_areas};
pub use shape::{AreaError, MAX_POLYGON_VERTICES, OperationalArea};
