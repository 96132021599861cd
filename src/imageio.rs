//! Reading image files into 8-bit grey, within limits.
//!
//! Everything the analysis sees passes through here: [`read_gray`] for files,
//! [`decode_gray`] for bytes already in memory. Both check the header against
//! [`ImageLimits`] before decoding any pixels.

use std::fs::File;
use std::io::{BufRead, BufReader, Cursor, Read, Seek, SeekFrom};
use std::path::Path;

use image::{
    ColorType, DynamicImage, GrayImage, ImageBuffer, ImageDecoder, ImageFormat, ImageReader,
    Limits, Luma,
};
use serde::{Deserialize, Serialize};

use crate::validate::{check, ParamError};

/// Limits on, and conversion of, input images (`[image]` in the config).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields, default)]
pub struct ImageLimits {
    /// Largest accepted width (px); a little above the sensor's 2452.
    pub max_width: u32,
    /// Largest accepted height (px); a little above the sensor's 2056.
    pub max_height: u32,
    /// For 16-bit images: the bit depth the data really has (e.g. 12), used to
    /// scale to 8 bits; `0` scales by the image's actual range.
    pub bit_depth: u8,
}

impl Default for ImageLimits {
    fn default() -> Self {
        ImageLimits {
            max_width: 4096,
            max_height: 4096,
            bit_depth: 0,
        }
    }
}

impl ImageLimits {
    /// Checks the values, naming the first bad key.
    pub fn validate(&self) -> Result<(), ParamError> {
        check((1..=65_536).contains(&self.max_width), "max_width", || {
            format!("must be within 1..=65536, got {}", self.max_width)
        })?;
        check(
            (1..=65_536).contains(&self.max_height),
            "max_height",
            || format!("must be within 1..=65536, got {}", self.max_height),
        )?;
        check(
            self.bit_depth == 0 || (8..=16).contains(&self.bit_depth),
            "bit_depth",
            || format!("must be 0 (actual range) or 8..=16, got {}", self.bit_depth),
        )
    }
}

/// Why an image could not be read, with the file (or other origin) it came from.
#[derive(Debug, thiserror::Error)]
#[error("{origin}: {kind}")]
pub struct ImageError {
    /// The file's path, or a description of where the bytes came from.
    pub origin: String,
    /// What went wrong.
    pub kind: ImageErrorKind,
}

/// What went wrong reading an image.
#[derive(Debug, thiserror::Error)]
pub enum ImageErrorKind {
    /// The file cannot be opened or read.
    #[error("cannot read: {0}")]
    Io(#[from] std::io::Error),
    /// The content is none of the supported formats.
    #[error("not a supported image (PNG, TIFF, BMP, PGM/PNM or JPEG)")]
    UnknownFormat,
    /// The header announces a width or height of zero.
    #[error("the image is empty ({width}x{height} pixels)")]
    Empty {
        /// Width from the header.
        width: u32,
        /// Height from the header.
        height: u32,
    },
    /// The header announces more pixels than the configured limits allow.
    #[error(
        "{width}x{height} pixels exceeds the limit of {max_width}x{max_height} \
         (`image.max_width` / `image.max_height`)"
    )]
    TooLarge {
        /// Width from the header.
        width: u32,
        /// Height from the header.
        height: u32,
        /// The configured `max_width`.
        max_width: u32,
        /// The configured `max_height`.
        max_height: u32,
    },
    /// A pixel type that cannot be turned into grey levels without guessing.
    #[error("unsupported pixel type {0:?} (8- or 16-bit grey or colour is supported)")]
    PixelType(image::ColorType),
    /// The file is truncated or corrupt, or uses a feature the decoder lacks.
    #[error("cannot decode: {0}")]
    Decode(String),
}

impl ImageError {
    fn new(origin: &str, kind: ImageErrorKind) -> Self {
        ImageError {
            origin: origin.to_string(),
            kind,
        }
    }
}

/// Reads an image file into 8-bit grey.
///
/// The format is told from the content (PNG, TIFF, BMP, PGM/PNM, JPEG), not
/// the file name. See [`decode_gray`] for the conversion and the limits.
pub fn read_gray(path: &Path, limits: &ImageLimits) -> Result<GrayImage, ImageError> {
    let origin = path.display().to_string();
    let file = File::open(path).map_err(|e| ImageError::new(&origin, ImageErrorKind::Io(e)))?;
    read_gray_file(file, &origin, limits)
}

