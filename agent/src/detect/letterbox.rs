//! Letterbox pre-processing: the image is scaled to fit the model's input, keeping its aspect ratio, and
//! centred on a grey pad, as YOLO models are trained; boxes found in the model's input map back through the
//! inverse transform.

/// The transform from an image of `src` size to a model input of `dst` size.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Letterbox {
    pub src: (u32, u32),
    pub dst: (u32, u32),
    /// Input pixels per image pixel.
    pub scale: f32,
    /// Size of the scaled image inside the input.
    pub scaled: (u32, u32),
    /// Left and top padding, input pixels.
    pub pad: (u32, u32),
}

impl Letterbox {
    pub fn new(src: (u32, u32), dst: (u32, u32)) -> Self {
        let scale = (dst.0 as f32 / src.0 as f32).min(dst.1 as f32 / src.1 as f32);
        let scaled = (
            ((src.0 as f32 * scale).round() as u32).clamp(1, dst.0),
            ((src.1 as f32 * scale).round() as u32).clamp(1, dst.1),
        );
        let pad = ((dst.0 - scaled.0) / 2, (dst.1 - scaled.1) / 2);
        Self { src, dst, scale, scaled, pad }
    }

    /// The RGB image (row-major, 3 bytes per pixel, `src` size) as an NCHW `[1, 3, H, W]` tensor in [0, 1],
    /// bilinearly resampled, pad pixels `pad_value / 255`.
    pub fn apply(&self, rgb: &[u8], pad_value: u8, out: &mut Vec<f32>) {
        let (sw, sh) = (self.src.0 as usize, self.src.1 as usize);
        let (dw, dh) = (self.dst.0 as usize, self.dst.1 as usize);
        let plane = dw * dh;
        out.clear();
        out.resize(3 * plane, pad_value as f32 / 255.0);
        let (px, py) = (self.pad.0 as usize, self.pad.1 as usize);
        let (nw, nh) = (self.scaled.0 as usize, self.scaled.1 as usize);
        let identity = (nw, nh) == (sw, sh);
        // Pixel-centre sampling: input pixel (x, y) looks at image point ((x + 0.5) / scale - 0.5, ...).
        let sx = sw as f32 / nw as f32;
        let sy = sh as f32 / nh as f32;
        for y in 0..nh {
            let fy = ((y as f32 + 0.5) * sy - 0.5).clamp(0.0, (sh - 1) as f32);
            let (y0, wy) = (fy.floor() as usize, fy.fract());
            let y1 = (y0 + 1).min(sh - 1);
            for x in 0..nw {
                let at = (y + py) * dw + x + px;
                if identity {
                    let i = (y * sw + x) * 3;
                    for c in 0..3 {
                        out[c * plane + at] = rgb[i + c] as f32 / 255.0;
                    }
                    continue;
                }
                let fx = ((x as f32 + 0.5) * sx - 0.5).clamp(0.0, (sw - 1) as f32);
                let (x0, wx) = (fx.floor() as usize, fx.fract());
                let x1 = (x0 + 1).min(sw - 1);
                for c in 0..3 {
                    let p = |yy: usize, xx: usize| rgb[(yy * sw + xx) * 3 + c] as f32;
                    let top = p(y0, x0) * (1.0 - wx) + p(y0, x1) * wx;
                    let bottom = p(y1, x0) * (1.0 - wx) + p(y1, x1) * wx;
                    out[c * plane + at] = (top * (1.0 - wy) + bottom * wy) / 255.0;
                }
            }
        }
    }

    /// A box `[x0, y0, x1, y1]` in model-input pixels, in image pixels, clipped to the image.
    pub fn unmap(&self, b: [f32; 4]) -> [f32; 4] {
        let (w, h) = (self.src.0 as f32, self.src.1 as f32);
        let x = |v: f32| ((v - self.pad.0 as f32) / self.scale).clamp(0.0, w);
        let y = |v: f32| ((v - self.pad.1 as f32) / self.scale).clamp(0.0, h);
        [x(b[0]), y(b[1]), x(b[2]), y(b[3])]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn same_size_is_the_identity() {
        let lb = Letterbox::new((4, 2), (4, 2));
        assert_eq!((lb.scale, lb.pad, lb.scaled), (1.0, (0, 0), (4, 2)));
        let rgb: Vec<u8> = (0..24).map(|v| v * 10).collect();
        let mut out = Vec::new();
        lb.apply(&rgb, 114, &mut out);
        // Red plane first, then green, then blue.
        assert_eq!(out[0], 0.0);
        assert_eq!(out[8], 10.0 / 255.0);
        assert_eq!(out[16 + 7], 230.0 / 255.0);
        assert_eq!(lb.unmap([1.0, 1.0, 3.0, 2.0]), [1.0, 1.0, 3.0, 2.0]);
    }

    #[test]
    fn a_wide_image_is_padded_top_and_bottom() {
        // 640x240 into 320x320: scale 0.5, 320x120 image, 100 px of pad above and below.
        let lb = Letterbox::new((640, 240), (320, 320));
        assert_eq!((lb.scale, lb.scaled, lb.pad), (0.5, (320, 120), (0, 100)));
        let rgb = vec![200u8; 640 * 240 * 3];
        let mut out = Vec::new();
        lb.apply(&rgb, 114, &mut out);
        assert_eq!(out.len(), 3 * 320 * 320);
        assert!((out[0] - 114.0 / 255.0).abs() < 1e-6, "pad row");
        assert!((out[150 * 320 + 10] - 200.0 / 255.0).abs() < 1e-6, "image row");
        assert!((out[2 * 320 * 320 + 319 * 320] - 114.0 / 255.0).abs() < 1e-6, "bottom pad, blue plane");
        // Input box (10, 110)-(20, 120) is image (20, 20)-(40, 40); boxes in the pad clip to the image.
        assert_eq!(lb.unmap([10.0, 110.0, 20.0, 120.0]), [20.0, 20.0, 40.0, 40.0]);
        assert_eq!(lb.unmap([0.0, 0.0, 10.0, 50.0]), [0.0, 0.0, 20.0, 0.0]);
    }

    #[test]
    fn downscaling_averages_neighbours() {
        // A 4x1 black-white-black-white row into 2x1 (plus pad): bilinear at pixel centres gives grey.
        let rgb: Vec<u8> = [0u8, 255, 0, 255].iter().flat_map(|v| [*v; 3]).collect();
        let lb = Letterbox::new((4, 1), (2, 1));
        let mut out = Vec::new();
        lb.apply(&rgb, 0, &mut out);
        assert!(out.iter().all(|v| (v - 0.5).abs() < 1e-6), "{out:?}");
    }
}
