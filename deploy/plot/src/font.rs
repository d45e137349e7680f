//! The one typeface of every figure: DejaVu Sans (`fonts/DejaVuSans.ttf`, its licence beside it), compiled into
//! the binary and registered with plotters as its `sans-serif` family, so that a figure looks the same on every
//! host, with or without fonts installed. Sizes are in pixels.

use plotters::style::{FontStyle, IntoFont, RGBColor, TextStyle};

static DEJAVU_SANS: &[u8] = include_bytes!("../fonts/DejaVuSans.ttf");

/// The family every text of a figure is set in.
pub const FAMILY: &str = "sans-serif";

/// A panel's title.
pub const TITLE: u32 = 17;
/// An axis's description.
pub const AXIS: u32 = 15;
/// Tick labels, legend entries and notes.
pub const TICK: u32 = 13;

/// Registers the typeface (once; later calls do nothing).
pub fn register() {
    static ONCE: std::sync::Once = std::sync::Once::new();
    ONCE.call_once(|| {
        // The bytes are the file compiled in above: a parse failure is a broken build, caught by the tests.
        plotters::style::register_font(FAMILY, FontStyle::Normal, DEJAVU_SANS)
            .unwrap_or_else(|_| panic!("fonts/DejaVuSans.ttf does not parse"));
    });
}

/// Text of `size` pixels in `color`.
pub fn text(size: u32, color: RGBColor) -> TextStyle<'static> {
    (FAMILY, size).into_font().color(&color)
}

#[cfg(test)]
mod tests {
    use super::*;
    use plotters::prelude::*;

    #[test]
    fn the_shipped_font_draws_text() {
        let image = crate::figure::render(120, 40, |area| {
            area.draw(&Text::new("J(k) Δ_i ±", (4, 8), text(AXIS, BLACK)))?;
            Ok(())
        })
        .unwrap();
        let dark = image.rgb.chunks(3).filter(|p| p.iter().all(|&c| c < 128)).count();
        assert!(dark > 40, "only {dark} dark pixels: no glyphs drawn");
    }
}