/// Reads an image from a file already open (e.g. one its opener checked to
/// be a regular file); `origin` names it in errors. As [`read_gray`].
pub fn read_gray_file(
    file: File,
    origin: &str,
    limits: &ImageLimits,
) -> Result<GrayImage, ImageError> {
    decode_reader(BufReader::new(file), origin, limits)
}

/// Decodes an image held in memory into 8-bit grey; errors name it "image data".
///
/// - The header is read first: an image wider or higher than the limits, or of
///   zero size, is refused before any pixel buffer is allocated, and the
///   decoders are given an allocation limit as well, so a hostile file cannot
///   make the process allocate gigabytes.
/// - Colour is converted to luma (Rec. 709 weights); alpha is dropped.
/// - 16-bit samples are scaled to 8 bits: with `bit_depth` 0 by the image's
///   actual range (its darkest sample becomes 0, its brightest 255; a
///   constant image keeps its level, `v / 257`), otherwise by the configured
///   bit depth, e.g. 12-bit data in 16-bit words: `v · 255 / 4095`, values
///   above 4095 clipped to 255.
/// - 32-bit float images are refused: their range is unknown.
///
/// ```
/// use fibregrasp::imageio::{decode_gray, ImageLimits};
/// let mut png = Vec::new();
/// image::GrayImage::from_pixel(3, 2, image::Luma([7]))
///     .write_to(&mut std::io::Cursor::new(&mut png), image::ImageFormat::Png)
///     .unwrap();
/// let img = decode_gray(&png, &ImageLimits::default()).unwrap();
/// assert_eq!((img.width(), img.height(), img[(2, 1)].0[0]), (3, 2, 7));
/// ```
pub fn decode_gray(bytes: &[u8], limits: &ImageLimits) -> Result<GrayImage, ImageError> {
    decode_reader(Cursor::new(bytes), "image data", limits)
}

/// Decodes from any seekable reader; `origin` names it in errors.
fn decode_reader<R: BufRead + Seek>(
    reader: R,
    origin: &str,
    limits: &ImageLimits,
) -> Result<GrayImage, ImageError> {
    let err = |kind| ImageError::new(origin, kind);
    let mut reader = ImageReader::new(reader)
        .with_guessed_format()
        .map_err(|e| err(ImageErrorKind::Io(e)))?;
    match reader.format() {
        None => return Err(err(ImageErrorKind::UnknownFormat)),
        Some(ImageFormat::Jpeg) => {
            // The JPEG decoder fills a truncated scan with grey and reports
            // success; a half-written frame must not be analysed as if whole.
            let mut inner = reader.into_inner();
            let ends_whole =
                jpeg_has_end_marker(&mut inner).map_err(|e| err(ImageErrorKind::Io(e)))?;
            if !ends_whole {
                return Err(err(ImageErrorKind::Decode(
                    "the file is truncated (no JPEG end-of-image marker)".to_string(),
                )));
            }
            reader = ImageReader::with_format(inner, ImageFormat::Jpeg);
        }
        Some(_) => {}
    }
    // Headers are read with the allocation limit only, so that an oversized
    // image is reported with its dimensions rather than as a bare limit error.
    let max_alloc = decode_budget(limits);
    let mut header_limits = Limits::default();
    header_limits.max_alloc = Some(max_alloc);
    reader.limits(header_limits);
    let mut decoder = reader
        .into_decoder()
        .map_err(|e| err(decode_error_kind(e)))?;

    let (width, height) = decoder.dimensions();
    if width == 0 || height == 0 {
        return Err(err(ImageErrorKind::Empty { width, height }));
    }
    if width > limits.max_width || height > limits.max_height {
        return Err(err(ImageErrorKind::TooLarge {
            width,
            height,
            max_width: limits.max_width,
            max_height: limits.max_height,
        }));
    }
    let color = decoder.color_type();
    if matches!(color, ColorType::Rgb32F | ColorType::Rgba32F) {
        return Err(err(ImageErrorKind::PixelType(color)));
    }
    let mut pixel_limits = Limits::default();
    pixel_limits.max_image_width = Some(limits.max_width);
    pixel_limits.max_image_height = Some(limits.max_height);
    pixel_limits.max_alloc = Some(max_alloc);
    pixel_limits
        .reserve(decoder.total_bytes())
        .and_then(|()| decoder.set_limits(pixel_limits))
        .map_err(|e| err(decode_error_kind(e)))?;

    let image = DynamicImage::from_decoder(decoder).map_err(|e| err(decode_error_kind(e)))?;
    to_gray8(image, limits.bit_depth).map_err(err)
}

