//! The ground truth of a scene and the oracle: the paper's rules applied to
//! the true centrelines.
//!
//! Every fibre's facts are computed from the exact geometry that was drawn:
//!
//! - **touching**: two shapes (every point within the half-width of a
//!   centreline) touch when the gap between their edges is below 1.5 px. The
//!   generator keeps every gap out of the band −1..4 px, where blur,
//!   threshold and closing decide; moved layouts ([`Layout::moved`]) may not.
//!   The exception is made on purpose: near-touching pairs (hard preset,
//!   `Layout::near_touching`) lie 0.5–3 px apart and count as touching only
//!   if their gap is not positive; the truth lists them with their smallest
//!   gap ([`NearTouchingPair`]).
//! - **blob**: fibres that touch, transitively; the ring is a blob of its own.
//! - **clearance**: the smallest distance from the centreline to the edge of
//!   other foreground (fibres of other blobs, visible trash, the ring's
//!   inner border), capped at `clearance_search_um`.
//! - **oracle**: the blob is not an object when it touches the ring, lies
//!   outside it, touches the image border (without a ring: the border margin
//!   too), or has a Feret diameter below L_min (trash). Otherwise the status is
//!   the contract's, by precedence: `too_long` (blob Feret diameter > L_max),
//!   `overlapping` (two or more fibres in the blob), `too_close` (clearance <
//!   d_min), then the grasp search of `analysis::grasp` on the centreline.

use serde::{Deserialize, Serialize};

use super::geom::{boxes_near, feret_diameter, min_area_rect_long_side, WidePolyline};
use super::layout::{FibreKind, Layout, Role, APART, TOUCH};
use super::spec::SceneSpec;
use crate::analysis::grasp::{search, GraspRules, GraspSearch};
use crate::analysis::params::{AnalysisParams, Polarity};
use crate::analysis::polyline::Polyline;
use crate::contract::{Grasp, Status};
use crate::geom::dist;

/// The schema tag of a ground-truth document.
pub const TRUTH_SCHEMA: &str = "fibregrasp.truth/1";

/// Everything known about one synthetic scene.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct GroundTruth {
    /// Always [`TRUTH_SCHEMA`].
    pub schema: String,
    /// The seed the scene was rendered from.
    pub seed: u64,
    /// Image width (px).
    pub width: u32,
    /// Image height (px).
    pub height: u32,
    /// Calibration (µm per px).
    pub um_per_px: f64,
    /// Bright fibres on dark, or inverted.
    pub polarity: Polarity,
    /// The parameters the oracle applied (the analysis should use the same).
    pub params: AnalysisParams,
    /// The ring, if the scene has one.
    pub ring: Option<RingTruth>,
    /// Every fibre, fines included; `id` is the index.
    pub fibres: Vec<FibreTruth>,
    /// Every disc of trash.
    pub specks: Vec<SpeckTruth>,
    /// The near-touching pairs (hard preset): fibres laid alongside each
    /// other closer than the touching gap, yet apart. Absent when none.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub near_touching: Vec<NearTouchingPair>,
    /// The optics the scene was drawn with, which decide what the image
    /// can show (`synth::visible`: an overlap's brightness against the
    /// noise, a valley between two fibres under the blur). Absent in
    /// documents written before it was recorded, and for a person's
    /// annotation.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub optics: Option<OpticsTruth>,
}

/// The optics and sensor a scene was drawn with.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct OpticsTruth {
    /// σ of the Gaussian blur (px).
    pub blur_sigma_px: f64,
    /// σ of the read noise (grey levels); the shot noise adds a variance
    /// of 0.05 × the grey level.
    pub noise_sigma: f64,
}

/// Two fibres laid alongside each other with an edge gap of 0.5–3 px: two
/// blobs, each fibre too close to the other, though the image may merge them.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct NearTouchingPair {
    /// The two fibres' ids.
    pub fibres: [u32; 2],
    /// Their smallest edge-to-edge gap (px): below 1.5 px the evaluation
    /// lets them stay one object (never a graspable one).
    pub gap_px: f64,
}

impl GroundTruth {
    /// The smallest edge gap (px) of fibres `a` and `b` if they are a
    /// near-touching pair.
    pub fn near_touching_gap(&self, a: u32, b: u32) -> Option<f64> {
        self.near_touching
            .iter()
            .find(|p| p.fibres == [a, b] || p.fibres == [b, a])
            .map(|p| p.gap_px)
    }
}

