//! The result document of one analysis, as fixed by the result contract.
//!
//! Every analysis of one image — from `fibregrasp analyze --json`, from the
//! service's TCP endpoint, from a test — produces an [`AnalysisResult`]. Other
//! programs read it, so the field names and meanings here must not change;
//! fields may be added (always optional, so older readers keep working).
//!
//! Coordinates are image pixels: `x` is the column, `y` the row, origin at the
//! top-left pixel's centre.

use schemars::JsonSchema;
use serde::{Deserialize, Serialize};

mod morphology;
pub use morphology::{Kink, KinkClasses, Morphology, WidthSpread};

/// The schema tag every result carries.
pub const SCHEMA: &str = "fibregrasp.result/1";

/// The analysis of one image.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct AnalysisResult {
    /// Always [`SCHEMA`], so a reader can tell which contract it holds.
    pub schema: String,
    /// Image width in pixels.
    pub width: u32,
    /// Image height in pixels.
    pub height: u32,
    /// Calibration used to turn pixel lengths into micrometres.
    pub um_per_px: f64,
    /// Every parameter actually used (the threshold as the value applied,
    /// even when it was chosen automatically).
    pub params: serde_json::Value,
    /// The plastic ring, or `None` when none was found or detection is off.
    pub ring: Option<Ring>,
    /// Every blob inside the region of interest that survived trash removal,
    /// in the paper's step-1 order (top-most, then left-most first pixel).
    pub objects: Vec<FibreObject>,
    /// Wall time of the analysis, decoding excluded.
    pub timing_ms: Timing,
    /// What the width rules judged this frame's objects against: the
    /// width of its single fibres and the optics' blur, measured on the
    /// frame itself, or the configured values where it holds too few
    /// single fibres. `None` only in results not made by the analysis
    /// (tests, older documents).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub width_reference: Option<WidthReference>,
}

/// The frame's own measure of a single fibre, which the width rules
/// (`double_width`, `narrow_width`, `width_step`, `width_over_max`) judge
/// against, so that a lone fibre of a wider species is not "too wide" and
/// a pair side by side stands out whatever the blur.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct WidthReference {
    /// The single fibre's half-maximum width (µm): the main mode of the
    /// median widths of the frame's objects with no branch point, or the
    /// configured `fibre_width_um` when `reference_fibres` is too few.
    pub reference_width_um: f64,
    /// How many single fibres `reference_width_um` came from; below the
    /// configured `reference_min_fibres` it is the configured value.
    pub reference_fibres: u32,
    /// Whether `reference_width_um` was measured on the frame (`false`:
    /// the configured value).
    pub reference_measured: bool,
    /// What `reference_width_um` was measured on: the frame's single
    /// fibres, or, where they are too few, the clear stretches of its
    /// clusters' skeletons between their branch points (with the single
    /// fibres there are); `configured` where neither gives
    /// `reference_min_fibres`. Absent in results written before it.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub reference_source: Option<ReferenceSource>,
    /// σ of the optics' blur (px), from the edge profiles across the
    /// frame's single fibres, or the configured `blur_px`.
    pub blur_px: f64,
    /// How many single fibres `blur_px` came from.
    pub blur_fibres: u32,
    /// Whether `blur_px` was measured on the frame (`false`: configured).
    pub blur_measured: bool,
}

/// What a frame's reference width was measured on ([`WidthReference`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum ReferenceSource {
    /// The objects with no branch point: at least `reference_min_fibres`.
    SingleFibres,
    /// Too few of those: the pieces of the clusters' skeletons between
    /// branch points, with the single fibres there are.
    ClusterStretches,
    /// Neither gave enough: the configured `fibre_width_um`.
    Configured,
}

/// The circle fitted to the ring's inner border.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct Ring {
    /// Centre `[x, y]` in pixels.
    pub center_px: [f64; 2],
    /// Radius of the fitted inner border, in pixels.
    pub inner_radius_px: f64,
}