/// Whether a JPEG stream's end-of-image marker (`FF D9`) lies within its
/// last 64 bytes (a little trailing padding is tolerated). Inside the
/// entropy-coded data `FF` is always followed by `00` or a restart marker, so
/// `FF D9` there can only be the real end. Leaves the reader at the start.
fn jpeg_has_end_marker<R: Read + Seek>(r: &mut R) -> std::io::Result<bool> {
    let len = r.seek(SeekFrom::End(0))?;
    let tail = len.min(64);
    r.seek(SeekFrom::Start(len - tail))?;
    let mut buf = Vec::with_capacity(tail as usize);
    r.by_ref().take(tail).read_to_end(&mut buf)?;
    r.seek(SeekFrom::Start(0))?;
    Ok(buf.windows(2).any(|w| w == [0xFF, 0xD9]))
}

/// Bytes a decoder may allocate: the largest accepted image at 8 bytes per
/// pixel (16-bit RGBA, the widest supported type) plus room for the
/// decoders' own tables.
fn decode_budget(limits: &ImageLimits) -> u64 {
    u64::from(limits.max_width) * u64::from(limits.max_height) * 8 + (64 << 20)
}

fn decode_error_kind(e: image::ImageError) -> ImageErrorKind {
    match e {
        image::ImageError::IoError(io) if io.kind() == std::io::ErrorKind::UnexpectedEof => {
            ImageErrorKind::Decode("the file is truncated".to_string())
        }
        image::ImageError::IoError(io) => ImageErrorKind::Io(io),
        image::ImageError::Unsupported(u) => ImageErrorKind::Decode(u.to_string()),
        other => ImageErrorKind::Decode(other.to_string()),
    }
}

/// Converts a decoded image to 8-bit grey (see [`decode_gray`]).
fn to_gray8(image: DynamicImage, bit_depth: u8) -> Result<GrayImage, ImageErrorKind> {
    match image {
        DynamicImage::ImageLuma8(g) => Ok(g),
        DynamicImage::ImageLumaA8(_) | DynamicImage::ImageRgb8(_) | DynamicImage::ImageRgba8(_) => {
            Ok(image.to_luma8())
        }
        DynamicImage::ImageLuma16(g) => Ok(scale16(&g, bit_depth)),
        DynamicImage::ImageLumaA16(_)
        | DynamicImage::ImageRgb16(_)
        | DynamicImage::ImageRgba16(_) => Ok(scale16(&image.to_luma16(), bit_depth)),
        other => Err(ImageErrorKind::PixelType(other.color())),
    }
}

/// Scales 16-bit grey to 8 bits: by the configured bit depth, or (`0`) by the
/// image's actual range.
fn scale16(img: &ImageBuffer<Luma<u16>, Vec<u16>>, bit_depth: u8) -> GrayImage {
    let (lo, hi) = if bit_depth == 0 {
        let (mut lo, mut hi) = (u16::MAX, 0u16);
        for &v in img.as_raw() {
            lo = lo.min(v);
            hi = hi.max(v);
        }
        if lo == hi {
            // Nothing to stretch: keep the level as the full 16-bit range has it.
            (0, u16::MAX)
        } else {
            (lo, hi)
        }
    } else {
        (0, ((1u32 << bit_depth) - 1) as u16)
    };
    let (lo, span) = (u32::from(lo), u32::from(hi) - u32::from(lo));
    let data = img
        .as_raw()
        .iter()
        .map(|&v| {
            let v = u32::from(v).clamp(lo, lo + span) - lo;
            ((v * 255 + span / 2) / span) as u8
        })
        .collect();
    GrayImage::from_raw(img.width(), img.height(), data).expect("same dimensions")
}

