//! A simulated grasp attempt being played on the drifting scene (asked for
//! through [`super::grasp`]): the fibre nearest the asked point is the target;
//! two dark jaws come in from the nearer side edge and close over it and
//! its neighbours for
//! the play's frames; half way through the target is lifted, left, pushed
//! or turned and its neighbours nudged.

use super::grasp::{GraspAction, GraspPlay};
use crate::synth::{FibreKind, FibreShape};

/// Extra reach of the jaws beyond the target's box (px), above, below and
/// past its far end.
const JAW_MARGIN_PX: f64 = 30.0;

/// A play in progress.
#[derive(Debug, Clone)]
pub(crate) struct Playing {
    /// What was asked.
    play: GraspPlay,
    /// Frames drawn of it so far.
    frame: u32,
    /// Index of the target in the layout's fibres (the scene's churn waits
    /// while a play runs, so indices hold).
    target: usize,
    /// Whether the action was done.
    acted: bool,
    /// The two jaws, `[x0, y0, x1, y1]` in image px (half-open).
    pub(crate) jaws: [[f64; 4]; 2],
}

/// Mean of a fibre's vertices.
fn middle(f: &FibreShape) -> [f64; 2] {
    let n = f.points.len().max(1) as f64;
    let s = f
        .points
        .iter()
        .fold([0.0, 0.0], |a, p| [a[0] + p[0], a[1] + p[1]]);
    [s[0] / n, s[1] / n]
}

/// Direction of a fibre's principal axis (radians).
fn axis(f: &FibreShape) -> f64 {
    let c = middle(f);
    let (mut xx, mut yy, mut xy) = (0.0, 0.0, 0.0);
    for p in &f.points {
        let (dx, dy) = (p[0] - c[0], p[1] - c[1]);
        xx += dx * dx;
        yy += dy * dy;
        xy += dx * dy;
    }
    0.5 * (2.0 * xy).atan2(xx - yy)
}

/// Closest approach of two fibres' vertices (px).
fn gap(a: &FibreShape, b: &FibreShape) -> f64 {
    let mut best = f64::INFINITY;
    for p in a.points.iter().step_by(2) {
        for q in b.points.iter().step_by(2) {
            best = best.min((p[0] - q[0]).hypot(p[1] - q[1]));
        }
    }
    best
}

impl Playing {
    /// Starts `play` on `fibres` seen with `offset` (image = layout + offset)
    /// in a frame `width` px wide at `um_per_px`; `None` when there is no
    /// fibre to play on.
    pub(crate) fn start(
        play: GraspPlay,
        fibres: &[FibreShape],
        offset: [f64; 2],
        width: f64,
        um_per_px: f64,
    ) -> Option<Playing> {
        let at = [play.at_px[0] - offset[0], play.at_px[1] - offset[1]];
        let target = (0..fibres.len())
            .filter(|&i| fibres[i].kind != FibreKind::Fine)
            .min_by(|&a, &b| {
                let d = |i: usize| {
                    let m = middle(&fibres[i]);
                    (m[0] - at[0]).hypot(m[1] - at[1])
                };
                d(a).total_cmp(&d(b))
            })?;
        let f = &fibres[target];
        // The jaws cover the target and its neighbours (within `neighbour_um`
        // of it at `um_per_px`).
        let reach = play.neighbour_um / um_per_px;
        let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
        for g in fibres
            .iter()
            .filter(|g| std::ptr::eq(*g, f) || (g.kind != FibreKind::Fine && gap(g, f) <= reach))
        {
            for p in &g.points {
                for k in 0..2 {
                    lo[k] = lo[k].min(p[k] + offset[k]);
                    hi[k] = hi[k].max(p[k] + offset[k]);
                }
            }
        }
        let c = middle(f);
        let cy = c[1] + offset[1];
        // The jaws close on the target's middle.
        let (x0, x1) = if c[0] + offset[0] < width / 2.0 {
            (0.0, hi[0] + JAW_MARGIN_PX)
        } else {
            (lo[0] - JAW_MARGIN_PX, width)
        };
        let jaws = [
            [x0, lo[1] - JAW_MARGIN_PX, x1, cy],
            [x0, cy, x1, hi[1] + JAW_MARGIN_PX],
        ];
        tracing::info!(
            action = ?play.action,
            at_px = ?play.at_px,
            frames = play.jaw_frames,
            "simulated camera: a grasp plays"
        );
        Some(Playing {
            play,
            frame: 0,
            target,
            acted: false,
            jaws,
        })
    }

