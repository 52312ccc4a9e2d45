//! Text from the embedded 8x8 bitmap font, blitted pixel by pixel: no system fonts, so a
//! picture renders the same on every machine, headless or not.

use super::Rgb;
use font8x8::legacy::BASIC_LEGACY;
use tiny_skia::{Pixmap, PremultipliedColorU8};

/// Side of one glyph cell at scale 1, in pixels.
pub const GLYPH: u32 = 8;

/// Width in pixels of `s` at integer `scale` (one cell per character).
pub fn text_width(s: &str, scale: u32) -> u32 {
    s.chars().count() as u32 * GLYPH * scale
}

/// Draws `s` with its top-left corner at pixel (x, y), opaque; characters outside ASCII
/// show as '?', pixels outside the pixmap are dropped.
pub fn draw_text(pixmap: &mut Pixmap, s: &str, x: i32, y: i32, scale: u32, colour: Rgb) {
    let (w, h) = (pixmap.width() as i32, pixmap.height() as i32);
    let c = PremultipliedColorU8::from_rgba(colour[0], colour[1], colour[2], 255)
        .expect("opaque colours are valid premultiplied colours");
    let scale = scale.max(1) as i32;
    let pixels = pixmap.pixels_mut();
    for (k, ch) in s.chars().enumerate() {
        let glyph = BASIC_LEGACY[if ch.is_ascii() {
            ch as usize
        } else {
            '?' as usize
        }];
        let gx = x + k as i32 * GLYPH as i32 * scale;
        for (row, bits) in glyph.iter().enumerate() {
            for col in 0..8 {
                // Bit 0 is the leftmost pixel of the row.
                if bits & (1 << col) == 0 {
                    continue;
                }
                for dy in 0..scale {
                    for dx in 0..scale {
                        let px = gx + col * scale + dx;
                        let py = y + row as i32 * scale + dy;
                        if (0..w).contains(&px) && (0..h).contains(&py) {
                            pixels[(py * w + px) as usize] = c;
                        }
                    }
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn glyph_bits_land_left_to_right() {
        let mut p = Pixmap::new(16, 16).unwrap();
        // 'I' is [0x1E, 0x0C, ...]: row 0 has bits 1..=4 set.
        draw_text(&mut p, "I", 0, 0, 1, [255, 0, 0]);
        let row0: Vec<bool> = (0..8)
            .map(|x| p.pixel(x, 0).unwrap().alpha() == 255)
            .collect();
        assert_eq!(
            row0,
            [false, true, true, true, true, false, false, false],
            "row 0 of 'I'"
        );
        assert_eq!(text_width("abc", 2), 48);
    }
}