#[cfg(test)]
mod tests {
    use super::*;
    use image::codecs::pnm::{PnmEncoder, PnmSubtype, SampleEncoding};
    use image::{ImageEncoder, Rgb, RgbImage};

    /// An 8-bit test pattern: every pixel a different-ish grey.
    fn pattern8(w: u32, h: u32) -> GrayImage {
        GrayImage::from_fn(w, h, |x, y| Luma([((x * 37 + y * 11) % 256) as u8]))
    }

    fn write(
        dir: &Path,
        name: &str,
        img: &DynamicImage,
        format: ImageFormat,
    ) -> std::path::PathBuf {
        let path = dir.join(name);
        img.save_with_format(&path, format).unwrap();
        path
    }

    fn limits() -> ImageLimits {
        ImageLimits::default()
    }

    #[test]
    fn lossless_8bit_formats_read_back_exactly() {
        let dir = tempfile::tempdir().unwrap();
        let src = pattern8(23, 17);
        let img = DynamicImage::ImageLuma8(src.clone());
        for (name, format) in [
            ("a.png", ImageFormat::Png),
            ("a.tif", ImageFormat::Tiff),
            ("a.bmp", ImageFormat::Bmp),
        ] {
            let path = write(dir.path(), name, &img, format);
            let got = read_gray(&path, &limits()).unwrap_or_else(|e| panic!("{e}"));
            assert_eq!(got, src, "{name}");
        }
    }

    #[test]
    fn pgm_reads_back_exactly_whatever_the_extension() {
        let dir = tempfile::tempdir().unwrap();
        let src = pattern8(9, 5);
        let mut bytes = Vec::new();
        PnmEncoder::new(&mut bytes)
            .with_subtype(PnmSubtype::Graymap(SampleEncoding::Binary))
            .write_image(src.as_raw(), 9, 5, image::ExtendedColorType::L8)
            .unwrap();
        assert!(bytes.starts_with(b"P5"));
        // The format is told from the content, not the name.
        let path = dir.path().join("frame.dat");
        std::fs::write(&path, &bytes).unwrap();
        assert_eq!(read_gray(&path, &limits()).unwrap(), src);
        assert_eq!(decode_gray(&bytes, &limits()).unwrap(), src);
    }

    #[test]
    fn jpeg_reads_back_approximately() {
        let dir = tempfile::tempdir().unwrap();
        // Smooth content, so that JPEG's loss stays small.
        let src = GrayImage::from_fn(32, 24, |x, _| Luma([(x * 6) as u8 + 20]));
        let path = write(
            dir.path(),
            "a.jpg",
            &DynamicImage::ImageLuma8(src.clone()),
            ImageFormat::Jpeg,
        );
        let got = read_gray(&path, &limits()).unwrap();
        assert_eq!(got.dimensions(), src.dimensions());
        let worst = got
            .pixels()
            .zip(src.pixels())
            .map(|(a, b)| (i32::from(a.0[0]) - i32::from(b.0[0])).abs())
            .max()
            .unwrap();
        assert!(worst <= 8, "JPEG error {worst}");
    }

    #[test]
    fn colour_becomes_luma() {
        let dir = tempfile::tempdir().unwrap();
        let mut rgb = RgbImage::new(3, 1);
        rgb.put_pixel(0, 0, Rgb([255, 0, 0]));
        rgb.put_pixel(1, 0, Rgb([0, 255, 0]));
        rgb.put_pixel(2, 0, Rgb([90, 90, 90]));
        for (name, format) in [("c.png", ImageFormat::Png), ("c.bmp", ImageFormat::Bmp)] {
            let path = write(
                dir.path(),
                name,
                &DynamicImage::ImageRgb8(rgb.clone()),
                format,
            );
            let got = read_gray(&path, &limits()).unwrap();
            // Rec. 709 weights: red 0.2126, green 0.7152; grey stays grey.
            assert_eq!(got.as_raw(), &vec![54, 182, 90], "{name}");
        }
    }

    fn ramp16(values: &[u16]) -> DynamicImage {
        let img =
            ImageBuffer::<Luma<u16>, _>::from_raw(values.len() as u32, 1, values.to_vec()).unwrap();
        DynamicImage::ImageLuma16(img)
    }

