//! How much an annotation may hold, relative to its image's size: bounds
//! that no person's annotation comes near (the real frames' longest fibre
//! is a fifth of the image's width + height, their total length about
//! one), and within which `eval` and `tune` read any annotation the page
//! accepts in a stated memory and time (the guide's "Limits").
//!
//! With `s` = width + height (px): a fibre's polyline has at most `2·s`
//! vertices and is at most `2·s` px long; an annotation has at most `s`
//! fibres, and all its polylines together at most `32·s` vertices and
//! `32·s` px. The scoring resamples a polyline to about a vertex per pixel,
//! so an annotation stands for at most `64·s` vertices of truth.

/// Vertices of one polyline, per px of the image's width + height.
pub const FIBRE_VERTICES_PER_PX: u64 = 2;
/// Length (px) of one polyline, per px of the image's width + height.
pub const FIBRE_LENGTH_PER_PX: f64 = 2.0;
/// Fibres of one annotation, per px of the image's width + height.
pub const FIBRES_PER_PX: u64 = 1;
/// Vertices of all polylines together, per px of the image's width + height.
pub const TOTAL_VERTICES_PER_PX: u64 = 32;
/// Length (px) of all polylines together, per px of the image's width + height.
pub const TOTAL_LENGTH_PER_PX: f64 = 32.0;
/// The largest annotation file read (bytes): a file written from any
/// document within the bounds of a 16384 × 16384 image stays below it.
pub const MAX_FILE_BYTES: u64 = 256 * 1024 * 1024;

/// The bounds of one image's annotation.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Bounds {
    /// Vertices of one fibre's polyline.
    pub fibre_vertices: u64,
    /// Length of one fibre's polyline (px).
    pub fibre_length_px: f64,
    /// Fibres.
    pub fibres: u64,
    /// Vertices of all polylines.
    pub total_vertices: u64,
    /// Length of all polylines (px).
    pub total_length_px: f64,
}

impl Bounds {
    /// The bounds of an annotation of a `width`×`height` image.
    ///
    /// ```
    /// let b = fibregrasp::annotation::Bounds::of(640, 480);
    /// assert_eq!(b.fibre_vertices, 2240);
    /// assert_eq!(b.fibres, 1120);
    /// assert_eq!(b.total_length_px, 35840.0);
    /// ```
    pub fn of(width: u32, height: u32) -> Bounds {
        let s = u64::from(width) + u64::from(height);
        Bounds {
            fibre_vertices: FIBRE_VERTICES_PER_PX * s,
            fibre_length_px: FIBRE_LENGTH_PER_PX * s as f64,
            fibres: FIBRES_PER_PX * s,
            total_vertices: TOTAL_VERTICES_PER_PX * s,
            total_length_px: TOTAL_LENGTH_PER_PX * s as f64,
        }
    }
}