    /// Advances one frame: does the action half way through. `false` once
    /// the play is over (this frame is drawn without jaws).
    pub(crate) fn step(&mut self, fibres: &mut Vec<FibreShape>, um_per_px: f64) -> bool {
        if self.frame >= self.play.jaw_frames {
            return false;
        }
        if !self.acted && self.frame >= self.play.jaw_frames / 2 {
            self.act(fibres, um_per_px);
            self.acted = true;
        }
        self.frame += 1;
        true
    }

    fn act(&self, fibres: &mut Vec<FibreShape>, um_per_px: f64) {
        let t = self.target;
        if t >= fibres.len() {
            return;
        }
        let c = middle(&fibres[t]);
        if self.play.nudge_um > 0.0 {
            let reach = self.play.neighbour_um / um_per_px;
            let step = self.play.nudge_um / um_per_px;
            for i in 0..fibres.len() {
                if i == t
                    || fibres[i].kind == FibreKind::Fine
                    || gap(&fibres[i], &fibres[t]) > reach
                {
                    continue;
                }
                let m = middle(&fibres[i]);
                let (dx, dy) = (m[0] - c[0], m[1] - c[1]);
                let n = dx.hypot(dy).max(1e-9);
                fibres[i] = fibres[i].transformed(step * dx / n, step * dy / n, 0.0, m);
            }
        }
        let p = &self.play;
        match p.action {
            GraspAction::Lift => {
                fibres.remove(t);
            }
            GraspAction::Leave => {}
            GraspAction::Push => {
                let across = axis(&fibres[t]) + std::f64::consts::FRAC_PI_2;
                let d = p.push_um / um_per_px;
                fibres[t] = fibres[t].transformed(d * across.cos(), d * across.sin(), 0.0, c);
            }
            GraspAction::Turn => {
                fibres[t] = fibres[t].transformed(0.0, 0.0, p.turn_deg, c);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn fibres() -> Vec<FibreShape> {
        let line = |y: f64, x0: f64| {
            FibreShape::along(FibreKind::Straight, &[[x0, y], [x0 + 200.0, y]], 4.0, 80.0)
        };
        vec![line(100.0, 300.0), line(140.0, 300.0), line(400.0, 100.0)]
    }

    fn play(action: GraspAction) -> GraspPlay {
        GraspPlay {
            at_px: [405.0, 105.0],
            action,
            push_um: 220.0,
            turn_deg: 20.0,
            nudge_um: 110.0,
            neighbour_um: 1000.0,
            jaw_frames: 4,
        }
    }

    #[test]
    fn the_jaws_cover_the_target_and_it_is_acted_on_half_way() {
        let mut f = fibres();
        let mut p = Playing::start(play(GraspAction::Push), &f, [5.0, 5.0], 640.0, 11.0).unwrap();
        assert_eq!(p.target, 0);
        // From the right edge (the target's middle is right of centre).
        assert_eq!(p.jaws[0][2], 640.0);
        assert!(p.jaws[0][1] < 105.0 && p.jaws[0][0] < 305.0);
        // Down past the neighbour (40 px below), not to the far fibre.
        assert!(p.jaws[1][3] > 145.0 && p.jaws[1][3] < 300.0, "{:?}", p.jaws);
        let before = middle(&f[0]);
        let neighbour = middle(&f[1]);
        assert!(p.step(&mut f, 11.0) && p.step(&mut f, 11.0));
        assert_eq!(middle(&f[0]), before, "not yet");
        assert!(p.step(&mut f, 11.0));
        // Pushed 20 px across its axis; the neighbour 10 px away from it.
        let now = middle(&f[0]);
        assert!(
            (now[0] - before[0]).abs() < 0.1 && ((now[1] - before[1]).abs() - 20.0).abs() < 0.1
        );
        assert!((middle(&f[1])[1] - neighbour[1] - 10.0).abs() < 0.1);
        assert!(
            (middle(&f[2])[1] - 400.0).abs() < 0.1,
            "far off: left alone"
        );
        assert!(p.step(&mut f, 11.0));
        assert!(!p.step(&mut f, 11.0));
    }

    #[test]
    fn lift_removes_and_turn_turns() {
        let mut f = fibres();
        let mut p = Playing::start(play(GraspAction::Lift), &f, [5.0, 5.0], 640.0, 11.0).unwrap();
        while p.step(&mut f, 11.0) {}
        assert_eq!(f.len(), 2);
        let mut f = fibres();
        let mut p = Playing::start(play(GraspAction::Turn), &f, [5.0, 5.0], 640.0, 11.0).unwrap();
        while p.step(&mut f, 11.0) {}
        assert!(
            (axis(&f[0]).to_degrees() - 20.0).abs() < 0.5,
            "{}",
            axis(&f[0]).to_degrees()
        );
    }
}
