//! The fit of `px_to_stage_um`'s linear part from fibres seen at known stage
//! positions (pure: numbers in, numbers out; `fibregrasp calibrate` feeds it).
//!
//! The model: a fibre `k` lies on the stage, so when the stage stands at
//! `s_j` (µm) it is seen at pixel `p_kj = B·s_j + q_k`, where `B = A⁻¹` is
//! the inverse of the linear part `A` of pixel → stage µm, and `q_k` is where
//! the fibre would be seen with the stage at 0, 0 (its own offset). The
//! stage positions are exact (the stage's own readout); the pixel positions
//! carry the measurement's noise, so the least-squares fit is of the pixels
//! on the positions: with each fibre's means `s̄_k`, `p̄_k` taken out, `B`
//! minimises `Σ (Δp − B·Δs)ᵀ·W_k·(Δp − B·Δs)` over every fibre and
//! position, and `A = B⁻¹`. The weight `W_k` says how sure a fibre's point
//! is in each direction (a skeleton's centroid is ten times surer across the
//! fibre than along it); with the identity for every fibre this is
//! `B = (Σ Δp·Δsᵀ)(Σ Δs·Δsᵀ)⁻¹`. A fibre's residual at a position is how far, in µm on the
//! stage, it is from where the fit puts it: `A·(Δp − B·Δs) = A·Δp − Δs`.
//!
//! The offset of `px_to_stage_um` cannot come from moves: they show only
//! differences. [`StageFit::px_to_stage_um`] takes it from one point whose
//! pixel and stage coordinates are known.

use crate::mat2::{self, Mat2};

/// One fibre seen at one stage position.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Sighting {
    /// Which fibre (any label, the same at every position).
    pub fibre: usize,
    /// Which stage position (an index into the positions).
    pub position: usize,
    /// Where the fibre was seen (px, a sub-pixel point that moves with it).
    pub px: [f64; 2],
    /// How sure the point is, by direction: the inverse of its covariance
    /// up to a common factor (symmetric, positive definite); the identity
    /// when all directions are alike. A fibre's weight is the mean of its
    /// sightings'.
    pub weight: Mat2,
}

impl Sighting {
    /// A sighting as sure in every direction.
    pub fn new(fibre: usize, position: usize, px: [f64; 2]) -> Sighting {
        Sighting {
            fibre,
            position,
            px,
            weight: IDENTITY,
        }
    }
}

/// The identity.
const IDENTITY: Mat2 = [[1.0, 0.0], [0.0, 1.0]];

/// Why no map can be fitted.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum FitError {
    /// Fewer than two fibres' worth of moves, or the moves lie on a line.
    #[error(
        "the stage positions where fibres were seen lie on a line (or fewer than three \
         differ): the fit needs at least three positions, not on one line, with the same \
         fibres seen at them"
    )]
    Collinear,
    /// The fibres did not move with the stage.
    #[error("the fibres did not move with the stage: the fitted map is singular")]
    Singular,
    /// A sighting names a position that is not given.
    #[error("a sighting of fibre {fibre} names position {position}, but only {count} are given")]
    NoSuchPosition {
        /// The fibre.
        fibre: usize,
        /// Its position index.
        position: usize,
        /// The positions given.
        count: usize,
    },
}

/// A fibre's residual at a position.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Residual {
    /// The fibre.
    pub fibre: usize,
    /// The position's index.
    pub position: usize,
    /// Where the fit puts the fibre less where it was seen, on the stage (µm).
    pub um: [f64; 2],
    /// The same in pixels, weighted by the fibre's weight (`√(eᵀ·W·e)`):
    /// how unlikely it is, whichever way the point is less sure.
    pub weighted_px: f64,
}

/// The residuals at one position, summed up.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PositionResiduals {
    /// The position's index.
    pub position: usize,
    /// Fibres used at it.
    pub fibres: usize,
    /// Root mean square of the residuals' lengths (µm); 0 without fibres.
    pub rms_um: f64,
    /// The longest residual (µm) and its fibre.
    pub max: Option<(f64, usize)>,
}

/// The fitted linear part and how well it fits.
#[derive(Debug, Clone, PartialEq)]
pub struct StageFit {
    /// `A`: pixel → stage µm (µm per px), rows `[a, b]`, `[d, e]`.
    pub px_to_um: Mat2,
    /// `B = A⁻¹`: stage µm → pixel (px per µm), what a move does to the image.
    pub um_to_px: Mat2,
    /// Every sighting's residual, of the fibres seen at two positions or more.
    pub residuals: Vec<Residual>,
    /// How many positions were given.
    positions: usize,
}