    #[test]
    fn sixteen_bit_is_scaled_by_its_actual_range() {
        let dir = tempfile::tempdir().unwrap();
        let img = ramp16(&[1000, 1500, 2000, 3000]);
        for (name, format) in [
            ("w.png", ImageFormat::Png),
            ("w.tif", ImageFormat::Tiff),
            ("w.pgm", ImageFormat::Pnm),
        ] {
            let path = write(dir.path(), name, &img, format);
            let got = read_gray(&path, &limits()).unwrap_or_else(|e| panic!("{e}"));
            // 1000..=3000 stretched to 0..=255.
            assert_eq!(got.as_raw(), &vec![0, 64, 128, 255], "{name}");
        }
    }

    #[test]
    fn sixteen_bit_is_scaled_by_the_configured_bit_depth() {
        let dir = tempfile::tempdir().unwrap();
        // 12-bit data in 16-bit words; 5000 is out of range and clips.
        let path = write(
            dir.path(),
            "d.png",
            &ramp16(&[0, 1000, 2048, 4095, 5000]),
            ImageFormat::Png,
        );
        let twelve = ImageLimits {
            bit_depth: 12,
            ..limits()
        };
        let got = read_gray(&path, &twelve).unwrap();
        assert_eq!(got.as_raw(), &vec![0, 62, 128, 255, 255]);
        let sixteen = ImageLimits {
            bit_depth: 16,
            ..limits()
        };
        let got = read_gray(&path, &sixteen).unwrap();
        assert_eq!(got.as_raw(), &vec![0, 4, 8, 16, 19]);
    }

    #[test]
    fn constant_sixteen_bit_image_keeps_its_level() {
        let got = to_gray8(ramp16(&[25700, 25700]), 0).unwrap();
        assert_eq!(got.as_raw(), &vec![100, 100]);
    }

    #[test]
    fn sixteen_bit_colour_becomes_scaled_luma() {
        let img =
            ImageBuffer::<image::Rgb<u16>, _>::from_raw(2, 1, vec![0, 0, 0, 4000, 4000, 4000])
                .unwrap();
        let got = to_gray8(DynamicImage::ImageRgb16(img), 0).unwrap();
        assert_eq!(got.as_raw(), &vec![0, 255]);
    }

    fn encoded(img: &DynamicImage, format: ImageFormat) -> Vec<u8> {
        let mut bytes = Vec::new();
        img.write_to(&mut Cursor::new(&mut bytes), format).unwrap();
        bytes
    }

    #[test]
    fn truncated_files_are_errors_naming_the_file() {
        let dir = tempfile::tempdir().unwrap();
        // Noise does not compress, so the pixel data is most of the file.
        let noise = DynamicImage::ImageLuma8(GrayImage::from_fn(64, 64, |x, y| {
            Luma([((x * 7919 + y * 104729) % 251) as u8])
        }));
        for (name, format) in [
            ("t.png", ImageFormat::Png),
            ("t.tif", ImageFormat::Tiff),
            ("t.bmp", ImageFormat::Bmp),
            ("t.pgm", ImageFormat::Pnm),
            ("t.jpg", ImageFormat::Jpeg),
        ] {
            let bytes = encoded(&noise, format);
            let path = dir.path().join(name);
            std::fs::write(&path, &bytes[..bytes.len() / 2]).unwrap();
            let Err(e) = read_gray(&path, &limits()) else {
                panic!("{name}: a truncated file was accepted");
            };
            let msg = e.to_string();
            assert!(msg.starts_with(&path.display().to_string()), "{msg}");
            assert!(matches!(e.kind, ImageErrorKind::Decode(_)), "{name}: {msg}");
        }
    }

    #[test]
    fn corrupt_and_unknown_content_are_errors() {
        let png = encoded(
            &DynamicImage::ImageLuma8(pattern8(40, 40)),
            ImageFormat::Png,
        );
        // Garbage after a valid signature.
        let mut bad = png[..8].to_vec();
        bad.extend(std::iter::repeat_n(0xAB, 200));
        let e = decode_gray(&bad, &limits()).unwrap_err();
        assert!(matches!(e.kind, ImageErrorKind::Decode(_)), "{e}");
        // Damaged compressed data (the checksum no longer matches).
        let mut bad = png.clone();
        let mid = bad.len() / 2;
        for b in &mut bad[mid..mid + 16] {
            *b ^= 0x5A;
        }
        assert!(decode_gray(&bad, &limits()).is_err());
        // Not an image at all.
        let e = decode_gray(b"fibre,length\n1,2\n", &limits()).unwrap_err();
        assert!(matches!(e.kind, ImageErrorKind::UnknownFormat), "{e}");
        assert_eq!(e.origin, "image data");
        let e = decode_gray(b"", &limits()).unwrap_err();
        assert!(matches!(e.kind, ImageErrorKind::UnknownFormat), "{e}");
    }

