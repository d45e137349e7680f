//! Measuring the swarm: everything that flies it many times and says how well it did.
//!
//! - [`experiment`]: the paper's evaluation in-process — suites of conditions and seeds, the baselines, the
//!   paper's figures and a generated report (`swarm experiment`);
//! - [`scale`]: the distributed swarm at growing sizes against the rate its own work allows
//!   (`swarm bench-scale`);
//! - [`eval_detector`]: the detector on simulator ground truth (`swarm eval-detector`);
//! - [`testbed`]: Algorithms 1 and 2, unchanged, on a synthetic problem with a known optimum.

pub mod eval_detector;
pub mod experiment;
pub mod scale;
pub mod testbed;
