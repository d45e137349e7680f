//! A figure: an RGB picture drawn with plotters, written as PNG; or the same drawing as an SVG string. Text is
//! set in the font the project ships ([`crate::font`]), registered before the first drawing.

use plotters::coord::Shift;
use plotters::prelude::*;
use std::fs::File;
use std::io::BufWriter;
use std::path::{Path, PathBuf};
use thiserror::Error;

/// The drawing area of a PNG figure.
pub type Area<'a> = DrawingArea<BitMapBackend<'a>, Shift>;

/// Why a figure could not be drawn or written.
#[derive(Debug, Error)]
pub enum PlotError {
    #[error("cannot draw the figure: {0}")]
    Draw(String),
    #[error("the figure has nothing to show: {0}")]
    Empty(&'static str),
    #[error("cannot write {path}: {source}")]
    Write { path: PathBuf, source: std::io::Error },
}

impl<E: std::error::Error + Send + Sync> From<DrawingAreaErrorKind<E>> for PlotError {
    fn from(e: DrawingAreaErrorKind<E>) -> Self {
        PlotError::Draw(e.to_string())
    }
}

pub type PlotResult<T = ()> = Result<T, PlotError>;

/// An RGB picture in memory, rows top to bottom.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Image {
    pub width: u32,
    pub height: u32,
    pub rgb: Vec<u8>,
}

impl Image {
    /// A white picture.
    pub fn blank(width: u32, height: u32) -> Self {
        Self { width, height, rgb: vec![255; (width * height * 3) as usize] }
    }

    /// Draws on the picture; the area covers it whole.
    pub fn draw(&mut self, draw: impl FnOnce(&Area<'_>) -> PlotResult) -> PlotResult {
        crate::font::register();
        let root = BitMapBackend::with_buffer(&mut self.rgb, (self.width, self.height)).into_drawing_area();
        draw(&root)?;
        root.present()?;
        Ok(())
    }

    pub fn pixel(&self, x: u32, y: u32) -> [u8; 3] {
        let i = ((y * self.width + x) * 3) as usize;
        [self.rgb[i], self.rgb[i + 1], self.rgb[i + 2]]
    }

    pub fn save_png(&self, path: &Path) -> PlotResult {
        let io = |source| PlotError::Write { path: path.to_owned(), source };
        let file = BufWriter::new(File::create(path).map_err(io)?);
        let mut encoder = png::Encoder::new(file, self.width, self.height);
        encoder.set_color(png::ColorType::Rgb);
        encoder.set_depth(png::BitDepth::Eight);
        let mut writer = encoder.write_header().map_err(|e| io(std::io::Error::other(e)))?;
        writer.write_image_data(&self.rgb).map_err(|e| io(std::io::Error::other(e)))
    }
}

/// A white figure of `width × height` pixels drawn by `draw`.
pub fn render(width: u32, height: u32, draw: impl FnOnce(&Area<'_>) -> PlotResult) -> PlotResult<Image> {
    let mut image = Image::blank(width, height);
    image.draw(draw)?;
    Ok(image)
}

/// The same drawing as an SVG document (for pages: the browser sets the text).
pub fn svg(
    width: u32,
    height: u32,
    draw: impl FnOnce(&DrawingArea<SVGBackend<'_>, Shift>) -> PlotResult,
) -> PlotResult<String> {
    crate::font::register();
    let mut out = String::new();
    {
        let root = SVGBackend::with_string(&mut out, (width, height)).into_drawing_area();
        root.fill(&WHITE)?;
        draw(&root)?;
        root.present()?;
    }
    Ok(out)
}

/// `area` cut into `rows × cols` panels of equal size, row by row; `n` of them are used, the rest stay blank.
pub fn panels<DB: DrawingBackend>(area: &DrawingArea<DB, Shift>, n: usize, cols: usize) -> Vec<DrawingArea<DB, Shift>> {
    let cols = cols.clamp(1, n.max(1));
    let rows = n.div_ceil(cols).max(1);
    area.split_evenly((rows, cols)).into_iter().take(n).collect()
}

/// The size of a figure of `n` panels, `cols` to a row, each `panel` pixels.
pub fn grid_size(n: usize, cols: usize, panel: (u32, u32)) -> (u32, u32) {
    let cols = cols.clamp(1, n.max(1));
    let rows = n.div_ceil(cols).max(1);
    (panel.0 * cols as u32, panel.1 * rows as u32)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_figure_is_drawn_written_and_read_back() {
        let image = render(40, 30, |area| {
            area.fill(&RGBColor(10, 20, 30))?;
            Ok(())
        })
        .unwrap();
        assert_eq!(image.pixel(5, 5), [10, 20, 30]);
        let path = std::env::temp_dir().join(format!("convcao-plot-{}.png", std::process::id()));
        image.save_png(&path).unwrap();
        let decoder = png::Decoder::new(std::io::BufReader::new(File::open(&path).unwrap()));
        let reader = decoder.read_info().unwrap();
        assert_eq!((reader.info().width, reader.info().height), (40, 30));
        std::fs::remove_file(&path).ok();
        let e = image.save_png(Path::new("/no/such/dir/x.png")).unwrap_err();
        assert!(e.to_string().starts_with("cannot write /no/such/dir/x.png"), "{e}");
    }

    #[test]
    fn panels_fill_rows_and_the_grid_fits_them() {
        assert_eq!(grid_size(3, 3, (100, 50)), (300, 50));
        assert_eq!(grid_size(3, 2, (100, 50)), (200, 100));
        assert_eq!(grid_size(1, 2, (100, 50)), (100, 50));
        let image = render(200, 100, |area| {
            let p = panels(area, 3, 2);
            assert_eq!(p.len(), 3);
            assert_eq!(p[2].get_base_pixel(), (0, 50));
            Ok(())
        });
        assert!(image.is_ok());
    }
}