    #[test]
    fn missing_file_names_the_file() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("nope.png");
        let e = read_gray(&path, &limits()).unwrap_err();
        assert!(matches!(e.kind, ImageErrorKind::Io(_)));
        assert!(e.to_string().contains("nope.png"), "{e}");
    }

    #[test]
    fn oversized_dimensions_are_refused() {
        let big = encoded(
            &DynamicImage::ImageLuma8(GrayImage::new(300, 20)),
            ImageFormat::Png,
        );
        let small = ImageLimits {
            max_width: 256,
            max_height: 256,
            bit_depth: 0,
        };
        let e = decode_gray(&big, &small).unwrap_err();
        assert!(
            matches!(
                e.kind,
                ImageErrorKind::TooLarge {
                    width: 300,
                    height: 20,
                    ..
                }
            ),
            "{e}"
        );
        assert!(e.to_string().contains("300x20"), "{e}");
        // Height too.
        let tall = encoded(
            &DynamicImage::ImageLuma8(GrayImage::new(20, 300)),
            ImageFormat::Tiff,
        );
        assert!(matches!(
            decode_gray(&tall, &small).unwrap_err().kind,
            ImageErrorKind::TooLarge { .. }
        ));
    }

    /// A BMP header announcing `w`x`h` 8-bit pixels, with no pixel data.
    fn hostile_bmp(w: i32, h: i32) -> Vec<u8> {
        let mut b = Vec::new();
        b.extend(b"BM");
        b.extend(1078u32.to_le_bytes()); // file size (a lie, like the rest)
        b.extend([0; 4]);
        b.extend(1078u32.to_le_bytes()); // pixel data offset
        b.extend(40u32.to_le_bytes()); // BITMAPINFOHEADER
        b.extend(w.to_le_bytes());
        b.extend(h.to_le_bytes());
        b.extend(1u16.to_le_bytes()); // planes
        b.extend(8u16.to_le_bytes()); // bits per pixel
        b.extend([0; 4]); // no compression
        b.extend([0; 4]);
        b.extend([0; 8]);
        b.extend(256u32.to_le_bytes()); // palette entries
        b.extend([0; 4]);
        for i in 0..=255u8 {
            b.extend([i, i, i, 0]);
        }
        b
    }

    #[test]
    fn hostile_header_is_refused_before_allocating() {
        // 60000 x 60000 would be 3.6 GB; the header alone is refused.
        let e = decode_gray(&hostile_bmp(60_000, 60_000), &limits()).unwrap_err();
        assert!(
            matches!(
                e.kind,
                ImageErrorKind::TooLarge {
                    width: 60_000,
                    height: 60_000,
                    ..
                }
            ),
            "{e}"
        );
        // Within the limits but without the pixel data: an error, not garbage.
        let e = decode_gray(&hostile_bmp(100, 100), &limits()).unwrap_err();
        assert!(matches!(e.kind, ImageErrorKind::Decode(_)), "{e}");
    }

    #[test]
    fn zero_size_images_are_errors() {
        for header in [&b"P5\n0 10\n255\n"[..], &b"P5\n10 0\n255\n"[..]] {
            let e = decode_gray(header, &limits()).unwrap_err();
            assert!(matches!(e.kind, ImageErrorKind::Empty { .. }), "{e}");
        }
        let e = decode_gray(&hostile_bmp(0, 5), &limits()).unwrap_err();
        assert!(e.to_string().starts_with("image data: "), "{e}");
    }

    #[test]
    fn float_images_are_refused() {
        let img = DynamicImage::ImageRgb32F(image::Rgb32FImage::new(2, 2));
        assert!(matches!(
            to_gray8(img, 0),
            Err(ImageErrorKind::PixelType(_))
        ));
    }
}
