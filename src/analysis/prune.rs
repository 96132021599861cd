//! Spur pruning, as the paper's section 3.2 describes it: find the skeleton's
//! end points and branch points with 3×3 hit-or-miss kernels, remove every
//! section from an end point to a branch point shorter than λ, and repeat
//! until nothing changes (so branched spurs go too).
//!
//! On a one-pixel-wide skeleton the hit-or-miss kernels reduce to counting
//! 8-neighbours: the end-point kernels (a centre with exactly one neighbour,
//! in all eight positions) and the branch-point kernels (a centre with three
//! or more neighbours: T and Y shapes in all orientations) are exactly the
//! pixels with one and with ≥ 3 neighbours, which is how they are found here.
//! A section's length counts 1 per edge step and √2 per diagonal step, up to
//! the branch point.
//!
//! Removing a spur can leave a stray pixel at its junction that would still
//! count as a branch point; after each removal the skeleton is thinned again
//! (only simple, non-end pixels go, so nothing else changes).

use super::skeleton::{neighbourhood, rethin_near, thin_points, NEIGHBOURS};

/// Number of set 8-neighbours of pixel `i`.
#[inline]
pub fn degree(buf: &[u8], w: usize, i: usize) -> u32 {
    neighbourhood(buf, w, i).count_ones()
}

/// The set pixels with exactly one neighbour (end points) and with three or
/// more (branch points) of a padded buffer.
pub fn end_and_branch_points(buf: &[u8], w: usize, pts: &[usize]) -> (Vec<usize>, Vec<usize>) {
    let mut ends = Vec::new();
    let mut branches = Vec::new();
    for &i in pts {
        match degree(buf, w, i) {
            1 => ends.push(i),
            d if d >= 3 => branches.push(i),
            _ => {}
        }
    }
    (ends, branches)
}

fn neighbour_indices(buf: &[u8], w: usize, i: usize) -> impl Iterator<Item = (usize, f64)> + '_ {
    NEIGHBOURS.iter().filter_map(move |&(dx, dy)| {
        let j = (i as isize + dx as isize + dy as isize * w as isize) as usize;
        let step = if dx != 0 && dy != 0 {
            std::f64::consts::SQRT_2
        } else {
            1.0
        };
        (buf[j] != 0).then_some((j, step))
    })
}

/// The pixels of the section from end point `e` up to (not including) the
/// first branch point, if that section is shorter than `limit(branch)`
/// (the paper's λ, or more on a wide fibre); no section of `cap` or longer
/// is.
fn short_spur_within(
    buf: &[u8],
    w: usize,
    e: usize,
    cap: f64,
    limit: &dyn Fn(usize) -> f64,
) -> Option<Spur> {
    let mut path = vec![e];
    let mut len = 0.0;
    let mut prev = usize::MAX;
    let mut cur = e;
    loop {
        let mut next = None;
        for (j, step) in neighbour_indices(buf, w, cur) {
            if j != prev {
                next = Some((j, step));
                break;
            }
        }
        let (j, step) = next?;
        len += step;
        if len >= cap {
            return None;
        }
        match degree(buf, w, j) {
            d if d >= 3 => {
                return (len < limit(j)).then_some(Spur {
                    path,
                    branch: j,
                    len,
                })
            }
            2 => {
                prev = cur;
                cur = j;
                path.push(j);
            }
            // The other end: a whole skeleton, not a spur.
            _ => return None,
        }
    }
}

/// A section from an end point to a branch point, to be pruned.
struct Spur {
    /// Its pixels, from the end, the branch point left out.
    path: Vec<usize>,
    /// The branch point it joins.
    branch: usize,
    /// Its length (px).
    len: f64,
}

/// Prunes spurs shorter than `lambda` (px) from a padded skeleton buffer in
/// place; returns the number of pixels removed.
///
/// ```
/// use fibregrasp::analysis::prune::prune;
/// // A horizontal line with a two-pixel spur pointing up from its middle.
/// let (w, h) = (12, 6);
/// let mut b = vec![0u8; w * h];
/// for x in 1..11 { b[3 * w + x] = 1; }
/// b[2 * w + 5] = 1;
/// b[1 * w + 5] = 1;
/// assert_eq!(prune(&mut b, w, h, 3.0), 2);
/// assert!((1..11).all(|x| b[3 * w + x] == 1));
/// assert_eq!(b.iter().filter(|&&v| v != 0).count(), 10);
/// ```
pub fn prune(buf: &mut [u8], w: usize, h: usize, lambda: f64) -> usize {
    let mut pts: Vec<usize> = (0..w * h).filter(|&i| buf[i] != 0).collect();
    prune_from(buf, w, &mut pts, lambda, false)
}

