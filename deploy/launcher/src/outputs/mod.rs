//! What a run leaves in its directory besides the logs: [`summary`] (`summary.json`), [`phases`] (where a
//! step's time goes, from the processes' timelines), [`pictures`] (`j.png`, `trajectories.png`, the last
//! views) and [`html`] (`report.html`, the run on one page).

pub mod html;
pub mod phases;
pub mod pictures;
pub mod summary;