/// The ring as drawn.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct RingTruth {
    /// Centre `[x, y]` (px).
    pub center_px: [f64; 2],
    /// Mean radius of the inner border (px): 8 mm at the scene's scale.
    pub inner_radius_px: f64,
    /// Radius of the outer border (px).
    pub outer_radius_px: f64,
}

/// A disc of trash.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct SpeckTruth {
    /// Centre `[x, y]` (px).
    pub center_px: [f64; 2],
    /// Radius (px).
    pub radius_px: f64,
    /// Designed to be above the threshold (foreground) or well below it.
    pub visible: bool,
}

/// A dim, twisted stretch of a fibre.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct DimStretch {
    /// Start, µm of arc length from the first centreline vertex.
    pub from_um: f64,
    /// End, µm of arc length.
    pub to_um: f64,
    /// Noise-free grey level at the centreline's dimmest point (bright
    /// polarity); below the threshold the fibre is cut there.
    pub level: f64,
}

/// A kink drawn into a fibre: a turn of known position, angle and
/// sharpness.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct KinkTruth {
    /// Where the turn is centred, on the centreline (`[x, y]` px).
    pub at_px: [f64; 2],
    /// Its arc length from the first centreline vertex (µm).
    pub at_um: f64,
    /// The angle the centreline turns by (degrees, 0–180).
    pub angle_deg: f64,
    /// The arc it takes (µm): 3.2 σ of its curvature's Gaussian bump, the
    /// span of the turn's central 80 % over 0.8, as the analysis measures
    /// its kinks' arcs.
    pub arc_um: f64,
}

/// Why a fibre's blob is not an object of the analysis.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Exclusion {
    /// It touches the ring (directly or through touching fibres).
    TouchesRing,
    /// Its centreline is not inside the ring's inner border.
    OutsideRing,
    /// It touches the image border (or, without a ring, the border margin).
    TouchesBorder,
    /// Its blob's Feret diameter is below L_min.
    Trash,
}

/// The paper's rules applied to the truth.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Oracle {
    /// Whether the analysis should report this fibre's blob as an object.
    pub object: bool,
    /// Why not, when `object` is false.
    pub excluded: Option<Exclusion>,
    /// The contract's status of the blob, when it is an object.
    pub status: Option<Status>,
    /// The grasp, when `status` is `graspable`.
    pub grasp: Option<Grasp>,
    /// How far (degrees) the chosen pair is from failing Conditions I–II:
    /// small margins are borderline cases.
    pub margin_deg: Option<f64>,
}

/// One fibre.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FibreTruth {
    /// Index in `fibres`; stable when a layout is moved and rendered again.
    pub id: u32,
    /// Shape family.
    pub kind: FibreKind,
    /// The deliberate hard case it stands for.
    pub role: Role,
    /// True centreline `[x, y]` px, tip to tip, sampled about every pixel.
    pub centreline_px: Vec<[f64; 2]>,
    /// Width at each centreline vertex (µm); 0 at the rounded tips.
    pub widths_um: Vec<f64>,
    /// Median width away from the tips (µm).
    pub width_um: f64,
    /// True length L(n): the centreline's length (µm).
    pub length_um: f64,
    /// Feret diameter of the fibre's outline (µm).
    pub feret_um: f64,
    /// `L(n) / F_max − 1`, F_max the long side of the outline's minimum-area rectangle.
    pub curl: f64,
    /// Whether the centreline lies wholly inside the ring's inner border.
    pub inside_ring: bool,
    /// Whether the fibre itself touches the ring.
    pub touches_ring: bool,
    /// Whether it touches the image border (without a ring: the border margin).
    pub touches_border: bool,
    /// Ids of the fibres it touches directly.
    pub overlaps: Vec<u32>,
    /// Index of its blob (fibres touching transitively share one).
    pub blob: u32,
    /// Number of fibres in its blob.
    pub blob_fibres: u32,
    /// Feret diameter of its blob (µm).
    pub blob_feret_um: f64,
    /// Distance from the centreline to the nearest other foreground (µm),
    /// capped at `params.clearance_search_um`.
    pub clearance_um: f64,
    /// Dim twisted stretches.
    pub dim_stretches: Vec<DimStretch>,
    /// The kinks drawn into the centreline (absent when none).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub kinks: Vec<KinkTruth>,
    /// The signal drawn at each centreline vertex (grey levels above the
    /// background, the light's fall-off included, before the blur), and
    /// the noise-free background's grey level there, as `[signal,
    /// background]`: what an overlap's brightness is judged from
    /// (`synth::visible`). Absent in older documents.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub signal: Vec<[f64; 2]>,
    /// The paper's verdict on the true geometry.
    pub oracle: Oracle,
}

