//! How an overlay is drawn: the options a caller chooses ([`OverlayStyle`],
//! [`Evidence`]) and the colours of statuses and marks.

use image::Rgb;

use crate::contract::Status;

/// How to draw an overlay.
#[derive(Debug, Clone, PartialEq)]
pub struct OverlayStyle {
    /// Size of the picture relative to the image, e.g. `0.5` for the live
    /// view's half-size pictures. Clamped to `1/64..=4`.
    pub scale: f64,
    /// An object (by `id`) to emphasise, e.g. the one the bench is about to
    /// grasp: outlined wider, with a frame round it.
    pub highlight: Option<u32>,
    /// The same by `track_id`, which, unlike `id`, names the same fibre in
    /// every frame: what a viewer following one fibre asks for.
    pub highlight_track: Option<u64>,
    /// Draw the key of colours (status names and counts), top left.
    pub legend: bool,
    /// Draw each object's label next to it: `T` and its `track_id` when the
    /// result was tracked (the name that stays with the fibre), else its id;
    /// labels never cover each other nor the legend (one moved far from its
    /// object is joined to it by a line).
    pub labels: bool,
    /// Whose reason's evidence to draw (`reason.where_px`: rings round
    /// branch points, the failing stretch thickened, a line to the nearest
    /// neighbour): by default the highlighted object's, so that a fibre
    /// picked on the page or in a snapshot shows why it has its status.
    pub evidence: Evidence,
}

impl Default for OverlayStyle {
    fn default() -> Self {
        OverlayStyle {
            scale: 1.0,
            highlight: None,
            highlight_track: None,
            legend: true,
            labels: true,
            evidence: Evidence::default(),
        }
    }
}

/// Which objects' evidence a picture draws.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Evidence {
    /// None: the picture shows statuses only.
    Off,
    /// The highlighted object's (by id or by track): what a viewer who
    /// picked one fibre wants to see explained.
    #[default]
    Highlighted,
    /// Every object's, as `analyze --overlay --explain` draws them.
    Every,
}

/// The colour of an object's skeleton with this status.
pub fn status_colour(status: Status) -> Rgb<u8> {
    match status {
        Status::Graspable => Rgb([0, 230, 0]),
        Status::NoGraspPoints => Rgb([255, 230, 0]),
        Status::TooShort => Rgb([255, 140, 0]),
        Status::TooClose => Rgb([255, 0, 255]),
        Status::Overlapping => Rgb([255, 40, 40]),
        Status::TooLong => Rgb([70, 130, 255]),
    }
}

/// The colour of the ring's inner border.
pub const RING_COLOUR: Rgb<u8> = Rgb([0, 210, 255]);
/// The colour of the grasp points and the grasp axis.
pub const GRASP_COLOUR: Rgb<u8> = Rgb([255, 255, 255]);
/// The colour of the frame round the highlighted object.
pub const HIGHLIGHT_COLOUR: Rgb<u8> = Rgb([255, 255, 255]);
/// The colour of the evidence of the objects' reasons (a hue no status has).
pub const EVIDENCE_COLOUR: Rgb<u8> = Rgb([210, 160, 255]);
/// Outline of the grasp marks and background of text, for contrast.
pub(super) const SHADOW: Rgb<u8> = Rgb([0, 0, 0]);