/// The symmetric 2×2 sum `Σ u·vᵀ` grows by `u·vᵀ`.
fn add_outer(m: &mut Mat2, u: [f64; 2], v: [f64; 2]) {
    for (r, ur) in u.iter().enumerate() {
        for (c, vc) in v.iter().enumerate() {
            m[r][c] += ur * vc;
        }
    }
}

/// Solves `m·x = v` (4×4) by elimination with partial pivoting; `None`
/// when `m` is singular.
fn solve4(mut m: [[f64; 4]; 4], mut v: [f64; 4]) -> Option<[f64; 4]> {
    let scale = m.iter().flatten().fold(0.0f64, |a, x| a.max(x.abs()));
    for c in 0..4 {
        let p = (c..4).max_by(|&i, &j| m[i][c].abs().total_cmp(&m[j][c].abs()))?;
        // Not above the limit, or not a number: singular.
        if m[p][c].abs().partial_cmp(&(1e-12 * scale)) != Some(std::cmp::Ordering::Greater) {
            return None;
        }
        m.swap(c, p);
        v.swap(c, p);
        let pivot = m[c];
        for r in c + 1..4 {
            let f = m[r][c] / pivot[c];
            for (x, p) in m[r].iter_mut().zip(pivot).skip(c) {
                *x -= f * p;
            }
            v[r] -= f * v[c];
        }
    }
    let mut x = [0.0; 4];
    for r in (0..4).rev() {
        let tail: f64 = (r + 1..4).map(|k| m[r][k] * x[k]).sum();
        x[r] = (v[r] - tail) / m[r][r];
    }
    Some(x)
}

/// Whether a scatter `Σ Δs·Δsᵀ` spreads in two directions: its smaller
/// eigenvalue is not tiny beside its larger (moves along one line only tell
/// one direction).
fn spread_in_two_directions(ss: Mat2) -> bool {
    let (tr, d) = (ss[0][0] + ss[1][1], mat2::det(ss));
    let disc = ((tr * tr / 4.0) - d).max(0.0).sqrt();
    let (big, small) = (tr / 2.0 + disc, tr / 2.0 - disc);
    big > 0.0 && small > 1e-9 * big
}

/// Whether stage positions spread in two directions (not all on a line).
pub fn spans_a_plane(positions_um: &[[f64; 2]]) -> bool {
    let n = positions_um.len().max(1) as f64;
    let mut mean = [0.0; 2];
    for p in positions_um {
        mean = [mean[0] + p[0] / n, mean[1] + p[1] / n];
    }
    let mut ss = [[0.0; 2]; 2];
    for p in positions_um {
        let d = [p[0] - mean[0], p[1] - mean[1]];
        add_outer(&mut ss, d, d);
    }
    spread_in_two_directions(ss)
}