impl FibreTruth {
    /// A fine: shorter than 1 mm, below L_min and trash on its own; the
    /// paper counts the fibres, not the fines.
    pub fn is_fine(&self) -> bool {
        self.kind == FibreKind::Fine
    }
}

/// A gap below this many px is touching (the middle of the avoided band).
const TOUCH_GAP: f64 = (TOUCH + APART) / 2.0;

/// Computes the ground truth of a layout.
pub fn ground_truth(spec: &SceneSpec, layout: &Layout, seed: u64) -> GroundTruth {
    let params = spec.oracle_params();
    let px = params.to_pixels();
    let um = spec.um_per_px;
    let n = layout.fibres.len();
    let wides: Vec<WidePolyline> = layout
        .fibres
        .iter()
        .map(|f| WidePolyline::new(&f.points, &f.half_widths))
        .collect();
    let boxes: Vec<[f64; 4]> = wides.iter().map(|w| w.bbox()).collect();
    let cap = px.clearance_search;

    // Edge distances between fibres, both ways: clear[i][j] is the smallest
    // distance from i's centreline to j's edge, gap[i][j] the edge-to-edge gap.
    let mut clearance_to_fibre: Vec<Vec<(usize, f64)>> = vec![Vec::new(); n];
    let mut touching: Vec<Vec<usize>> = vec![Vec::new(); n];
    // Near-touching pairs are apart whenever their gap is positive, however
    // small; their smallest gap, either way round.
    let pair_of = |i: usize, j: usize| {
        layout
            .near_touching
            .iter()
            .position(|&[a, b]| (a, b) == (i, j) || (a, b) == (j, i))
    };
    let mut pair_gap = vec![f64::INFINITY; layout.near_touching.len()];
    for i in 0..n {
        for j in 0..n {
            if i == j || !boxes_near(boxes[i], boxes[j], cap + 2.0) {
                continue;
            }
            let mut clear = f64::INFINITY;
            let mut gap = f64::INFINITY;
            for (p, hw) in wides[i].points().iter().zip(wides[i].half_widths()) {
                if let Some(e) = wides[j].edge_distance(*p, cap.max(hw + APART)) {
                    clear = clear.min(e);
                    gap = gap.min(e - hw);
                }
            }
            if clear.is_finite() {
                clearance_to_fibre[i].push((j, clear));
            }
            let pair = pair_of(i, j);
            if let Some(k) = pair {
                pair_gap[k] = pair_gap[k].min(gap);
            }
            if gap < if pair.is_some() { 0.0 } else { TOUCH_GAP } {
                touching[i].push(j);
            }
        }
    }
    // Touching is symmetric: either direction's gap suffices.
    for i in 0..n {
        for k in 0..touching[i].len() {
            let j = touching[i][k];
            if !touching[j].contains(&i) {
                touching[j].push(i);
            }
        }
    }
    for t in &mut touching {
        t.sort_unstable();
    }

    // Blobs by union-find.
    let mut parent: Vec<usize> = (0..n).collect();
    fn find(p: &mut [usize], i: usize) -> usize {
        let mut r = i;
        while p[r] != r {
            r = p[r];
        }
        let mut k = i;
        while p[k] != r {
            let next = p[k];
            p[k] = r;
            k = next;
        }
        r
    }
    for (i, near) in touching.iter().enumerate() {
        for &j in near {
            let (a, b) = (find(&mut parent, i), find(&mut parent, j));
            if a != b {
                parent[a.max(b)] = a.min(b);
            }
        }
    }
    let roots: Vec<usize> = (0..n).map(|i| find(&mut parent, i)).collect();
    let mut blob_ids: Vec<usize> = roots.clone();
    blob_ids.sort_unstable();
    blob_ids.dedup();
    let blob_of = |i: usize| blob_ids.binary_search(&roots[i]).unwrap();

    let (w, h) = (layout.width as f64, layout.height as f64);
    let margin = if layout.ring.is_some() {
        0.0
    } else {
        px.border_margin as f64
    };
    let ring_gap: Vec<f64> = wides
        .iter()
        .map(|wp| match &layout.ring {
            Some(r) => wp
                .points()
                .iter()
                .zip(wp.half_widths())
                .map(|(p, hw)| r.inside_by(*p) - hw)
                .fold(f64::INFINITY, f64::min),
            None => f64::INFINITY,
        })
        .collect();
    let border_gap: Vec<f64> = wides
        .iter()
        .map(|wp| {
            wp.points()
                .iter()
                .zip(wp.half_widths())
                .map(|(p, hw)| p[0].min(p[1]).min(w - 1.0 - p[0]).min(h - 1.0 - p[1]) - hw - margin)
                .fold(f64::INFINITY, f64::min)
        })
        .collect();

    // Per-blob facts.
    let nb = blob_ids.len();
    let mut members: Vec<Vec<usize>> = vec![Vec::new(); nb];
    for i in 0..n {
        members[blob_of(i)].push(i);
    }
    let outlines: Vec<Vec<[f64; 2]>> = layout
        .fibres
        .iter()
        .map(|f| outline(&f.points, &f.half_widths))
        .collect();
    let blob_feret: Vec<f64> = members
        .iter()
        .map(|m| {
            let pts: Vec<[f64; 2]> = m
                .iter()
                .flat_map(|&i| outlines[i].iter().copied())
                .collect();
            feret_diameter(&pts)
        })
        .collect();
    let blob_exclusion: Vec<Option<Exclusion>> = (0..nb)
        .map(|b| {
            let m = &members[b];
            if let Some(ring) = &layout.ring {
                if m.iter().any(|&i| ring_gap[i] < TOUCH_GAP) {
                    return Some(Exclusion::TouchesRing);
                }
                if m.iter().any(|&i| {
                    layout.fibres[i]
                        .points
                        .iter()
                        .any(|p| ring.inside_by(*p) <= 0.0)
                }) {
                    return Some(Exclusion::OutsideRing);
                }
            }
            if m.iter().any(|&i| border_gap[i] < TOUCH_GAP) {
                return Some(Exclusion::TouchesBorder);
            }
            if blob_feret[b] < px.l_min {
                return Some(Exclusion::Trash);
            }
            None
        })
        .collect();

    let visible: Vec<&super::layout::Speck> = layout.specks.iter().filter(|s| s.visible).collect();
    let rules = GraspRules::from_params(&px);
    let mut fibres = Vec::with_capacity(n);
    for (i, f) in layout.fibres.iter().enumerate() {
        let b = blob_of(i);
        let line = Polyline::new(f.points.clone());
        let length = line.length();
        // Clearance: fibres of other blobs, visible trash, the ring.
        let mut clear = cap;
        for &(j, c) in &clearance_to_fibre[i] {
            if blob_of(j) != b {
                clear = clear.min(c);
            }
        }
        for s in &visible {
            for p in &f.points {
                clear = clear.min(dist(*p, s.center) - s.radius);
            }
        }
        if let Some(r) = &layout.ring {
            for p in &f.points {
                clear = clear.min(r.inside_by(*p));
            }
        }
        let clear = clear.clamp(0.0, cap);

        let excluded = blob_exclusion[b];
        let (status, grasp, margin) = if excluded.is_some() {
            (None, None, None)
        } else if blob_feret[b] > px.l_max {
            (Some(Status::TooLong), None, None)
        } else if members[b].len() > 1 {
            (Some(Status::Overlapping), None, None)
        } else if clear < px.d_min {
            (Some(Status::TooClose), None, None)
        } else {
            match search(&line, &rules) {
                GraspSearch::TooShort => (Some(Status::TooShort), None, None),
                GraspSearch::NoGraspPoints => (Some(Status::NoGraspPoints), None, None),
                GraspSearch::Found(g) => (
                    Some(Status::Graspable),
                    Some(Grasp {
                        points_px: g.points,
                        span_um: g.span * um,
                        axis_deg: g.axis_deg,
                        points_stage_um: None,
                        table_rotation_deg: None,
                    }),
                    Some(g.margin_deg),
                ),
            }
        };
        let mut cum = vec![0.0; f.points.len()];
        for k in 1..f.points.len() {
            cum[k] = cum[k - 1] + dist(f.points[k - 1], f.points[k]);
        }
        let hw_max = f.half_widths.iter().copied().fold(0.0, f64::max);
        let mut inner: Vec<f64> = f
            .half_widths
            .iter()
            .zip(&cum)
            .filter(|(_, &s)| s.min(length - s) >= 2.0 * hw_max)
            .map(|(hw, _)| 2.0 * hw)
            .collect();
        if inner.is_empty() {
            inner = f.half_widths.iter().map(|hw| 2.0 * hw).collect();
        }
        inner.sort_by(f64::total_cmp);
        let width_med = inner[inner.len() / 2];
        let f_max = min_area_rect_long_side(&outlines[i]);
        fibres.push(FibreTruth {
            id: i as u32,
            kind: f.kind,
            role: f.role,
            centreline_px: f.points.clone(),
            widths_um: f
                .half_widths
                .iter()
                .map(|hw| (2.0 * hw * um * 100.0).round() / 100.0)
                .collect(),
            width_um: width_med * um,
            length_um: length * um,
            feret_um: feret_diameter(&outlines[i]) * um,
            curl: if f_max > 0.0 {
                length / f_max - 1.0
            } else {
                0.0
            },
            inside_ring: match &layout.ring {
                Some(r) => f.points.iter().all(|p| r.inside_by(*p) > 0.0),
                None => false,
            },
            touches_ring: ring_gap[i] < TOUCH_GAP,
            touches_border: border_gap[i] < TOUCH_GAP,
            overlaps: touching[i].iter().map(|&j| j as u32).collect(),
            blob: b as u32,
            blob_fibres: members[b].len() as u32,
            blob_feret_um: blob_feret[b] * um,
            clearance_um: clear * um,
            dim_stretches: f
                .dim
                .iter()
                .map(|d| DimStretch {
                    from_um: d.from * um,
                    to_um: d.to * um,
                    level: d.level,
                })
                .collect(),
            kinks: f
                .kinks
                .iter()
                .map(|k| KinkTruth {
                    at_px: Polyline::new(f.points.clone()).point_at(k.at),
                    at_um: k.at * um,
                    angle_deg: k.angle.abs().to_degrees(),
                    arc_um: 3.2 * k.spread * um,
                })
                .collect(),
            signal: f
                .points
                .iter()
                .zip(&f.amplitude)
                .map(|(&p, &a)| {
                    let round = |v: f64| (v * 100.0).round() / 100.0;
                    [
                        round(super::layout::illumination(layout, p) * a),
                        round(super::layout::background_at(layout, p)),
                    ]
                })
                .collect(),
            oracle: Oracle {
                object: excluded.is_none(),
                excluded,
                status,
                grasp,
                margin_deg: margin,
            },
        });
    }
    GroundTruth {
        schema: TRUTH_SCHEMA.to_string(),
        seed,
        width: layout.width,
        height: layout.height,
        um_per_px: um,
        polarity: spec.polarity,
        params,
        ring: layout.ring.as_ref().map(|r| RingTruth {
            center_px: r.center,
            inner_radius_px: r.inner_radius,
            outer_radius_px: r.outer_radius,
        }),
        fibres,
        specks: layout
            .specks
            .iter()
            .map(|s| SpeckTruth {
                center_px: s.center,
                radius_px: s.radius,
                visible: s.visible,
            })
            .collect(),
        near_touching: layout
            .near_touching
            .iter()
            .zip(&pair_gap)
            .filter(|&(&[a, b], _)| a < n && b < n)
            .map(|(&[a, b], &g)| NearTouchingPair {
                fibres: [a as u32, b as u32],
                gap_px: (g * 1000.0).round() / 1000.0,
            })
            .collect(),
        optics: Some(OpticsTruth {
            blur_sigma_px: spec.blur_sigma_px,
            noise_sigma: spec.noise_sigma,
        }),
    }
}

/// The fibre's outline: the centreline offset by the half-width on both sides.
fn outline(points: &[[f64; 2]], hws: &[f64]) -> Vec<[f64; 2]> {
    let n = points.len();
    let mut out = Vec::with_capacity(2 * n);
    for i in 0..n {
        let a = points[i.saturating_sub(1)];
        let b = points[(i + 1).min(n - 1)];
        let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
        let l = (dx * dx + dy * dy).sqrt().max(1e-12);
        let (nx, ny) = (-dy / l * hws[i], dx / l * hws[i]);
        let p = points[i];
        out.push([p[0] + nx, p[1] + ny]);
        out.push([p[0] - nx, p[1] - ny]);
    }
    out
}
