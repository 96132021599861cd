//! Beyond the paper: when in doubt, reject. A fibre whose length or
//! clearance passes its limit by less than the image can tell is not
//! offered to the grippers: the paper's tests are strict inequalities on
//! measured values, and a measurement within its own uncertainty of the
//! limit is as likely on the wrong side of it as on the right one.
//!
//! Both figures are measured between half-maximum edges (a tip's, or a
//! neighbour's edge), each placed to a fraction of a pixel by sub-pixel
//! interpolation but no better than the pixel grid's half pixel where the
//! edge is a thin tip or a corner. So:
//!
//! - the length (two tips) must pass `grasp_l_min_um + 2·e_min_um` by two
//!   such edges, [`LENGTH_PX`];
//! - the clearance (one edge of the neighbour's) must pass `d_min_um` by
//!   one, [`EDGE_PX`].
//!
//! The ground truth's oracle judges exact values and takes no such margin.
//!
//! ```
//! use fibregrasp::analysis::doubt;
//! assert!(doubt::too_near(159.5, 159.09, doubt::LENGTH_PX));
//! assert!(!doubt::too_near(160.2, 159.09, doubt::LENGTH_PX));
//! ```

/// How far (px) a half-maximum edge is known to: half a pixel.
pub const EDGE_PX: f64 = 0.5;

/// How far (px) a length between two tips is known to: two edges.
pub const LENGTH_PX: f64 = 2.0 * EDGE_PX;

/// A measured `value` (px) that is below `limit` (px), or above it by less
/// than `doubt` (px): it does not pass.
pub fn too_near(value: f64, limit: f64, doubt: f64) -> bool {
    value < limit + doubt
}
