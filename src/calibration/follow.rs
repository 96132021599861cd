//! Following the fibres of a scene from one stage position to the next
//! during a calibration, without knowing the map yet (that is what is being
//! measured) and without trusting the tracker across moves of a millimetre.
//!
//! A move of the stage shifts every fibre by the same pixels, so the shift
//! is the one on which most fibres agree: every pairing of a known fibre
//! with a fibre of about the same length now proposes a shift, and the
//! proposal under which most fibres find a partner within `match_px` wins
//! (with its mean refined over them). A scene with only one such consensus
//! is followed; two proposals that explain as many fibres are refused as
//! ambiguous. Every fibre is kept in the coordinates of the first position
//! (a [`Catalogue`]), so one that appears only later is followed from then on.

use super::settle::{similar_length, FibreSeen};
use crate::geom::dist;

/// The fibres met so far, where they would be seen at the first position.
#[derive(Debug, Clone, Default)]
pub struct Catalogue {
    /// Each fibre's point (px, as at the first position) and length.
    fibres: Vec<FibreSeen>,
}

/// How a position's fibres were followed.
#[derive(Debug, Clone, PartialEq)]
pub struct Followed {
    /// The scene's shift from the first position (px).
    pub shift_px: [f64; 2],
    /// For each fibre seen, its number in the catalogue.
    pub fibre: Vec<usize>,
    /// How many of them were known already.
    pub matched: usize,
}

/// Why a position's fibres cannot be followed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum FollowError {
    /// No fibre is known again.
    #[error("none of the {seen} fibres seen here is one seen before (within {match_px} px of a common shift)")]
    Lost {
        /// Fibres seen at this position.
        seen: usize,
        /// The matching distance.
        match_px: f64,
    },
    /// Two different shifts explain as many fibres.
    #[error(
        "the scene's move is ambiguous: shifts of ({:.1}, {:.1}) px and ({:.1}, {:.1}) px \
         each explain {count} fibre(s); use a scene with more, unlike fibres",
        .first[0], .first[1], .second[0], .second[1]
    )]
    Ambiguous {
        /// One shift.
        first: [f64; 2],
        /// Another.
        second: [f64; 2],
        /// Fibres each explains.
        count: usize,
    },
}

/// A one-to-one pairing under a shift: (catalogue, seen) pairs and the sum
/// of their distances.
fn pair_under(
    known: &[FibreSeen],
    seen: &[FibreSeen],
    shift: [f64; 2],
    match_px: f64,
) -> (Vec<(usize, usize)>, f64) {
    let mut candidates: Vec<(f64, usize, usize)> = Vec::new();
    for (i, k) in known.iter().enumerate() {
        let at = [k.px[0] + shift[0], k.px[1] + shift[1]];
        for (j, s) in seen.iter().enumerate() {
            let d = dist(at, s.px);
            if d <= match_px && similar_length(k.length_px, s.length_px) {
                candidates.push((d, i, j));
            }
        }
    }
    candidates.sort_by(|a, b| a.0.total_cmp(&b.0));
    let (mut used_k, mut used_s) = (vec![false; known.len()], vec![false; seen.len()]);
    let mut pairs = Vec::new();
    let mut sum = 0.0;
    for (d, i, j) in candidates {
        if !used_k[i] && !used_s[j] {
            used_k[i] = true;
            used_s[j] = true;
            pairs.push((i, j));
            sum += d;
        }
    }
    (pairs, sum)
}

/// The mean shift of a pairing.
fn mean_shift(known: &[FibreSeen], seen: &[FibreSeen], pairs: &[(usize, usize)]) -> [f64; 2] {
    let n = pairs.len().max(1) as f64;
    pairs.iter().fold([0.0, 0.0], |m, &(i, j)| {
        [
            m[0] + (seen[j].px[0] - known[i].px[0]) / n,
            m[1] + (seen[j].px[1] - known[i].px[1]) / n,
        ]
    })
}

impl Catalogue {
    /// No fibre known yet.
    pub fn new() -> Self {
        Self::default()
    }

    /// Fibres known.
    pub fn len(&self) -> usize {
        self.fibres.len()
    }

    /// Whether no fibre is known.
    pub fn is_empty(&self) -> bool {
        self.fibres.is_empty()
    }