/// Why an object is or is not graspable; the first that applies wins.
#[derive(
    Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize, JsonSchema,
)]
#[serde(rename_all = "snake_case")]
pub enum Status {
    /// Feret diameter above L_max: a cluster, or a fibre too long to grasp;
    /// not inspected further.
    TooLong,
    /// The pruned skeleton has a branch point or a loop, or the width profile
    /// shows two fibres lying side by side.
    Overlapping,
    /// Other foreground lies closer than d_min to the skeleton.
    TooClose,
    /// Skeleton length below l_min + 2·e_min.
    TooShort,
    /// No pair of points meets Conditions I–IV.
    NoGraspPoints,
    /// Can be grasped at `grasp.points_px`.
    Graspable,
}

impl Status {
    /// All statuses, in precedence order.
    pub const ALL: [Status; 6] = [
        Status::TooLong,
        Status::Overlapping,
        Status::TooClose,
        Status::TooShort,
        Status::NoGraspPoints,
        Status::Graspable,
    ];

    /// The contract's name of the status (`"too_long"`, ...).
    pub fn as_str(self) -> &'static str {
        match self {
            Status::TooLong => "too_long",
            Status::Overlapping => "overlapping",
            Status::TooClose => "too_close",
            Status::TooShort => "too_short",
            Status::NoGraspPoints => "no_grasp_points",
            Status::Graspable => "graspable",
        }
    }

    /// Whether the object was judged to be one single fibre (statuses 3–6),
    /// for which length, curl, clearance and width are reported.
    pub fn is_single_fibre(self) -> bool {
        !matches!(self, Status::TooLong | Status::Overlapping)
    }
}

impl std::fmt::Display for Status {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.as_str())
    }
}

/// One blob that survived trash removal.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct FibreObject {
    /// Index in `objects` (per frame; not stable across frames).
    pub id: u32,
    /// The verdict.
    pub status: Status,
    /// `[x_min, y_min, x_max, y_max]` of the blob's pixels, inclusive.
    pub bbox_px: [u32; 4],
    /// Number of pixels of the (binarised, unclosed) blob.
    pub area_px: u32,
    /// The pruned skeleton's pixels `[x, y]`; for single fibres ordered from
    /// one end to the other.
    pub skeleton_px: Vec<[u32; 2]>,
    /// Fibre length L(n) in µm, for single fibres.
    pub length_um: Option<f64>,
    /// `L(n) / F_max − 1`, for single fibres.
    pub curl: Option<f64>,
    /// Distance from the skeleton to the nearest other foreground, for single
    /// fibres (capped at the search radius stated in `params`): measured to
    /// sub-pixel, from the refined centreline to the other object's edge at half
    /// its grey peak, since d_min decides graspability on it.
    pub clearance_um: Option<f64>,
    /// Median width along the centreline, for single fibres.
    pub width_um: Option<f64>,
    /// The chosen grasp, only when `status` is `graspable`.
    pub grasp: Option<Grasp>,
    /// Length, curl, kinks and widths by the fibre analysts' definitions,
    /// for single fibres (statuses 3–6); `null` otherwise, and read as
    /// `null` from older documents.
    #[serde(default)]
    pub morphology: Option<Morphology>,
    /// Why the object has its status: the rule that decided it, with the
    /// evidence. The analysis gives every object one; `None` only for
    /// objects made by hand (tests, older documents).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub reason: Option<Reason>,
    /// Stable identity across frames, set by the service's tracker.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub track_id: Option<u64>,
    /// How many consecutive frames this track has had its current status.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub stable_frames: Option<u64>,
}

