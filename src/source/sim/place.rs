//! The simulated placement: the simulated camera lifts a fibre A and lays
//! it down elsewhere — across another fibre B, as a pair's plan asks
//! (`pairs`) — with the small errors of a real put-down, so that the
//! plan → place → check loop (`pair_check`) runs in the demo and in tests.
//!
//! A neutral cell like the simulated [`stage`](super::stage) and
//! [`grasp`](super::grasp): the server puts a [`PlacePlay`] in, the camera
//! takes it out when it draws its next frame, and from that frame on A lies
//! where the play put it. The motion itself ([`PlacePlay::motion`]) is a
//! pure function, shared with the benches that move a synthetic layout.

use std::sync::{Arc, Mutex};

use serde::{Deserialize, Serialize};

use crate::synth::{FibreKind, FibreShape};
use crate::track::Rigid;

/// One simulated put-down: A's grasp points `from_px` (where they are now)
/// go to `to_px`, then A is turned by `turn_deg` about the middle of
/// `to_px` and shifted by `shift_px` (the put-down's errors). Optionally
/// the fibre nearest `push_at_px` (B) is pushed by `push_px` at the same
/// time (a disturbed base).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
pub struct PlacePlay {
    /// A's two grasp points where they are now (px).
    pub from_px: [[f64; 2]; 2],
    /// Where they are put down (px).
    pub to_px: [[f64; 2]; 2],
    /// Error: A turned this much more (degrees, from +x towards +y).
    #[serde(default)]
    pub turn_deg: f64,
    /// Error: A shifted by this much more (px).
    #[serde(default)]
    pub shift_px: [f64; 2],
    /// A fibre pushed at the same time: the one nearest this point (px).
    #[serde(default)]
    pub push_at_px: Option<[f64; 2]>,
    /// ... by this much (px).
    #[serde(default)]
    pub push_px: [f64; 2],
}

impl PlacePlay {
    /// Checks the values, naming the first bad one.
    pub fn validate(&self) -> Result<(), String> {
        let finite = |v: &[f64]| v.iter().all(|x| x.is_finite() && x.abs() <= 1.0e6);
        if !finite(self.from_px.as_flattened()) {
            return Err("`from_px` must be two finite points".into());
        }
        if !finite(self.to_px.as_flattened()) {
            return Err("`to_px` must be two finite points".into());
        }
        if crate::geom::dist(self.from_px[0], self.from_px[1]) < 1.0 {
            return Err("`from_px`: the two grasp points must be apart".into());
        }
        if !finite(&[self.turn_deg]) || self.turn_deg.abs() > 180.0 {
            return Err(format!(
                "`turn_deg` must be within -180..=180, got {}",
                self.turn_deg
            ));
        }
        if !finite(&self.shift_px) || !finite(&self.push_px) {
            return Err("`shift_px` and `push_px` must be finite".into());
        }
        if self.push_at_px.is_some_and(|p| !finite(&p)) {
            return Err("`push_at_px` must be a finite point".into());
        }
        Ok(())
    }

    /// The motion (image px) that takes A from where it lies to where the
    /// play puts it: `from_px`'s direction turned onto `to_px`'s, their
    /// middles matched, then the errors.
    ///
    /// ```
    /// use fibregrasp::source::sim::place::PlacePlay;
    /// let p = PlacePlay { from_px: [[0.0, 0.0], [10.0, 0.0]], to_px: [[50.0, 40.0], [50.0, 50.0]],
    ///     turn_deg: 0.0, shift_px: [1.0, 0.0], push_at_px: None, push_px: [0.0, 0.0] };
    /// let m = p.motion();
    /// let q = m.apply([10.0, 0.0]);
    /// assert!((q[0] - 51.0).abs() < 1e-9 && (q[1] - 50.0).abs() < 1e-9);
    /// ```
    pub fn motion(&self) -> Rigid {
        let dir = |p: [[f64; 2]; 2]| (p[1][1] - p[0][1]).atan2(p[1][0] - p[0][0]);
        let mid = |p: [[f64; 2]; 2]| [(p[0][0] + p[1][0]) / 2.0, (p[0][1] + p[1][1]) / 2.0];
        let phi = dir(self.to_px) - dir(self.from_px) + self.turn_deg.to_radians();
        let (m0, m1) = (mid(self.from_px), mid(self.to_px));
        let r = Rigid {
            angle_rad: phi,
            translation: [0.0, 0.0],
        };
        let rm = r.apply(m0);
        Rigid {
            angle_rad: phi,
            translation: [
                m1[0] - rm[0] + self.shift_px[0],
                m1[1] - rm[1] + self.shift_px[1],
            ],
        }
    }

    /// Plays it on `fibres`, laid out so that image = layout + `offset`:
    /// the fibre nearest the middle of `from_px` is moved (and the one
    /// nearest `push_at_px` pushed). Which fibre was moved, `None` when
    /// there is none.
    pub fn play(&self, fibres: &mut [FibreShape], offset: [f64; 2]) -> Option<usize> {
        let mid = [
            (self.from_px[0][0] + self.from_px[1][0]) / 2.0 - offset[0],
            (self.from_px[0][1] + self.from_px[1][1]) / 2.0 - offset[1],
        ];
        let a = nearest(fibres, mid, None)?;
        let pushed = self
            .push_at_px
            .and_then(|p| nearest(fibres, [p[0] - offset[0], p[1] - offset[1]], Some(a)));
        fibres[a] = moved(&fibres[a], &self.motion(), offset);
        if let Some(b) = pushed {
            let push = Rigid {
                angle_rad: 0.0,
                translation: self.push_px,
            };
            fibres[b] = moved(&fibres[b], &push, offset);
        }
        Some(a)
    }
}

