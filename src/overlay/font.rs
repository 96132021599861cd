//! The overlay's text: a 5x7 bitmap face — digits, lower-case letters
//! (drawn as capitals) and a little punctuation, what ids and the legend
//! need — and the drawing of text with it on a `Canvas`, on a dark box,
//! one dot of the face a square of `Canvas::dot` pixels.

use image::Rgb;

use super::canvas::Canvas;
use super::style::SHADOW;

/// Glyph width in dots.
pub const WIDTH: usize = 5;
/// Glyph height in dots.
pub const HEIGHT: usize = 7;

/// Rows of a glyph, top first; bit 4 is the leftmost dot.
pub type Glyph = [u8; HEIGHT];

/// The glyph of `c`; unknown characters are a hollow box.
pub fn glyph(c: char) -> Glyph {
    lookup(c).unwrap_or([0x1F, 0x11, 0x11, 0x11, 0x11, 0x11, 0x1F])
}

/// The glyph of `c`, if the face has one.
pub fn lookup(c: char) -> Option<Glyph> {
    let c = c.to_ascii_uppercase();
    let rows: [&str; HEIGHT] = match c {
        ' ' => ["     "; 7],
        '0' => [
            " ### ", "#   #", "#  ##", "# # #", "##  #", "#   #", " ### ",
        ],
        '1' => [
            "  #  ", " ##  ", "  #  ", "  #  ", "  #  ", "  #  ", " ### ",
        ],
        '2' => [
            " ### ", "#   #", "    #", "   # ", "  #  ", " #   ", "#####",
        ],
        '3' => [
            "#####", "   # ", "  #  ", "   # ", "    #", "#   #", " ### ",
        ],
        '4' => [
            "   # ", "  ## ", " # # ", "#  # ", "#####", "   # ", "   # ",
        ],
        '5' => [
            "#####", "#    ", "#### ", "    #", "    #", "#   #", " ### ",
        ],
        '6' => [
            "  ## ", " #   ", "#    ", "#### ", "#   #", "#   #", " ### ",
        ],
        '7' => [
            "#####", "    #", "   # ", "  #  ", " #   ", " #   ", " #   ",
        ],
        '8' => [
            " ### ", "#   #", "#   #", " ### ", "#   #", "#   #", " ### ",
        ],
        '9' => [
            " ### ", "#   #", "#   #", " ####", "    #", "   # ", " ##  ",
        ],
        'A' => [
            " ### ", "#   #", "#   #", "#####", "#   #", "#   #", "#   #",
        ],
        'B' => [
            "#### ", "#   #", "#   #", "#### ", "#   #", "#   #", "#### ",
        ],
        'C' => [
            " ### ", "#   #", "#    ", "#    ", "#    ", "#   #", " ### ",
        ],
        'D' => [
            "###  ", "#  # ", "#   #", "#   #", "#   #", "#  # ", "###  ",
        ],
        'E' => [
            "#####", "#    ", "#    ", "#### ", "#    ", "#    ", "#####",
        ],
        'F' => [
            "#####", "#    ", "#    ", "#### ", "#    ", "#    ", "#    ",
        ],
        'G' => [
            " ### ", "#   #", "#    ", "# ###", "#   #", "#   #", " ####",
        ],
        'H' => [
            "#   #", "#   #", "#   #", "#####", "#   #", "#   #", "#   #",
        ],
        'I' => [
            " ### ", "  #  ", "  #  ", "  #  ", "  #  ", "  #  ", " ### ",
        ],
        'J' => [
            "  ###", "   # ", "   # ", "   # ", "   # ", "#  # ", " ##  ",
        ],
        'K' => [
            "#   #", "#  # ", "# #  ", "##   ", "# #  ", "#  # ", "#   #",
        ],
        'L' => [
            "#    ", "#    ", "#    ", "#    ", "#    ", "#    ", "#####",
        ],
        'M' => [
            "#   #", "## ##", "# # #", "# # #", "#   #", "#   #", "#   #",
        ],
        'N' => [
            "#   #", "#   #", "##  #", "# # #", "#  ##", "#   #", "#   #",
        ],
        'O' => [
            " ### ", "#   #", "#   #", "#   #", "#   #", "#   #", " ### ",
        ],
        'P' => [
            "#### ", "#   #", "#   #", "#### ", "#    ", "#    ", "#    ",
        ],
        'Q' => [
            " ### ", "#   #", "#   #", "#   #", "# # #", "#  # ", " ## #",
        ],
        'R' => [
            "#### ", "#   #", "#   #", "#### ", "# #  ", "#  # ", "#   #",
        ],
        'S' => [
            " ####", "#    ", "#    ", " ### ", "    #", "    #", "#### ",
        ],
        'T' => [
            "#####", "  #  ", "  #  ", "  #  ", "  #  ", "  #  ", "  #  ",
        ],
        'U' => [
            "#   #", "#   #", "#   #", "#   #", "#   #", "#   #", " ### ",
        ],
        'V' => [
            "#   #", "#   #", "#   #", "#   #", "#   #", " # # ", "  #  ",
        ],
        'W' => [
            "#   #", "#   #", "#   #", "# # #", "# # #", "# # #", " # # ",
        ],
        'X' => [
            "#   #", "#   #", " # # ", "  #  ", " # # ", "#   #", "#   #",
        ],
        'Y' => [
            "#   #", "#   #", " # # ", "  #  ", "  #  ", "  #  ", "  #  ",
        ],
        'Z' => [
            "#####", "    #", "   # ", "  #  ", " #   ", "#    ", "#####",
        ],
        '_' => [
            "     ", "     ", "     ", "     ", "     ", "     ", "#####",
        ],
        '-' => [
            "     ", "     ", "     ", "#####", "     ", "     ", "     ",
        ],
        '.' => [
            "     ", "     ", "     ", "     ", "     ", " ##  ", " ##  ",
        ],
        ':' => [
            "     ", " ##  ", " ##  ", "     ", " ##  ", " ##  ", "     ",
        ],
        '/' => [
            "     ", "    #", "   # ", "  #  ", " #   ", "#    ", "     ",
        ],
        _ => return None,
    };
    let mut g = [0u8; HEIGHT];
    for (row, bits) in rows.iter().zip(g.iter_mut()) {
        *bits = row
            .bytes()
            .fold(0, |acc, b| (acc << 1) | u8::from(b == b'#'));
    }
    Some(g)
}

