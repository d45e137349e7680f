//! Frames with their detections drawn, like the paper's Fig. 1 views (drawing only, on the simulator's canvas).

use crate::palette::class_color;
use convcao_agent::detect::BoxDetection;
use convcao_sim_server::image_io::Canvas;

/// The RGB frame, enlarged `scale` times, with each box outlined in its class colour and labelled with its
/// class initial and confidence.
pub fn detections(rgb: &[u8], width: u32, height: u32, boxes: &[BoxDetection], scale: u32) -> Canvas {
    let mut canvas = Canvas::new(width * scale, height * scale, [0, 0, 0]);
    for y in 0..height * scale {
        for x in 0..width * scale {
            let i = ((y / scale) * width + x / scale) as usize * 3;
            canvas.put(x as i64, y as i64, [rgb[i], rgb[i + 1], rgb[i + 2]]);
        }
    }
    let s = scale as f64;
    for b in boxes {
        let c = class_color(b.class);
        let [x0, y0, x1, y1] = b.bbox.map(|v| v as f64 * s);
        canvas.polygon(&[(x0, y0), (x1, y0), (x1, y1), (x0, y1)], c, 2);
        let initial = b.class.name().and_then(|n| n.chars().next()).unwrap_or('?');
        let text = format!("{initial} {:.2}", b.confidence);
        canvas.label(x0 as i64, (y0 as i64 - 13).max(0), &text, [0, 0, 0], c, 2);
    }
    canvas
}