/// The fibre (not a fine) with a vertex nearest to `p`, `but` aside.
fn nearest(fibres: &[FibreShape], p: [f64; 2], but: Option<usize>) -> Option<usize> {
    (0..fibres.len())
        .filter(|&i| fibres[i].kind != FibreKind::Fine && Some(i) != but)
        .min_by(|&x, &y| {
            let d = |i: usize| {
                fibres[i]
                    .points
                    .iter()
                    .map(|q| crate::geom::dist2(*q, p))
                    .fold(f64::INFINITY, f64::min)
            };
            d(x).total_cmp(&d(y))
        })
}

/// `f` moved by the image motion `m`, its points in layout coordinates
/// (image = layout + `offset`).
pub fn moved(f: &FibreShape, m: &Rigid, offset: [f64; 2]) -> FibreShape {
    // m(p + o) − o = R·p + (R·o + t − o).
    let ro = Rigid {
        angle_rad: m.angle_rad,
        translation: [0.0, 0.0],
    }
    .apply(offset);
    let dx = ro[0] + m.translation[0] - offset[0];
    let dy = ro[1] + m.translation[1] - offset[1];
    f.transformed(dx, dy, m.angle_rad.to_degrees(), [0.0, 0.0])
}

/// When a put-down is seen.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, schemars::JsonSchema)]
pub struct Placed {
    /// The first frame in which A lies where it was put.
    pub shown_from_seq: u64,
}

#[derive(Debug, Default)]
struct Cell {
    /// The play asked for, not yet taken by the camera.
    pending: Option<PlacePlay>,
    /// The number of the next frame the camera draws.
    next_seq: u64,
    /// Plays so far.
    played: u64,
}

/// The shared cell; clones share it.
#[derive(Debug, Clone, Default)]
pub struct SimPlace(Arc<Mutex<Cell>>);

impl SimPlace {
    /// A cell with nothing to play.
    pub fn new() -> Self {
        Self::default()
    }

    fn cell(&self) -> std::sync::MutexGuard<'_, Cell> {
        self.0.lock().unwrap_or_else(|p| p.into_inner())
    }

    /// Asks for `play` in the next frame the camera draws; refused while
    /// another is waiting.
    ///
    /// ```
    /// use fibregrasp::source::sim::place::{PlacePlay, SimPlace};
    /// let cell = SimPlace::new();
    /// let p = PlacePlay { from_px: [[0.0, 0.0], [10.0, 0.0]], to_px: [[5.0, 5.0], [5.0, 15.0]],
    ///     turn_deg: 0.0, shift_px: [0.0, 0.0], push_at_px: None, push_px: [0.0, 0.0] };
    /// assert_eq!(cell.request(p).unwrap().shown_from_seq, 0);
    /// assert!(cell.request(p).is_err());
    /// assert_eq!(cell.take(0), Some(p));
    /// ```
    pub fn request(&self, play: PlacePlay) -> Result<Placed, String> {
        play.validate()?;
        let mut c = self.cell();
        if c.pending.is_some() {
            return Err("a simulated put-down is still waiting for its frame".into());
        }
        c.pending = Some(play);
        Ok(Placed {
            shown_from_seq: c.next_seq,
        })
    }

    /// The play to show from frame `seq`, which the camera is about to draw.
    pub fn take(&self, seq: u64) -> Option<PlacePlay> {
        let mut c = self.cell();
        c.next_seq = c.next_seq.max(seq + 1);
        let p = c.pending.take();
        c.played += p.is_some() as u64;
        p
    }

    /// Plays so far.
    pub fn played(&self) -> u64 {
        self.cell().played
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_fibre_nearest_the_grasp_moves_to_the_place_and_the_other_stays() {
        let line =
            |a: [f64; 2], b: [f64; 2]| FibreShape::along(FibreKind::Straight, &[a, b], 4.0, 80.0);
        let mut f = vec![
            line([100.0, 100.0], [300.0, 100.0]),
            line([100.0, 300.0], [300.0, 300.0]),
        ];
        let offset = [5.0, -3.0];
        // A's grasp points, as seen in the image, go across B at 90°.
        let play = PlacePlay {
            from_px: [[155.0, 97.0], [255.0, 97.0]],
            to_px: [[205.0, 247.0], [205.0, 347.0]],
            turn_deg: 0.0,
            shift_px: [0.0, 0.0],
            push_at_px: None,
            push_px: [0.0, 0.0],
        };
        assert_eq!(play.play(&mut f, offset), Some(0));
        let seen = |p: [f64; 2]| [p[0] + offset[0], p[1] + offset[1]];
        let (a0, a1) = (seen(f[0].points[0]), seen(*f[0].points.last().unwrap()));
        assert!(
            (a0[0] - 205.0).abs() < 0.1 && (a0[1] - 197.0).abs() < 0.1,
            "{a0:?}"
        );
        assert!(
            (a1[0] - 205.0).abs() < 0.1 && (a1[1] - 397.0).abs() < 0.1,
            "{a1:?}"
        );
        assert_eq!(f[1].points[0], [100.0, 300.0]);
    }
}
