//! A camera frame with its detections, like the paper's Fig. 1 views: the frame enlarged, each box outlined in
//! its colour and labelled (class and confidence) on a tab of that colour.

use crate::figure::{Image, PlotResult};
use crate::font;
use plotters::prelude::*;

/// One box to draw, in the frame's pixels: `[x0, y0, x1, y1]`.
#[derive(Debug, Clone, PartialEq)]
pub struct LabelledBox {
    pub bbox: [f32; 4],
    pub color: [u8; 3],
    pub label: String,
}

/// The RGB frame (`width × height`, rows top to bottom) enlarged `scale` times, with `boxes` drawn on it.
pub fn detections(rgb: &[u8], width: u32, height: u32, boxes: &[LabelledBox], scale: u32) -> PlotResult<Image> {
    let scale = scale.max(1);
    let mut image = Image::blank(width * scale, height * scale);
    for y in 0..height * scale {
        for x in 0..width * scale {
            let from = (((y / scale) * width + x / scale) * 3) as usize;
            let to = ((y * width * scale + x) * 3) as usize;
            image.rgb[to..to + 3].copy_from_slice(&rgb[from..from + 3]);
        }
    }
    let s = scale as f32;
    image.draw(|area| {
        let tab_font = font::text(font::TICK, BLACK);
        for b in boxes {
            let [x0, y0, x1, y1] = b.bbox.map(|v| (v * s).round() as i32);
            let color = RGBColor(b.color[0], b.color[1], b.color[2]);
            area.draw(&Rectangle::new([(x0, y0), (x1, y1)], color.stroke_width(2)))?;
            let (tw, th) = area.estimate_text_size(&b.label, &tab_font)?;
            // The tab above the box, or inside its top edge at the frame's top.
            let top = if y0 - th as i32 - 4 >= 0 { y0 - th as i32 - 4 } else { y0 };
            area.draw(&Rectangle::new([(x0, top), (x0 + tw as i32 + 6, top + th as i32 + 4)], color.filled()))?;
            area.draw(&Text::new(b.label.clone(), (x0 + 3, top + 2), tab_font.clone()))?;
        }
        Ok(())
    })?;
    Ok(image)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_frame_is_enlarged_and_each_box_outlined_and_labelled() {
        let (w, h) = (40, 30);
        let rgb: Vec<u8> = (0..w * h).flat_map(|_| [90u8, 90, 90]).collect();
        let boxes = [LabelledBox { bbox: [10.0, 12.0, 20.0, 20.0], color: [255, 60, 40], label: "car 0.87".into() }];
        let image = detections(&rgb, w, h, &boxes, 2).unwrap();
        assert_eq!((image.width, image.height), (80, 60));
        assert_eq!(image.pixel(2, 58), [90, 90, 90], "the frame, enlarged");
        assert_eq!(image.pixel(30, 40), [255, 60, 40], "the box's bottom edge at y = 40");
        assert_eq!(image.pixel(30, 32), [90, 90, 90], "inside the box, the frame");
        let dark =
            (0..80).flat_map(|x| (0..24).map(move |y| (x, y))).filter(|&(x, y)| image.pixel(x, y)[0] < 60).count();
        assert!(dark > 10, "the label's glyphs on its tab");
    }
}