impl FibreObject {
    /// An object with what every blob has — its id, verdict, box, area and
    /// skeleton — and no measurements yet: `length_um`, `curl`,
    /// `clearance_um`, `width_um`, `grasp` and `morphology` are `None`
    /// (written as `null`),
    /// and so are `track_id` and `stable_frames` (left out of the document
    /// until a tracker sets them). Set the measurements that apply afterwards,
    /// or with `FibreObject { grasp: Some(g), ..FibreObject::new(..) }`.
    ///
    /// ```
    /// use fibregrasp::contract::{FibreObject, Status};
    /// let cluster = FibreObject::new(2, Status::TooLong, [4, 5, 6, 5], 9, vec![[4, 5], [5, 5], [6, 5]]);
    /// assert_eq!(
    ///     serde_json::to_string(&cluster).unwrap(),
    ///     r#"{"id":2,"status":"too_long","bbox_px":[4,5,6,5],"area_px":9,"skeleton_px":[[4,5],[5,5],[6,5]],"length_um":null,"curl":null,"clearance_um":null,"width_um":null,"grasp":null,"morphology":null}"#
    /// );
    /// ```
    pub fn new(
        id: u32,
        status: Status,
        bbox_px: [u32; 4],
        area_px: u32,
        skeleton_px: Vec<[u32; 2]>,
    ) -> Self {
        FibreObject {
            id,
            status,
            bbox_px,
            area_px,
            skeleton_px,
            length_um: None,
            curl: None,
            clearance_um: None,
            width_um: None,
            grasp: None,
            morphology: None,
            reason: None,
            track_id: None,
            stable_frames: None,
        }
    }

    /// An object whose status is the one its reason's rule belongs to, with
    /// that reason: the way the analysis makes objects, so that no object
    /// leaves it with a status and no reason, or a reason of another status.
    /// Measurements are `None`, as with [`FibreObject::new`].
    ///
    /// ```
    /// use fibregrasp::contract::{FibreObject, Reason, Rule, Status};
    /// let why = Reason::new(Rule::FeretOverLMax, "Feret diameter 4.4 mm ...".into(), Some(4400.0), Some(4000.0), vec![]);
    /// let o = FibreObject::decided(1, why, [0, 0, 9, 9], 50, vec![]);
    /// assert_eq!(o.status, Status::TooLong);
    /// assert_eq!(o.reason.unwrap().rule.status(), Status::TooLong);
    /// ```
    pub fn decided(
        id: u32,
        reason: Reason,
        bbox_px: [u32; 4],
        area_px: u32,
        skeleton_px: Vec<[u32; 2]>,
    ) -> Self {
        let status = reason.rule.status();
        FibreObject {
            reason: Some(reason),
            ..FibreObject::new(id, status, bbox_px, area_px, skeleton_px)
        }
    }
}

/// Why an object has its status: the rule that decided it and the evidence,
/// so that an operator (and the bench) can see why a fibre was rejected, and
/// which parameter to change, without reading code.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct Reason {
    /// The stable code of the rule; it determines the status.
    pub rule: Rule,
    /// One sentence with the measured figure, the parameter by its config
    /// key, and units.
    pub message: String,
    /// The measured figure (µm, degrees or a ratio, as the rule says); for
    /// `graspable`, the figure of the condition the chosen pair met with the
    /// least margin. `None` where no number applies.
    pub value: Option<f64>,
    /// The parameter the figure was held against, in the same unit.
    pub limit: Option<f64>,
    /// The evidence in the image `[x, y]`: branch points, the ends of the
    /// failing stretch, the skeleton point and the neighbour's nearest pixel,
    /// the grasp points; empty where the whole object is the evidence.
    pub where_px: Vec<[f64; 2]>,
    /// For `clearance_under_d_min`: what the nearest foreground belongs to.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub neighbour: Option<Neighbour>,
    /// Steps beyond the paper that changed the outcome (a bridged tip, pieces
    /// joined into one fibre), each with its own code.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub notes: Vec<Note>,
}

