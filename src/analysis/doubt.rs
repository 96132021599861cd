//! Beyond the paper: when in doubt, reject. A fibre whose clearance passes
//! `d_min_um` by less than the image can tell is not offered to the
//! grippers: the paper's test is a strict inequality on a measured value,
//! and a measurement within its own uncertainty of the limit is as likely
//! on the wrong side of it as on the right one.
//!
//! The clearance is measured to the neighbour's half-maximum edge, placed
//! to a fraction of a pixel by sub-pixel interpolation but no better than
//! half a pixel where the edge is a thin tip or a corner (a fine's thin tip
//! reads a few µm short at its half maximum): it must pass `d_min_um` by
//! [`EDGE_PX`]. (The length is not held so: on the generated sets a
//! pixel's margin on it rejected no fibre too short in truth, and missed
//! graspable ones within a pixel above the limit, rotation by rotation.)
//!
//! The ground truth's oracle judges exact values and takes no such margin.
//!
//! ```
//! use fibregrasp::analysis::doubt;
//! assert!(doubt::too_near(45.7, 45.45, doubt::EDGE_PX));
//! assert!(!doubt::too_near(46.2, 45.45, doubt::EDGE_PX));
//! ```

/// How far (px) a half-maximum edge is known to: half a pixel.
pub const EDGE_PX: f64 = 0.5;

/// A measured `value` (px) that is below `limit` (px), or above it by less
/// than `doubt` (px): it does not pass.
pub fn too_near(value: f64, limit: f64, doubt: f64) -> bool {
    value < limit + doubt
}
