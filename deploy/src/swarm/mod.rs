//! The distributed swarm's launcher: the run's file ([`config`]), its processes ([`process`]), the router
//! that watches it ([`observer`]), and what it leaves behind ([`summary`], [`phases`], [`pictures`], [`html`]); [`launch`] puts them
//! together for `swarm run`, and [`scale`] runs it at growing sizes (`swarm bench-scale`). The end-to-end tests
//! drive the same pieces.

pub mod config;
pub mod html;
pub mod launch;
pub mod observer;
pub mod phases;
pub mod pictures;
pub mod process;
pub mod router;
pub mod scale;
pub mod summary;
