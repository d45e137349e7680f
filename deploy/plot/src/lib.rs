//! The project's figures, drawn with plotters in DejaVu Sans, a font the project ships (`fonts/`), so that a
//! figure looks the same on every host:
//!
//! - [`figure`]: a picture of one or more panels, written as PNG, or the same drawing as SVG for a page;
//! - [`chart`]: lines over two axes with ± bands, dots, vertical marks and notes, under a legend strip of their
//!   own that never covers the data;
//! - [`violin`]: distributions side by side; [`map`]: pictures over a raster of the city, on axes in metres;
//! - [`overlay`]: a camera frame with its detections;
//! - [`palette`]: the colours every picture and the viewer share; [`font`]: the typeface and its sizes.
//!
//! What each figure shows is decided where its data lives (`convcao_launcher::outputs::pictures`,
//! `convcao_evaluation::experiment::plots`); this crate only draws.

pub mod chart;
pub mod figure;
pub mod font;
pub mod map;
pub mod overlay;
pub mod palette;
pub mod violin;

pub use plotters::style::RGBColor;
