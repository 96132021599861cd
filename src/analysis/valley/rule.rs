//! What makes a valley and what a division gives: the [`ValleyRule`], a
//! cut through a blob ([`Line`]) and the blob divided ([`Split`]), shared
//! by the division's steps in this folder and re-exported by the valley
//! module.

use crate::analysis::label::Run;

/// What makes a valley, and when it divides a blob.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ValleyRule {
    /// The threshold T: both ridges beside a valley floor are at least this
    /// bright, so the valley lies between two things above T.
    pub level: f64,
    /// The background's grey level, from which a ridge's height is counted.
    pub background: f64,
    /// How far down from the lower ridge towards the background the floor
    /// lies at least, as a fraction of that ridge's height above the
    /// background (so the test does not depend on the fibres' brightness);
    /// 0 turns the division off.
    pub depth: f64,
    /// The shortest floor line that divides (px), and the shortest piece
    /// that seeds a part.
    pub min_len: f64,
    /// The shortest part a division may leave (px): L_min, so that every
    /// part is as long as a fibre the analysis keeps, and a division that
    /// breaks a fibre into pieces is none.
    pub min_part: f64,
    /// The longest box diagonal (px) of a blob the ridges may divide when
    /// its pieces do not: twice L_max, about the most two touching fibres
    /// the analysis keeps can span, so that a large cluster is not flooded
    /// a second time.
    pub pair_max: f64,
}

/// A blob divided along valleys.
#[derive(Debug, Clone, PartialEq)]
pub struct Split {
    /// The parts, each as runs in raster order; pixels of the blob where
    /// two parts met are in none.
    pub parts: Vec<Vec<Run>>,
    /// The evidence: the ends of each floor line that parts two of them.
    pub valleys: Vec<[[f64; 2]; 2]>,
    /// The longest of those lines (px).
    pub length: f64,
}

/// A cut through a blob: its pixels, and its two ends (the evidence).
pub(super) type Line = (Vec<[u32; 2]>, [[f64; 2]; 2]);