/// Fits `A` to the `sightings` of fibres at the stage `positions_um`.
///
/// ```
/// use fibregrasp::calibration::fit::{fit, Sighting};
/// // 11 µm/px, stage +Y up the image: a move of +110 µm in X moves the
/// // fibres 10 px right, +110 µm in Y moves them 10 px up.
/// let positions = [[0.0, 0.0], [110.0, 0.0], [0.0, 110.0]];
/// let seen = Sighting::new;
/// let sightings = [
///     seen(0, 0, [100.0, 50.0]), seen(0, 1, [110.0, 50.0]), seen(0, 2, [100.0, 40.0]),
///     seen(1, 0, [300.0, 80.0]), seen(1, 1, [310.0, 80.0]), seen(1, 2, [300.0, 70.0]),
/// ];
/// let f = fit(&positions, &sightings).unwrap();
/// let a = f.px_to_um;
/// assert!((a[0][0] - 11.0).abs() < 1e-9 && (a[1][1] + 11.0).abs() < 1e-9);
/// assert!(a[0][1].abs() < 1e-9 && a[1][0].abs() < 1e-9);
/// ```
pub fn fit(positions_um: &[[f64; 2]], sightings: &[Sighting]) -> Result<StageFit, FitError> {
    if let Some(s) = sightings.iter().find(|s| s.position >= positions_um.len()) {
        return Err(FitError::NoSuchPosition {
            fibre: s.fibre,
            position: s.position,
            count: positions_um.len(),
        });
    }
    // Each fibre's sightings, less its means, and its weight, of the fibres
    // seen twice or more. With a weight constant per fibre, its offset q_k
    // at the optimum is its mean of p − B·s whatever B: the means come out.
    let mut fibres: Vec<usize> = sightings.iter().map(|s| s.fibre).collect();
    fibres.sort_unstable();
    fibres.dedup();
    let mut centred: Vec<(Sighting, [f64; 2], [f64; 2], Mat2)> = Vec::new();
    for &k in &fibres {
        let own: Vec<&Sighting> = sightings.iter().filter(|s| s.fibre == k).collect();
        if own.len() < 2 {
            continue;
        }
        let n = own.len() as f64;
        let mut mean_s = [0.0; 2];
        let mut mean_p = [0.0; 2];
        let mut w = [[0.0; 2]; 2];
        for s in &own {
            let q = positions_um[s.position];
            for i in 0..2 {
                mean_s[i] += q[i] / n;
                mean_p[i] += s.px[i] / n;
                for (wij, sij) in w[i].iter_mut().zip(s.weight[i]) {
                    *wij += sij / n;
                }
            }
        }
        for s in own {
            let q = positions_um[s.position];
            let ds = [q[0] - mean_s[0], q[1] - mean_s[1]];
            let dp = [s.px[0] - mean_p[0], s.px[1] - mean_p[1]];
            centred.push((*s, ds, dp, w));
        }
    }
    let mut ss = [[0.0; 2]; 2];
    for (_, ds, _, _) in &centred {
        add_outer(&mut ss, *ds, *ds);
    }
    if !spread_in_two_directions(ss) {
        return Err(FitError::Collinear);
    }
    // Weighted least squares in b = (B00, B01, B10, B11): the residual is
    // Δp − M·b with M = [[Δs0, Δs1, 0, 0], [0, 0, Δs0, Δs1]], so the normal
    // equations are Σ Mᵀ·W·M b = Σ Mᵀ·W·Δp.
    let mut normal = [[0.0; 4]; 4];
    let mut rhs = [0.0; 4];
    for (_, ds, dp, w) in &centred {
        let m = [[ds[0], ds[1], 0.0, 0.0], [0.0, 0.0, ds[0], ds[1]]];
        let wp = mat2::mul_vec(*w, *dp);
        for a in 0..4 {
            rhs[a] += m[0][a] * wp[0] + m[1][a] * wp[1];
            for c in 0..4 {
                let wm = [
                    w[0][0] * m[0][c] + w[0][1] * m[1][c],
                    w[1][0] * m[0][c] + w[1][1] * m[1][c],
                ];
                normal[a][c] += m[0][a] * wm[0] + m[1][a] * wm[1];
            }
        }
    }
    let b = solve4(normal, rhs).ok_or(FitError::Collinear)?;
    let um_to_px = [[b[0], b[1]], [b[2], b[3]]];
    let px_to_um = mat2::inverse(um_to_px).ok_or(FitError::Singular)?;
    let residuals = centred
        .iter()
        .map(|(s, ds, dp, w)| {
            let predicted = mat2::mul_vec(um_to_px, *ds);
            let e_px = [predicted[0] - dp[0], predicted[1] - dp[1]];
            let we = mat2::mul_vec(*w, e_px);
            Residual {
                fibre: s.fibre,
                position: s.position,
                um: mat2::mul_vec(px_to_um, e_px),
                weighted_px: (e_px[0] * we[0] + e_px[1] * we[1]).max(0.0).sqrt(),
            }
        })
        .collect();
    Ok(StageFit {
        px_to_um,
        um_to_px,
        residuals,
        positions: positions_um.len(),
    })
}

/// The fit of [`fit`], then again without the sightings far off it: those
/// whose weighted residual is over `factor` times the typical one (1.4826 ×
/// their median, a robust standard deviation), such as a fibre that moved
/// between two positions or whose skeleton changed. Returns the second fit
/// and the residuals (of the first) of the sightings left out.
///
/// ```
/// use fibregrasp::calibration::fit::{fit_leaving_out, Sighting};
/// let positions = [[0.0, 0.0], [110.0, 0.0], [0.0, 110.0], [110.0, 110.0]];
/// let mut sightings = Vec::new();
/// for k in 0..6 {
///     for (j, s) in positions.iter().enumerate() {
///         // 11 µm/px, y up, a little noise; fibre 2 pushed 4 px at position 3.
///         let wobble = 0.05 * (((k * 4 + j) * 7919 % 13) as f64 / 6.0 - 1.0);
///         let push = if (k, j) == (2, 3) { 4.0 } else { 0.0 };
///         let px = [100.0 * k as f64 + s[0] / 11.0 + wobble + push, 50.0 - s[1] / 11.0];
///         sightings.push(Sighting::new(k, j, px));
///     }
/// }
/// let (f, out) = fit_leaving_out(&positions, &sightings, 5.0).unwrap();
/// assert_eq!(out.len(), 1);
/// assert_eq!((out[0].fibre, out[0].position), (2, 3));
/// assert!((f.px_to_um[0][0] - 11.0).abs() < 0.05);
/// ```
pub fn fit_leaving_out(
    positions_um: &[[f64; 2]],
    sightings: &[Sighting],
    factor: f64,
) -> Result<(StageFit, Vec<Residual>), FitError> {
    let first = fit(positions_um, sightings)?;
    let mut sizes: Vec<f64> = first.residuals.iter().map(|r| r.weighted_px).collect();
    sizes.sort_by(f64::total_cmp);
    let typical = 1.4826 * sizes.get(sizes.len() / 2).copied().unwrap_or(0.0);
    let limit = factor * typical.max(1e-6);
    let out: Vec<Residual> = first
        .residuals
        .iter()
        .filter(|r| r.weighted_px > limit)
        .copied()
        .collect();
    if out.is_empty() {
        return Ok((first, out));
    }
    let kept: Vec<Sighting> = sightings
        .iter()
        .filter(|s| {
            !out.iter()
                .any(|r| r.fibre == s.fibre && r.position == s.position)
        })
        .copied()
        .collect();
    Ok((fit(positions_um, &kept)?, out))
}

