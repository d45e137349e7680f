//! A 3×5 pixel font for labels on pictures (digits, capitals, a little punctuation; lower case is drawn as
//! upper case). Scaled by an integer factor; unknown characters draw as blanks.

use crate::image_io::Canvas;

/// Rows top to bottom, three bits each, most significant bit on the left.
fn glyph(c: char) -> [u8; 5] {
    match c.to_ascii_uppercase() {
        '0' => [7, 5, 5, 5, 7],
        '1' => [2, 6, 2, 2, 7],
        '2' => [7, 1, 7, 4, 7],
        '3' => [7, 1, 7, 1, 7],
        '4' => [5, 5, 7, 1, 1],
        '5' => [7, 4, 7, 1, 7],
        '6' => [7, 4, 7, 5, 7],
        '7' => [7, 1, 1, 1, 1],
        '8' => [7, 5, 7, 5, 7],
        '9' => [7, 5, 7, 1, 7],
        '.' => [0, 0, 0, 0, 2],
        ',' => [0, 0, 0, 2, 4],
        '-' => [0, 0, 7, 0, 0],
        ':' => [0, 2, 0, 2, 0],
        '=' => [0, 7, 0, 7, 0],
        '/' => [1, 1, 2, 4, 4],
        '%' => [5, 1, 2, 4, 5],
        '(' => [2, 4, 4, 4, 2],
        ')' => [2, 1, 1, 1, 2],
        '+' => [0, 2, 7, 2, 0],
        '#' => [5, 7, 5, 7, 5],
        'A' => [2, 5, 7, 5, 5],
        'B' => [6, 5, 6, 5, 6],
        'C' => [3, 4, 4, 4, 3],
        'D' => [6, 5, 5, 5, 6],
        'E' => [7, 4, 6, 4, 7],
        'F' => [7, 4, 6, 4, 4],
        'G' => [3, 4, 5, 5, 3],
        'H' => [5, 5, 7, 5, 5],
        'I' => [7, 2, 2, 2, 7],
        'J' => [1, 1, 1, 5, 2],
        'K' => [5, 5, 6, 5, 5],
        'L' => [4, 4, 4, 4, 7],
        'M' => [5, 7, 7, 5, 5],
        'N' => [6, 5, 5, 5, 5],
        'O' => [2, 5, 5, 5, 2],
        'P' => [6, 5, 6, 4, 4],
        'Q' => [2, 5, 5, 6, 3],
        'R' => [6, 5, 6, 5, 5],
        'S' => [3, 4, 2, 1, 6],
        'T' => [7, 2, 2, 2, 2],
        'U' => [5, 5, 5, 5, 7],
        'V' => [5, 5, 5, 5, 2],
        'W' => [5, 5, 7, 7, 5],
        'X' => [5, 5, 2, 5, 5],
        'Y' => [5, 5, 2, 2, 2],
        'Z' => [7, 1, 2, 4, 7],
        _ => [0; 5],
    }
}

/// Width in pixels of `text` drawn at `scale`.
pub fn text_width(text: &str, scale: u32) -> u32 {
    (text.chars().count() as u32 * 4).saturating_sub(1) * scale
}

impl Canvas {
    /// Draws `text` with its top-left corner at (x, y).
    pub fn text(&mut self, x: i64, y: i64, text: &str, color: [u8; 3], scale: u32) {
        let s = scale.max(1) as i64;
        for (i, c) in text.chars().enumerate() {
            let ox = x + i as i64 * 4 * s;
            for (row, bits) in glyph(c).iter().enumerate() {
                for col in 0..3 {
                    if bits & (4 >> col) != 0 {
                        for dy in 0..s {
                            for dx in 0..s {
                                self.put(ox + col * s + dx, y + row as i64 * s + dy, color);
                            }
                        }
                    }
                }
            }
        }
    }

    /// Text on a filled label box (1 px margin), for reading over an image.
    pub fn label(&mut self, x: i64, y: i64, text: &str, color: [u8; 3], background: [u8; 3], scale: u32) {
        let (w, h) = (text_width(text, scale) as i64 + 2, 5 * scale as i64 + 2);
        for yy in y..y + h {
            for xx in x..x + w {
                self.put(xx, yy, background);
            }
        }
        self.text(x + 1, y + 1, text, color, scale);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn text_sets_the_glyph_pixels() {
        let mut c = Canvas::new(16, 8, [0, 0, 0]);
        c.text(0, 0, "1.", [255, 255, 255], 1);
        let on = |x: usize, y: usize| c.rgb[(y * 16 + x) * 3] == 255;
        // '1' is 010 / 110 / 010 / 010 / 111; '.' has one pixel in the middle of its bottom row.
        assert!(on(1, 0) && !on(0, 0) && on(0, 1) && on(0, 4) && on(2, 4));
        assert!(on(5, 4) && !on(5, 3));
        assert_eq!(text_width("1.", 2), 14);
    }
}