    /// Follows the fibres `seen` at a new position: finds the scene's shift,
    /// numbers the fibres known again, and adds the others. The first
    /// position's fibres are all new, at shift 0.
    pub fn follow(&mut self, seen: &[FibreSeen], match_px: f64) -> Result<Followed, FollowError> {
        if self.fibres.is_empty() {
            self.fibres = seen.to_vec();
            return Ok(Followed {
                shift_px: [0.0, 0.0],
                fibre: (0..seen.len()).collect(),
                matched: 0,
            });
        }
        let known = &self.fibres;
        // Every proposal, scored by the fibres it pairs (then by closeness).
        let mut scored: Vec<([f64; 2], usize, f64)> = Vec::new();
        for k in known {
            for s in seen {
                if similar_length(k.length_px, s.length_px) {
                    let shift = [s.px[0] - k.px[0], s.px[1] - k.px[1]];
                    let (pairs, sum) = pair_under(known, seen, shift, match_px);
                    scored.push((shift, pairs.len(), sum));
                }
            }
        }
        scored.sort_by(|a, b| b.1.cmp(&a.1).then(a.2.total_cmp(&b.2)));
        let Some(&(best, count, _)) = scored.first() else {
            return Err(FollowError::Lost {
                seen: seen.len(),
                match_px,
            });
        };
        if let Some(other) = scored
            .iter()
            .find(|(s, _, _)| dist(*s, best) > 2.0 * match_px)
            .filter(|(_, c, _)| *c == count)
        {
            return Err(FollowError::Ambiguous {
                first: best,
                second: other.0,
                count,
            });
        }
        // Refined over the fibres it explains, and paired again under it.
        let (pairs, _) = pair_under(known, seen, best, match_px);
        let refined = mean_shift(known, seen, &pairs);
        let (pairs, _) = pair_under(known, seen, refined, match_px);
        let shift_px = mean_shift(known, seen, &pairs);
        let mut fibre = vec![usize::MAX; seen.len()];
        for &(i, j) in &pairs {
            fibre[j] = i;
        }
        for (j, s) in seen.iter().enumerate() {
            if fibre[j] == usize::MAX {
                fibre[j] = self.fibres.len();
                self.fibres.push(FibreSeen {
                    px: [s.px[0] - shift_px[0], s.px[1] - shift_px[1]],
                    ..s.clone()
                });
            }
        }
        Ok(Followed {
            shift_px,
            fibre,
            matched: pairs.len(),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn seen(x: f64, y: f64, len: f64) -> FibreSeen {
        FibreSeen {
            px: [x, y],
            length_px: len,
            axis: None,
            track_id: None,
        }
    }

    fn scene(shift: [f64; 2], drop: &[usize]) -> Vec<FibreSeen> {
        [
            (100.0, 100.0, 80.0),
            (300.0, 120.0, 150.0),
            (180.0, 400.0, 95.0),
            (500.0, 260.0, 60.0),
            (420.0, 90.0, 200.0),
        ]
        .iter()
        .enumerate()
        .filter(|(i, _)| !drop.contains(i))
        .map(|(_, &(x, y, l))| seen(x + shift[0], y + shift[1], l))
        .collect()
    }

    #[test]
    fn a_shifted_scene_is_followed_fibre_by_fibre() {
        let mut c = Catalogue::new();
        let first = c.follow(&scene([0.0, 0.0], &[]), 5.0).unwrap();
        assert_eq!(first.fibre, [0, 1, 2, 3, 4]);
        // Moved 136 px right and 40 up, fibre 1 gone out of the image,
        // reported in another order, with half a pixel of noise.
        let mut moved = scene([136.0, -40.0], &[1]);
        moved.reverse();
        moved[0].px[0] += 0.5;
        let f = c.follow(&moved, 5.0).unwrap();
        assert_eq!(f.fibre, [4, 3, 2, 0]);
        assert_eq!(f.matched, 4);
        assert!((f.shift_px[0] - 136.125).abs() < 1e-9 && (f.shift_px[1] + 40.0).abs() < 1e-9);
        // A fibre met only now is added in the first position's coordinates,
        // and known again at the next position.
        let mut more = scene([136.0, -40.0], &[]);
        more.push(seen(700.0, 700.0, 300.0));
        let f = c.follow(&more, 5.0).unwrap();
        assert_eq!(f.fibre[5], 5);
        assert_eq!(c.len(), 6);
        let mut back = scene([-20.0, 10.0], &[]);
        back.push(seen(700.0 - 156.0, 750.0, 300.0));
        let f = c.follow(&back, 5.0).unwrap();
        assert_eq!(f.fibre, [0, 1, 2, 3, 4, 5]);
        assert_eq!(f.matched, 6);
    }

    #[test]
    fn a_scene_that_cannot_be_followed_is_refused() {
        let mut c = Catalogue::new();
        c.follow(&scene([0.0, 0.0], &[]), 5.0).unwrap();
        // Only fibres unlike any seen before.
        let e = c.follow(&[seen(10.0, 10.0, 900.0)], 5.0).unwrap_err();
        assert!(matches!(e, FollowError::Lost { seen: 1, .. }), "{e}");
        // Two alike fibres known, one seen: which one moved there?
        let mut c = Catalogue::new();
        c.follow(&[seen(0.0, 0.0, 100.0), seen(500.0, 0.0, 100.0)], 5.0)
            .unwrap();
        let e = c.follow(&[seen(250.0, 0.0, 100.0)], 5.0).unwrap_err();
        assert!(matches!(e, FollowError::Ambiguous { count: 1, .. }), "{e}");
        assert!(e.to_string().contains("ambiguous"), "{e}");
    }
}