/// Beyond the paper: a spur is what the fibre's own width makes of a bump
/// or a speck on its edge, not a branch. [`prune`] on a thinned skeleton
/// and a known list of its set pixels (kept up to date), where a section
/// from an end to a branch point is also pruned when it is shorter than
/// `ratio` times the fibre's width at that branch point, as `width(branch)`
/// (px) gives it: a bump's spur runs half the width to the edge and on
/// through the bump, so on a wide fibre it outgrows λ. `ratio` 0 is the
/// paper's λ alone. In both, two spurs that are the ends of a fibre
/// crossing this one stay (`crossing_spurs`).
///
/// ```
/// use fibregrasp::analysis::prune::{prune_relative, shape};
/// // A line with a 6 px spur up from its middle: longer than λ = 3, but
/// // shorter than 1.5 times a width of 5 px at the junction.
/// let (w, h) = (20, 10);
/// let mut b = vec![0u8; w * h];
/// for x in 1..19 { b[8 * w + x] = 1; }
/// for y in 2..8 { b[y * w + 9] = 1; }
/// let mut pts: Vec<usize> = (0..w * h).filter(|&i| b[i] != 0).collect();
/// let mut kept = b.clone();
/// let mut kept_pts = pts.clone();
/// prune_relative(&mut kept, w, &mut kept_pts, 3.0, 0.0, &|_| 5.0);
/// assert!(shape(&kept, w, &kept_pts).overlapping());
/// prune_relative(&mut b, w, &mut pts, 3.0, 1.5, &|_| 5.0);
/// assert!(!shape(&b, w, &pts).overlapping());
/// ```
pub fn prune_relative(
    buf: &mut [u8],
    w: usize,
    pts: &mut Vec<usize>,
    lambda: f64,
    ratio: f64,
    width: &dyn Fn(usize) -> f64,
) -> usize {
    let crossing = Some(width);
    let removed = prune_with(buf, w, pts, lambda, &|_| lambda, true, false, crossing);
    if ratio <= 0.0 {
        return removed;
    }
    // Then the longer spurs of a wide fibre; where every section but one
    // at a branch point would go (the fork of a wide, rounded tip), the
    // longest stays, so the fibre keeps its length.
    let limit = |j: usize| lambda.max(ratio * width(j));
    removed + prune_with(buf, w, pts, f64::INFINITY, &limit, true, true, crossing)
}

/// How far (px) beyond the fibre's edge each of two opposite spurs must
/// reach to be the two ends of a fibre crossing it (`crossing_spurs`).
pub const CROSSING_STUB_PX: f64 = 3.0;

/// Beyond the paper: two spurs that leave a fibre at one place on opposite
/// sides are the two ends of a short fibre crossing it (a fine laid across
/// a wide fibre shows its ends as two stubs, each shorter than λ), not two
/// bumps: which of `found` are such pairs. Two spurs are a pair when their
/// branch points lie within the fibre's width (`width(branch)`, px, at
/// least 3 px) of each other, each reaches [`CROSSING_STUB_PX`] beyond the
/// fibre's edge (half its width), and they leave in opposite directions
/// (within 30°). The fork of a wide, rounded or cut tip leaves forwards,
/// not opposite, and a bump has no partner opposite.
fn crossing_spurs(found: &[Spur], w: usize, width: &dyn Fn(usize) -> f64) -> Vec<bool> {
    let at = |i: usize| [(i % w) as f64, (i / w) as f64];
    let dir = |s: &Spur| {
        let (e, b) = (at(s.path[0]), at(s.branch));
        let (dx, dy) = (e[0] - b[0], e[1] - b[1]);
        let n = dx.hypot(dy).max(1e-9);
        [dx / n, dy / n]
    };
    let stub = |s: &Spur| s.len >= 0.5 * width(s.branch) + CROSSING_STUB_PX;
    let mut pair = vec![false; found.len()];
    for a in 0..found.len() {
        if !stub(&found[a]) {
            continue;
        }
        for b in a + 1..found.len() {
            let (sa, sb) = (&found[a], &found[b]);
            if !stub(sb) {
                continue;
            }
            let (ba, bb) = (at(sa.branch), at(sb.branch));
            let near = width(sa.branch).max(width(sb.branch)).max(3.0);
            if (ba[0] - bb[0]).hypot(ba[1] - bb[1]) > near {
                continue;
            }
            let (da, db) = (dir(sa), dir(sb));
            if da[0] * db[0] + da[1] * db[1] < -(30f64.to_radians().cos()) {
                pair[a] = true;
                pair[b] = true;
            }
        }
    }
    pair
}