impl Reason {
    /// A reason with no neighbour and no notes; a value or limit that is not
    /// finite (which JSON cannot hold) is `None`.
    pub fn new(
        rule: Rule,
        message: String,
        value: Option<f64>,
        limit: Option<f64>,
        where_px: Vec<[f64; 2]>,
    ) -> Self {
        Reason {
            rule,
            message,
            value: value.filter(|v| v.is_finite()),
            limit: limit.filter(|v| v.is_finite()),
            where_px,
            neighbour: None,
            notes: Vec::new(),
        }
    }
}

/// The rule that decided an object's status: a stable code; a code never
/// changes meaning, new ones may be added.
#[derive(
    Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize, JsonSchema,
)]
#[serde(rename_all = "snake_case")]
pub enum Rule {
    /// `too_long`: the Feret diameter is above L_max (`l_max_um`).
    FeretOverLMax,
    /// `overlapping`: the pruned skeleton keeps a branch point.
    BranchPoint,
    /// `overlapping`: the pruned skeleton is a closed loop.
    ClosedLoop,
    /// `overlapping`: a stretch `double_width_ratio` times the median width.
    DoubleWidth,
    /// `overlapping`: a stretch 1/`double_width_ratio` of the median width
    /// (a pair covers most of the object, one fibre goes on alone).
    NarrowWidth,
    /// `overlapping`: the width steps between adjacent stretches by
    /// `double_width_step_ratio`.
    WidthStep,
    /// `overlapping`: a stretch wider than `fibre_width_max_um`.
    WidthOverMax,
    /// `overlapping`: one edge steps out and stays while the other goes
    /// straight on, by `edge_step_sigmas` times the edges' noise (where a
    /// fibre lying along it ends).
    EdgeStep,
    /// `too_close`: other foreground nearer than d_min (`d_min_um`).
    ClearanceUnderDMin,
    /// `too_short`: L(n) below l_min + 2·e_min.
    LengthUnderMinimum,
    /// `no_grasp_points`: no pair spans l_min (Condition III).
    SpanUnderLMin,
    /// `no_grasp_points`: no pair's jaw sections are straight to α_min
    /// (Condition I).
    AngleUnderAlphaMin,
    /// `no_grasp_points`: every pair straight enough has an ending folded
    /// back over its grasp point (Condition II).
    EndingFoldedBack,
    /// `no_grasp_points`: pairs meet Conditions I–III only with an ending
    /// longer than e_max (Condition IV).
    EndingOverEMax,
    /// `graspable`: the chosen pair meets Conditions I–IV.
    Graspable,
}

impl Rule {
    /// Every rule, by the status it belongs to in precedence order.
    pub const ALL: [Rule; 15] = [
        Rule::FeretOverLMax,
        Rule::BranchPoint,
        Rule::ClosedLoop,
        Rule::DoubleWidth,
        Rule::NarrowWidth,
        Rule::WidthStep,
        Rule::WidthOverMax,
        Rule::EdgeStep,
        Rule::ClearanceUnderDMin,
        Rule::LengthUnderMinimum,
        Rule::SpanUnderLMin,
        Rule::AngleUnderAlphaMin,
        Rule::EndingFoldedBack,
        Rule::EndingOverEMax,
        Rule::Graspable,
    ];

    /// The status this rule decides.
    pub fn status(self) -> Status {
        match self {
            Rule::FeretOverLMax => Status::TooLong,
            Rule::BranchPoint
            | Rule::ClosedLoop
            | Rule::DoubleWidth
            | Rule::NarrowWidth
            | Rule::WidthStep
            | Rule::WidthOverMax
            | Rule::EdgeStep => Status::Overlapping,
            Rule::ClearanceUnderDMin => Status::TooClose,
            Rule::LengthUnderMinimum => Status::TooShort,
            Rule::SpanUnderLMin
            | Rule::AngleUnderAlphaMin
            | Rule::EndingFoldedBack
            | Rule::EndingOverEMax => Status::NoGraspPoints,
            Rule::Graspable => Status::Graspable,
        }
    }