impl StageFit {
    /// The residuals position by position, in the positions' order.
    pub fn by_position(&self) -> Vec<PositionResiduals> {
        (0..self.positions)
            .map(|position| {
                let mut sum2 = 0.0;
                let mut fibres = 0;
                let mut max: Option<(f64, usize)> = None;
                for r in self.residuals.iter().filter(|r| r.position == position) {
                    let len = r.um[0].hypot(r.um[1]);
                    sum2 += len * len;
                    fibres += 1;
                    if max.is_none_or(|(m, _)| len > m) {
                        max = Some((len, r.fibre));
                    }
                }
                PositionResiduals {
                    position,
                    fibres,
                    rms_um: if fibres > 0 {
                        (sum2 / fibres as f64).sqrt()
                    } else {
                        0.0
                    },
                    max,
                }
            })
            .collect()
    }

    /// The whole map `[[a, b, c], [d, e, f]]`, its offset chosen so that
    /// pixel `origin_px` maps to `origin_stage_um`.
    ///
    /// ```
    /// use fibregrasp::calibration::fit::{fit, Sighting};
    /// let positions = [[0.0, 0.0], [110.0, 0.0], [0.0, 110.0]];
    /// let sightings: Vec<Sighting> = (0..3)
    ///     .map(|j| Sighting::new(0, j, [[5.0, 5.0], [15.0, 5.0], [5.0, -5.0]][j]))
    ///     .collect();
    /// let m = fit(&positions, &sightings).unwrap().px_to_stage_um([100.0, 200.0], [0.0, 0.0]);
    /// assert!((m[0][2] + 1100.0).abs() < 1e-9 && (m[1][2] - 2200.0).abs() < 1e-9);
    /// ```
    pub fn px_to_stage_um(&self, origin_px: [f64; 2], origin_stage_um: [f64; 2]) -> [[f64; 3]; 2] {
        let a = self.px_to_um;
        let at = mat2::mul_vec(a, origin_px);
        [
            [a[0][0], a[0][1], origin_stage_um[0] - at[0]],
            [a[1][0], a[1][1], origin_stage_um[1] - at[1]],
        ]
    }

    /// The scale, `|det A|^½` (µm per px): what `um_per_px` should be.
    pub fn scale_um_per_px(&self) -> f64 {
        mat2::det(self.px_to_um).abs().sqrt()
    }

    /// Whether the map mirrors the image (`det A < 0`), as a stage whose +Y
    /// points up the image does (image rows count down).
    pub fn mirrored(&self) -> bool {
        mat2::det(self.px_to_um) < 0.0
    }

    /// The direction of the image's +x axis on the stage (degrees, from +X
    /// towards +Y): how far the camera is turned against the stage.
    pub fn x_axis_deg(&self) -> f64 {
        let a = self.px_to_um;
        a[1][0].atan2(a[0][0]).to_degrees()
    }

    /// The lengths on the stage of one pixel along the image's x and y
    /// (µm): unequal for pixels that are not square or a tilted camera.
    pub fn axis_scales_um(&self) -> [f64; 2] {
        let a = self.px_to_um;
        [a[0][0].hypot(a[1][0]), a[0][1].hypot(a[1][1])]
    }

    /// The angle between the image's axes on the stage (degrees): 90 for
    /// square pixels and a camera square to the stage.
    pub fn axes_angle_deg(&self) -> f64 {
        let a = self.px_to_um;
        let [sx, sy] = self.axis_scales_um();
        let cos = (a[0][0] * a[0][1] + a[1][0] * a[1][1]) / (sx * sy);
        cos.clamp(-1.0, 1.0).acos().to_degrees()
    }
}

#[cfg(test)]
mod tests;