/// [`prune`], on a skeleton already `thinned` or not: after the first
/// removal, thinned again where the spurs were (the rest cannot change) or,
/// when it was not thinned, all of it.
fn prune_from(buf: &mut [u8], w: usize, pts: &mut Vec<usize>, lambda: f64, thinned: bool) -> usize {
    prune_with(buf, w, pts, lambda, &|_| lambda, thinned, false, None)
}

/// [`prune_from`] with [`short_spur_within`]'s `cap` and `limit`; with
/// `keep_longest`, of the spurs at a branch point that would leave it one
/// section, the longest stays; with a fibre's `crossing` width, the pairs
/// of spurs that are a fibre crossing it stay ([`crossing_spurs`]).
#[allow(clippy::too_many_arguments)]
fn prune_with(
    buf: &mut [u8],
    w: usize,
    pts: &mut Vec<usize>,
    cap: f64,
    limit: &dyn Fn(usize) -> f64,
    thinned: bool,
    keep_longest: bool,
    crossing: Option<&dyn Fn(usize) -> f64>,
) -> usize {
    let mut thinned = thinned;
    let before = pts.len();
    loop {
        let (ends, branches) = end_and_branch_points(buf, w, pts);
        if branches.is_empty() {
            break;
        }
        let mut found: Vec<Spur> = ends
            .iter()
            .filter_map(|&e| short_spur_within(buf, w, e, cap, limit))
            .collect();
        if let Some(width) = crossing {
            let pair = crossing_spurs(&found, w, width);
            let mut k = 0;
            found.retain(|_| {
                k += 1;
                !pair[k - 1]
            });
        }
        if keep_longest {
            let mut keep = vec![false; found.len()];
            for (i, sp) in found.iter().enumerate() {
                let at: Vec<usize> = (0..found.len())
                    .filter(|&k| found[k].branch == sp.branch)
                    .collect();
                if at.len() + 1 >= degree(buf, w, sp.branch) as usize {
                    let longest = at
                        .iter()
                        .copied()
                        .max_by(|&a, &b| found[a].len.total_cmp(&found[b].len).then(b.cmp(&a)))
                        .unwrap_or(i);
                    keep[longest] = true;
                }
            }
            let mut k = 0;
            found.retain(|_| {
                k += 1;
                !keep[k - 1]
            });
        }
        let spurs: Vec<Vec<usize>> = found.into_iter().map(|s| s.path).collect();
        if spurs.is_empty() {
            break;
        }
        for s in &spurs {
            for &i in s {
                buf[i] = 0;
            }
        }
        pts.retain(|&i| buf[i] != 0);
        if thinned {
            let removed: Vec<usize> = spurs.concat();
            rethin_near(buf, w, pts, &removed);
        } else {
            thin_points(buf, w, pts);
            thinned = true;
        }
    }
    before - pts.len()
}

/// What is left after pruning.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct SkeletonShape {
    /// End points (buffer indices).
    pub ends: Vec<usize>,
    /// Branch points (buffer indices).
    pub branches: Vec<usize>,
    /// Whether the skeleton is a closed loop (every pixel has two neighbours).
    pub closed_loop: bool,
}

impl SkeletonShape {
    /// The paper's overlap test: a remaining branch point, or a closed loop.
    pub fn overlapping(&self) -> bool {
        !self.branches.is_empty() || self.closed_loop
    }
}