    /// The contract's code (`"feret_over_l_max"`, ...).
    pub fn as_str(self) -> &'static str {
        match self {
            Rule::FeretOverLMax => "feret_over_l_max",
            Rule::BranchPoint => "branch_point",
            Rule::ClosedLoop => "closed_loop",
            Rule::DoubleWidth => "double_width",
            Rule::NarrowWidth => "narrow_width",
            Rule::WidthStep => "width_step",
            Rule::WidthOverMax => "width_over_max",
            Rule::EdgeStep => "edge_step",
            Rule::ClearanceUnderDMin => "clearance_under_d_min",
            Rule::LengthUnderMinimum => "length_under_minimum",
            Rule::SpanUnderLMin => "span_under_l_min",
            Rule::AngleUnderAlphaMin => "angle_under_alpha_min",
            Rule::EndingFoldedBack => "ending_folded_back",
            Rule::EndingOverEMax => "ending_over_e_max",
            Rule::Graspable => "graspable",
        }
    }
}

impl std::fmt::Display for Rule {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.as_str())
    }
}

/// What the foreground nearest to a `too_close` fibre belongs to: another
/// object (its `id`, written as a number), or `"ring"` or `"trash"`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, JsonSchema)]
#[serde(untagged)]
pub enum Neighbour {
    /// Another object of this result, by `id`.
    Object(u32),
    /// The ring, or a blob that is no object.
    Other(NeighbourKind),
}

/// The neighbours that are not objects.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum NeighbourKind {
    /// The plastic ring.
    Ring,
    /// A blob that is no object: smaller than L_min, or outside the region
    /// of interest.
    Trash,
}

impl std::fmt::Display for Neighbour {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Neighbour::Object(id) => write!(f, "object {id}"),
            Neighbour::Other(NeighbourKind::Ring) => f.write_str("the ring"),
            Neighbour::Other(NeighbourKind::Trash) => f.write_str("trash"),
        }
    }
}

/// A step beyond the paper that changed an object's outcome.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct Note {
    /// Its stable code.
    pub rule: NoteRule,
    /// One sentence with the figure and the parameter by its config key.
    pub message: String,
    /// The evidence: the ends of each bridged dim stretch, or of each
    /// dividing valley.
    pub where_px: Vec<[f64; 2]>,
}

/// The codes of [`Note`]s.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize, JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum NoteRule {
    /// A tip cut off by a dim stretch (below T) was bridged as part of the
    /// fibre, so it is no neighbour for the clearance (`tip_bridge_um`).
    TipBridged,
    /// Pieces each shorter than L_min, joined across dim stretches, make
    /// this object; without joining them all would be trash.
    CutPiecesJoined,
    /// The blob holds together only through pixels below T, at the
    /// hysteresis level (`hysteresis_low`): at T alone it falls into pieces.
    HeldBelowThreshold,
    /// The object's blob was divided from a fibre lying beside it along the
    /// grey-level valley between them (`valley_depth`, `valley_min_um`).
    ValleySplit,
}

impl NoteRule {
    /// Every note's code.
    pub const ALL: [NoteRule; 4] = [
        NoteRule::TipBridged,
        NoteRule::CutPiecesJoined,
        NoteRule::HeldBelowThreshold,
        NoteRule::ValleySplit,
    ];

    /// The contract's code.
    pub fn as_str(self) -> &'static str {
        match self {
            NoteRule::TipBridged => "tip_bridged",
            NoteRule::CutPiecesJoined => "cut_pieces_joined",
            NoteRule::HeldBelowThreshold => "held_below_threshold",
            NoteRule::ValleySplit => "valley_split",
        }
    }
}

/// The two grasp points B and E and what follows from them.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct Grasp {
    /// B and E as `[x, y]` pixels.
    pub points_px: [[f64; 2]; 2],
    /// L(b) − L(a): fibre length between the grippers, µm.
    pub span_um: f64,
    /// Direction from the first point to the second, degrees from +x towards
    /// +y, in (−90, 90].
    pub axis_deg: f64,
    /// B and E in stage coordinates (µm), when a calibration is configured.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub points_stage_um: Option<[[f64; 2]; 2]>,
    /// Rotation of the rotary table (degrees) that aligns the grasp axis with
    /// the grippers, when a gripper axis is configured.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub table_rotation_deg: Option<f64>,
}