impl Canvas {
    pub(super) fn text_height(&self) -> u32 {
        (HEIGHT as u32 + 2) * self.dot
    }

    pub(super) fn text_width(&self, text: &str) -> u32 {
        (text.chars().count() as u32 * (WIDTH as u32 + 1) + 1) * self.dot
    }

    /// `text` with its top-left corner at (x, y), on a dark box.
    pub(super) fn text(&mut self, x: i64, y: i64, text: &str, c: Rgb<u8>) {
        let d = i64::from(self.dot);
        let (w, h) = (
            i64::from(self.text_width(text)),
            i64::from(self.text_height()),
        );
        self.fill_rect(x, y, x + w - 1, y + h - 1, SHADOW);
        for (i, ch) in text.chars().enumerate() {
            let gx = x + d + i as i64 * (WIDTH as i64 + 1) * d;
            let gy = y + d;
            for (row, bits) in glyph(ch).iter().enumerate() {
                for col in 0..WIDTH {
                    if bits & (1 << (WIDTH - 1 - col)) != 0 {
                        let (px, py) = (gx + col as i64 * d, gy + row as i64 * d);
                        self.fill_rect(px, py, px + d - 1, py + d - 1, c);
                    }
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::contract::Status;

    #[test]
    fn the_face_has_every_character_the_legend_and_ids_use() {
        for s in Status::ALL {
            for c in s.as_str().chars() {
                assert!(lookup(c).is_some(), "{c:?}");
            }
        }
        for c in "0123456789 grasp points no ring".chars() {
            assert!(lookup(c).is_some(), "{c:?}");
        }
        // Distinct digits.
        let mut digits: Vec<_> = ('0'..='9').map(glyph).collect();
        digits.sort();
        digits.dedup();
        assert_eq!(digits.len(), 10);
        assert_eq!(glyph('1')[6], 0b01110);
    }
}