/// Classifies a pruned skeleton given as its set pixels.
pub fn shape(buf: &[u8], w: usize, pts: &[usize]) -> SkeletonShape {
    let (ends, branches) = end_and_branch_points(buf, w, pts);
    let closed_loop =
        ends.is_empty() && branches.is_empty() && pts.iter().all(|&i| degree(buf, w, i) == 2);
    SkeletonShape {
        ends,
        branches,
        closed_loop: closed_loop && !pts.is_empty(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::analysis::skeleton::thin_padded;

    fn from_rows(rows: &[&str]) -> (Vec<u8>, usize, usize) {
        // Pad by one on each side.
        let (w, h) = (rows[0].len() + 2, rows.len() + 2);
        let mut b = vec![0u8; w * h];
        for (y, r) in rows.iter().enumerate() {
            for (x, c) in r.chars().enumerate() {
                b[(y + 1) * w + x + 1] = (c == '#') as u8;
            }
        }
        (b, w, h)
    }

    fn pts(b: &[u8]) -> Vec<usize> {
        (0..b.len()).filter(|&i| b[i] != 0).collect()
    }

    #[test]
    fn a_cross_keeps_its_branch_point() {
        let (mut b, w, h) = from_rows(&[
            "......#......",
            "......#......",
            "......#......",
            "......#......",
            "#############",
            "......#......",
            "......#......",
            "......#......",
            "......#......",
        ]);
        thin_padded(&mut b, w, h);
        prune(&mut b, w, h, 3.0);
        let s = shape(&b, w, &pts(&b));
        assert!(s.overlapping());
        assert_eq!(s.ends.len(), 4);
    }

    /// A line 30 px long with spurs of `up` and `down` px from its middle,
    /// pruned with λ = 10 px and a width of 5 px everywhere.
    fn line_with_spurs(up: usize, down: usize) -> SkeletonShape {
        let (w, h) = (34, 24);
        let mut b = vec![0u8; w * h];
        for x in 2..32 {
            b[12 * w + x] = 1;
        }
        for d in 1..=up {
            b[(12 - d) * w + 17] = 1;
        }
        for d in 1..=down {
            b[(12 + d) * w + 17] = 1;
        }
        let mut p = pts(&b);
        prune_relative(&mut b, w, &mut p, 10.0, 1.5, &|_| 5.0);
        shape(&b, w, &p)
    }

    #[test]
    fn two_stubs_leaving_opposite_sides_at_one_place_are_a_crossing_fibre() {
        // A fine laid across a fibre: both ends stand out, each shorter
        // than λ; it stays a branch point.
        assert!(line_with_spurs(7, 7).overlapping());
        // One bump, or two bumps too short to stand beyond the edge, go.
        assert!(!line_with_spurs(7, 0).overlapping());
        assert!(!line_with_spurs(4, 4).overlapping());
    }

    #[test]
    fn branched_spurs_go_in_later_rounds() {
        // A long line with a forked spur: the fork's arms are removed first,
        // then its stem.
        let (mut b, w, h) = from_rows(&[
            "....#.#.........",
            ".....#..........",
            ".....#..........",
            "################",
        ]);
        let removed = prune(&mut b, w, h, 3.0);
        let s = shape(&b, w, &pts(&b));
        assert!(!s.overlapping(), "{s:?}");
        assert_eq!(s.ends.len(), 2);
        assert_eq!(removed, 4);
    }

    #[test]
    fn a_long_branch_stays() {
        let (mut b, w, h) = from_rows(&[
            ".....#..........",
            ".....#..........",
            ".....#..........",
            ".....#..........",
            "################",
        ]);
        assert_eq!(prune(&mut b, w, h, 3.0), 0);
        assert!(shape(&b, w, &pts(&b)).overlapping());
    }

    #[test]
    fn a_ring_is_a_closed_loop() {
        let (mut b, w, h) = from_rows(&[
            "..####..", //
            ".#....#.", //
            ".#....#.", //
            "..####..",
        ]);
        thin_padded(&mut b, w, h);
        prune(&mut b, w, h, 3.0);
        let s = shape(&b, w, &pts(&b));
        assert!(s.closed_loop && s.overlapping(), "{s:?}");
    }

    #[test]
    fn a_plain_line_is_single() {
        let (b, w, _) = from_rows(&["..........", "#########."]);
        let s = shape(&b, w, &pts(&b));
        assert!(!s.overlapping());
        assert_eq!(s.ends.len(), 2);
    }
}