/// Time spent, in milliseconds.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct Timing {
    /// Wall time of the whole analysis, decoding excluded.
    pub total: f64,
    /// Wall time per pipeline stage, for profiling.
    #[serde(default, skip_serializing_if = "std::collections::BTreeMap::is_empty")]
    pub stages: std::collections::BTreeMap<String, f64>,
}

/// Folds an angle in degrees into (−90, 90], the contract's range for `axis_deg`.
///
/// ```
/// use fibregrasp::contract::fold_axis_deg;
/// assert_eq!(fold_axis_deg(0.0), 0.0);
/// assert_eq!(fold_axis_deg(-90.0), 90.0);
/// assert_eq!(fold_axis_deg(180.0), 0.0);
/// assert!((fold_axis_deg(135.0) - -45.0).abs() < 1e-9);
/// ```
pub fn fold_axis_deg(deg: f64) -> f64 {
    let mut a = deg % 180.0;
    if a > 90.0 {
        a -= 180.0;
    } else if a <= -90.0 {
        a += 180.0;
    }
    if a == -0.0 {
        0.0
    } else {
        a
    }
}

/// A full bench frame (2452×2056 px at 11 µm/px, the ring in the middle)
/// holding `objects`: the result the tracker and the attempts' tests feed
/// in, frame after frame.
#[cfg(test)]
pub(crate) fn bench_frame(objects: Vec<FibreObject>) -> AnalysisResult {
    AnalysisResult {
        schema: SCHEMA.into(),
        width: 2452,
        height: 2056,
        um_per_px: 11.0,
        params: serde_json::Value::Null,
        ring: Some(Ring {
            center_px: [1226.0, 1028.0],
            inner_radius_px: 727.0,
        }),
        objects,
        timing_ms: Timing::default(),
        width_reference: None,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn status_names_match_the_contract() {
        for s in Status::ALL {
            let json = serde_json::to_string(&s).unwrap();
            assert_eq!(json, format!("\"{}\"", s.as_str()));
        }
    }

    #[test]
    fn rule_codes_match_the_contract_and_belong_to_one_status() {
        for r in Rule::ALL {
            let json = serde_json::to_string(&r).unwrap();
            assert_eq!(json, format!("\"{}\"", r.as_str()));
            assert_eq!(serde_json::from_str::<Rule>(&json).unwrap(), r);
        }
        // Every status has at least one rule.
        for s in Status::ALL {
            assert!(Rule::ALL.iter().any(|r| r.status() == s), "{s}");
        }
        for (code, status) in [
            ("feret_over_l_max", Status::TooLong),
            ("branch_point", Status::Overlapping),
            ("closed_loop", Status::Overlapping),
            ("double_width", Status::Overlapping),
            ("width_step", Status::Overlapping),
            ("width_over_max", Status::Overlapping),
            ("edge_step", Status::Overlapping),
            ("clearance_under_d_min", Status::TooClose),
            ("length_under_minimum", Status::TooShort),
            ("ending_over_e_max", Status::NoGraspPoints),
            ("angle_under_alpha_min", Status::NoGraspPoints),
            ("span_under_l_min", Status::NoGraspPoints),
            ("graspable", Status::Graspable),
        ] {
            let r: Rule = serde_json::from_str(&format!("\"{code}\"")).unwrap();
            assert_eq!(r.status(), status, "{code}");
        }
        for n in NoteRule::ALL {
            assert_eq!(
                serde_json::to_string(&n).unwrap(),
                format!("\"{}\"", n.as_str())
            );
        }
    }

    #[test]
    fn the_reference_lists_every_code() {
        let page = std::fs::read_to_string(concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/docs/reference/result.md"
        ))
        .expect("docs/reference/result.md is committed");
        let codes = Rule::ALL
            .iter()
            .map(|r| r.as_str())
            .chain(NoteRule::ALL.iter().map(|n| n.as_str()));
        for code in codes {
            assert!(
                page.contains(&format!("| `{code}` |")),
                "docs/reference/result.md lacks `{code}`: run `cargo run -- reference`"
            );
        }
    }

    #[test]
    fn reason_has_the_contracts_shape() {
        // The contract's example, as written there.
        let example = r#"{
          "rule": "width_over_max",
          "message": "median width 94 µm over 0.15 mm of the fibre (from 0.80 mm) is more than fibre_width_max_um = 80 µm",
          "value": 94.0,
          "limit": 80.0,
          "where_px": [[901.0, 222.0], [912.5, 240.1]]
        }"#;
        let r: Reason = serde_json::from_str(example).unwrap();
        assert_eq!(r.rule, Rule::WidthOverMax);
        assert_eq!(r.where_px, vec![[901.0, 222.0], [912.5, 240.1]]);
        let want: serde_json::Value = serde_json::from_str(example).unwrap();
        assert_eq!(serde_json::to_value(&r).unwrap(), want);
        // too_close carries its neighbour: an id, "ring" or "trash".
        for (n, json) in [
            (Neighbour::Object(3), serde_json::json!(3)),
            (
                Neighbour::Other(NeighbourKind::Ring),
                serde_json::json!("ring"),
            ),
            (
                Neighbour::Other(NeighbourKind::Trash),
                serde_json::json!("trash"),
            ),
        ] {
            let mut close = Reason::new(
                Rule::ClearanceUnderDMin,
                "clearance 275 µm ...".into(),
                Some(275.0),
                Some(500.0),
                vec![[1.0, 2.0], [3.0, 4.0]],
            );
            close.neighbour = Some(n);
            let v = serde_json::to_value(&close).unwrap();
            assert_eq!(v["neighbour"], json);
            assert_eq!(serde_json::from_value::<Reason>(v).unwrap(), close);
        }
        // null where no number applies; no value that JSON cannot hold.
        let none = Reason::new(
            Rule::ClosedLoop,
            "m".into(),
            Some(f64::INFINITY),
            None,
            vec![],
        );
        let v = serde_json::to_value(&none).unwrap();
        assert!(v["value"].is_null() && v["limit"].is_null());
        assert_eq!(v["where_px"], serde_json::json!([]));
        // In an object, under "reason".
        let o = FibreObject::decided(0, r.clone(), [0, 0, 1, 1], 2, vec![]);
        let v = serde_json::to_value(&o).unwrap();
        assert_eq!(v["status"], "overlapping");
        assert_eq!(v["reason"], want);
    }

    #[test]
    fn contract_example_parses() {
        let doc = r#"{
          "schema": "fibregrasp.result/1", "width": 2452, "height": 2056, "um_per_px": 11.0,
          "params": { "threshold": 60, "l_min_um": 1000 },
          "ring": { "center_px": [1226.0, 1028.0], "inner_radius_px": 727.0 },
          "objects": [{
              "id": 0, "status": "graspable", "bbox_px": [100, 200, 340, 260], "area_px": 1450,
              "skeleton_px": [[101, 230], [102, 230]], "length_um": 2890.5, "curl": 0.043,
              "clearance_um": 812.0, "width_um": 38.5,
              "grasp": { "points_px": [[160.0, 228.0], [290.0, 240.0]], "span_um": 1436.0, "axis_deg": 5.3 }
          }],
          "timing_ms": { "total": 21.4 }
        }"#;
        let r: AnalysisResult = serde_json::from_str(doc).unwrap();
        assert_eq!(r.objects[0].status, Status::Graspable);
        let back = serde_json::to_value(&r).unwrap();
        assert!(back["objects"][0].get("track_id").is_none());
        assert_eq!(back["ring"]["inner_radius_px"], 727.0);
    }
}
