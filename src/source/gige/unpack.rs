//! Camera pixels to 8-bit grey: Mono8 as is; Mono12, Mono12Packed and
//! Mono16 reduced by a shift or a range. Pure functions over byte slices.

use image::GrayImage;

use crate::source::gige_config::{PixelFormatName, ToEightBits};

/// Bytes an image of `pixels` pixels occupies in `format`.
pub fn image_bytes(format: PixelFormatName, pixels: usize) -> usize {
    match format {
        PixelFormatName::Mono8 => pixels,
        PixelFormatName::Mono12 | PixelFormatName::Mono16 => 2 * pixels,
        PixelFormatName::Mono12Packed => (3 * pixels).div_ceil(2),
    }
}

/// One raw value to 8 bits.
///
/// ```
/// use fibregrasp::source::gige::reduce;
/// use fibregrasp::source::gige_config::ToEightBits;
/// assert_eq!(reduce(0x0abc, ToEightBits::Shift(4)), 0xab);
/// assert_eq!(reduce(0x0fff, ToEightBits::Shift(3)), 255); // saturates
/// let r = ToEightBits::Range { lo: 100, hi: 1120 };
/// assert_eq!((reduce(50, r), reduce(100, r), reduce(610, r), reduce(4000, r)), (0, 0, 128, 255));
/// ```
#[inline]
pub fn reduce(v: u16, how: ToEightBits) -> u8 {
    match how {
        ToEightBits::Shift(s) => (u32::from(v) >> s).min(255) as u8,
        ToEightBits::Range { lo, hi } => {
            let v = v.clamp(lo, hi);
            let span = u32::from(hi - lo);
            ((u32::from(v - lo) * 255 + span / 2) / span) as u8
        }
    }
}

/// Converts a camera image of `width × height` pixels to grey; `data` may be
/// longer than the image (the rest is ignored), never shorter.
pub fn to_gray(
    data: &[u8],
    width: u32,
    height: u32,
    format: PixelFormatName,
    how: Option<ToEightBits>,
) -> Result<GrayImage, String> {
    let pixels = width as usize * height as usize;
    let need = image_bytes(format, pixels);
    if data.len() < need {
        return Err(format!(
            "{} bytes for a {width}×{height} {} image that needs {need}",
            data.len(),
            format.genicam()
        ));
    }
    let how = how.unwrap_or(ToEightBits::Shift(format.bits().saturating_sub(8)));
    let out: Vec<u8> = match format {
        PixelFormatName::Mono8 => data[..need].to_vec(),
        PixelFormatName::Mono12 | PixelFormatName::Mono16 => data[..need]
            .chunks_exact(2)
            .map(|p| reduce(u16::from_le_bytes([p[0], p[1]]), how))
            .collect(),
        PixelFormatName::Mono12Packed => {
            // GigE Vision Mono12Packed: B0 = P0[11:4], B1 = P1[3:0]<<4 | P0[3:0], B2 = P1[11:4].
            let mut out = Vec::with_capacity(pixels + 1);
            for t in data[..need].chunks(3) {
                let b1 = t.get(1).copied().unwrap_or(0);
                out.push(reduce((u16::from(t[0]) << 4) | u16::from(b1 & 0x0f), how));
                if let Some(&b2) = t.get(2) {
                    out.push(reduce((u16::from(b2) << 4) | u16::from(b1 >> 4), how));
                }
            }
            out.truncate(pixels);
            out
        }
    };
    GrayImage::from_raw(width, height, out).ok_or_else(|| "image size overflow".to_string())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The obvious packer, the inverse of the spec'd layout.
    fn pack12(values: &[u16]) -> Vec<u8> {
        let mut out = Vec::new();
        for pair in values.chunks(2) {
            let p0 = pair[0];
            let p1 = pair.get(1).copied().unwrap_or(0);
            out.push((p0 >> 4) as u8);
            out.push(((p1 & 0xf) << 4 | (p0 & 0xf)) as u8);
            if pair.len() == 2 {
                out.push((p1 >> 4) as u8);
            }
        }
        out
    }

    #[test]
    fn mono8_is_copied() {
        let data: Vec<u8> = (0..12).collect();
        let g = to_gray(&data, 4, 3, PixelFormatName::Mono8, None).unwrap();
        assert_eq!(g.as_raw(), &data);
        assert_eq!(g.get_pixel(1, 2).0[0], 9);
    }

    #[test]
    fn mono12_and_mono16_keep_the_top_bits_by_default() {
        let raw: [u16; 4] = [0x0000, 0x0123, 0x0abc, 0x0fff];
        let bytes: Vec<u8> = raw.iter().flat_map(|v| v.to_le_bytes()).collect();
        let g = to_gray(&bytes, 2, 2, PixelFormatName::Mono12, None).unwrap();
        assert_eq!(g.as_raw(), &[0x00, 0x12, 0xab, 0xff]);
        let raw16: [u16; 2] = [0xab12, 0x00ff];
        let bytes: Vec<u8> = raw16.iter().flat_map(|v| v.to_le_bytes()).collect();
        let g = to_gray(&bytes, 2, 1, PixelFormatName::Mono16, None).unwrap();
        assert_eq!(g.as_raw(), &[0xab, 0x00]);
    }

    #[test]
    fn mono12_packed_unpacks_odd_and_even_widths() {
        for (w, h) in [(4u32, 2u32), (3, 3), (1, 1), (5, 1)] {
            let values: Vec<u16> = (0..w * h).map(|i| ((i * 733 + 17) % 4096) as u16).collect();
            let packed = pack12(&values);
            assert_eq!(
                packed.len(),
                image_bytes(PixelFormatName::Mono12Packed, values.len())
            );
            let how = ToEightBits::Range { lo: 0, hi: 4095 };
            let g = to_gray(&packed, w, h, PixelFormatName::Mono12Packed, Some(how)).unwrap();
            let want: Vec<u8> = values.iter().map(|&v| reduce(v, how)).collect();
            assert_eq!(g.as_raw(), &want, "{w}×{h}");
        }
    }

    #[test]
    fn a_short_buffer_is_an_error_not_a_panic() {
        let e = to_gray(&[0u8; 5], 3, 2, PixelFormatName::Mono8, None).unwrap_err();
        assert!(e.contains("needs 6"), "{e}");
        let e = to_gray(&[0u8; 8], 3, 2, PixelFormatName::Mono12Packed, None).unwrap_err();
        assert!(e.contains("needs 9"), "{e}");
    }
}
