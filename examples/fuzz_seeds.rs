//! Writes the seed corpora of the fuzz targets (`fuzz/corpus/<target>/`):
//! small synthetic scenes in every readable format (whole and truncated),
//! raw pixel buffers with the `raw_analysis` header, configuration files and
//! protocol request lines. Deterministic: the same files on every run.
//!
//! `cargo run --example fuzz_seeds -- fuzz/corpus`

use std::io::Cursor;
use std::path::{Path, PathBuf};

use fibregrasp::synth::{render, SceneSpec};
use image::{DynamicImage, GrayImage, ImageBuffer, ImageFormat, Luma, Rgb};

fn write(dir: &Path, name: &str, bytes: &[u8]) {
    std::fs::create_dir_all(dir).unwrap();
    std::fs::write(dir.join(name), bytes).unwrap();
}

fn encode(img: &DynamicImage, format: ImageFormat) -> Vec<u8> {
    let mut out = Vec::new();
    img.write_to(&mut Cursor::new(&mut out), format).unwrap();
    out
}

/// A small scene at 22 µm/px, so that millimetre fibres fit in few pixels.
fn scene(width: u32, height: u32, seed: u64, ring: bool) -> GrayImage {
    let spec = SceneSpec {
        width,
        height,
        um_per_px: 22.0,
        fibres_min: 2,
        fibres_max: 4,
        ring,
        ring_inner_diameter_um: 0.9 * (width.min(height) as f64) * 22.0,
        ..SceneSpec::default()
    };
    render(&spec, seed).image
}

fn images(dir: &Path) {
    let grey = scene(96, 72, 1, false);
    let dynamic = DynamicImage::ImageLuma8(grey.clone());
    for (name, format) in [
        ("scene.png", ImageFormat::Png),
        ("scene.tif", ImageFormat::Tiff),
        ("scene.bmp", ImageFormat::Bmp),
        ("scene.pgm", ImageFormat::Pnm),
        ("scene.jpg", ImageFormat::Jpeg),
    ] {
        let bytes = encode(&dynamic, format);
        write(dir, name, &bytes);
        write(
            dir,
            &format!("truncated-{name}"),
            &bytes[..bytes.len() * 2 / 3],
        );
    }
    // 16-bit grey with 12 significant bits, and colour.
    let wide: ImageBuffer<Luma<u16>, Vec<u16>> =
        ImageBuffer::from_fn(64, 48, |x, y| Luma([(grey[(x, y)].0[0] as u16) << 4]));
    write(
        dir,
        "wide16.png",
        &encode(&DynamicImage::ImageLuma16(wide.clone()), ImageFormat::Png),
    );
    write(
        dir,
        "wide16.tif",
        &encode(&DynamicImage::ImageLuma16(wide), ImageFormat::Tiff),
    );
    let colour: ImageBuffer<Rgb<u8>, Vec<u8>> = ImageBuffer::from_fn(64, 48, |x, y| {
        let v = grey[(x, y)].0[0];
        Rgb([v, v / 2, 255 - v])
    });
    write(
        dir,
        "colour.png",
        &encode(&DynamicImage::ImageRgb8(colour), ImageFormat::Png),
    );
    // A header announcing far more pixels than the limits allow.
    write(dir, "huge.pgm", b"P5\n100000 100000\n255\n\x00\x01\x02");
    write(dir, "empty.pgm", b"P5\n0 5\n255\n");
}

fn raw(dir: &Path) {
    let header = |w: u16, h: u16, flags: u8| {
        let mut v = w.to_le_bytes().to_vec();
        v.extend(h.to_le_bytes());
        v.push(flags);
        v
    };
    // Flags: bit 0 fixed threshold, bit 1 dark polarity, bit 2 ring, bit 3 22 µm/px.
    for (k, (w, h, flags, ring)) in [
        (128u16, 96u16, 0b1001u8 | (3 << 4), false),
        (128, 96, 0b1000, false),
        (120, 120, 0b1101 | (3 << 4), true),
        (16, 8, 0b0001, false),
    ]
    .into_iter()
    .enumerate()
    {
        let img = scene(w as u32, h as u32, 10 + k as u64, ring);
        let mut bytes = header(w, h, flags);
        bytes.extend_from_slice(img.as_raw());
        write(dir, &format!("scene-{k}.raw"), &bytes);
    }
    // Wrong lengths and degenerate sizes.
    write(dir, "short.raw", &[64, 0, 64, 0, 1, 200, 10, 200]);
    write(dir, "zero.raw", &[0, 0, 7, 0, 0, 1, 2, 3]);
}

fn configs(dir: &Path, example: &Path) {
    write(dir, "example.toml", &std::fs::read(example).unwrap());
    let snippets: &[(&str, &str)] = &[
        ("empty.toml", ""),
        (
            "auto.toml",
            "[analysis]\nthreshold = \"auto\"\npolarity = \"dark\"\n",
        ),
        ("bad-range.toml", "[analysis]\ne_max_um = -1.0\n"),
        ("bad-key.toml", "[analysis]\nbogus = 1\n"),
        (
            "image.toml",
            "[image]\nmax_width = 2600\nmax_height = 2200\nbit_depth = 12\n",
        ),
        (
            "types.toml",
            "[analysis]\nthreshold = 300\num_per_px = \"x\"\n",
        ),
    ];
    for (name, text) in snippets {
        write(dir, name, text.as_bytes());
    }
}

fn requests(dir: &Path) {
    let lines = [
        r#"{"cmd":"latest"}"#,
        r#"{"cmd":"latest","graspable_only":true,"min_seq":4}"#,
        r#"{"cmd":"subscribe"}"#,
        r#"{"cmd":"status"}"#,
        r#"{"cmd":"params"}"#,
        r#"{"cmd":"set_params","params":{"threshold":"auto","e_max_um":1400.0}}"#,
        r#"{"cmd":"set_params","token":"secret","params":{"d_min_um":450}}"#,
        r#"{"cmd":"fly"}"#,
        r#"[1,2,3]"#,
        r#"{"cmd":"latest","min_seq":18446744073709551615}"#,
    ];
    for (k, line) in lines.iter().enumerate() {
        write(dir, &format!("request-{k}"), line.as_bytes());
    }
}

fn main() {
    let root: PathBuf = std::env::args_os()
        .nth(1)
        .map(PathBuf::from)
        .unwrap_or_else(|| PathBuf::from("fuzz/corpus"));
    let example = Path::new(env!("CARGO_MANIFEST_DIR")).join("config/fibregrasp.toml");
    images(&root.join("image_decode"));
    raw(&root.join("raw_analysis"));
    configs(&root.join("config_toml"), &example);
    requests(&root.join("protocol_line"));
    println!("seed corpora written under {}", root.display());
}
