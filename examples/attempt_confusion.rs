//! How well the service judges grasp attempts: hundreds of attempts of
//! mixed kinds played on the library's synthetic sequences
//! (`fibregrasp::attempt::sequence`, with measurement noise, drift and the
//! grippers hiding a band of the scene), judged by the service's own
//! attempt book (`attempt_book`, under `hub::Tracking`, as `attempt_begin` / `attempt_end` reach
//! it, without TCP), and the confusion of the true against the reported
//! outcome printed.
//!
//! `cargo run --release --example attempt_confusion [--attempts N] [--seed S]`
//!
//! The truth of a push or a turn is `moved` beyond the tolerance
//! (`[attempts] tolerance_um`, `tolerance_deg`), `not_lifted` within it. The
//! second table keeps only the attempts whose push or turn is beyond twice
//! the tolerance (or none at all): there every cell off the diagonal must be
//! 0, and the example exits 1 if one is not.

use std::collections::BTreeMap;

use fibregrasp::attempt::sequence::{AttemptScene, UM_PER_PX};
use fibregrasp::attempt::{AttemptParams, Finished, Outcome};
use fibregrasp::attempt_book::Which;
use fibregrasp::calibration::Calibration;
use fibregrasp::hub::Tracking;
use fibregrasp::track::{Rigid, TrackingParams};
use rand::Rng;

/// What the grippers do in one attempt, and its true outcome.
#[derive(Debug, Clone, Copy)]
enum Kind {
    Lift,
    Leave,
    Push(f64),
    Turn(f64),
}

fn truth(kind: Kind, p: &AttemptParams) -> Outcome {
    match kind {
        Kind::Lift => Outcome::Lifted,
        Kind::Leave => Outcome::NotLifted,
        Kind::Push(um) if um > p.tolerance_um => Outcome::Moved,
        Kind::Turn(deg) if deg > p.tolerance_deg => Outcome::Moved,
        _ => Outcome::NotLifted,
    }
}

/// Beyond twice the tolerance, or no move at all.
fn clear(kind: Kind, p: &AttemptParams) -> bool {
    match kind {
        Kind::Push(um) => um > 2.0 * p.tolerance_um || um == 0.0,
        Kind::Turn(deg) => deg > 2.0 * p.tolerance_deg || deg == 0.0,
        _ => true,
    }
}

/// Plays one attempt; the finished attempt as reported.
fn play(seed: u64, kind: Kind, nudge: bool, params: &AttemptParams) -> Finished {
    let tracking = Tracking::with_attempts(
        TrackingParams::default(),
        Calibration::default(),
        params.clone(),
        None,
    )
    .expect("valid parameters");
    let mut scene = AttemptScene::new(seed, 30, 0.7);
    let mut seq = 0u64;
    // The scene drifts slowly, and now and then the table turns a little.
    let centre = [1226.0, 1028.0];
    let step = |scene: &mut AttemptScene, seq: &mut u64| {
        let r = scene.rng();
        let turn: f64 = if r.gen_bool(0.05) {
            r.gen_range(-8.0..8.0)
        } else {
            0.0
        };
        let m = Rigid::about(
            turn.to_radians(),
            centre,
            [r.gen_range(-0.4..0.4), r.gen_range(-0.4..0.4)],
        );
        for f in &mut scene.fibres {
            f.moved(&m);
        }
        let (mut result, truth) = scene.frame();
        tracking.apply(*seq, &mut result);
        *seq += 1;
        (result, truth)
    };
    let mut last = None;
    for _ in 0..4 {
        last = Some(step(&mut scene, &mut seq));
    }
    let (result, truth) = last.expect("frames");
    let k = scene.rng().gen_range(0..result.objects.len());
    let (target, track) = (truth[k], result.objects[k].track_id.expect("tracked"));
    tracking.attempt_begin(track).expect("the target is seen");

    // The jaws hide the target and everything within 1 mm of it.
    let reach = 1000.0 / UM_PER_PX;
    let near: Vec<usize> = (0..scene.fibres.len())
        .filter(|&i| i == target || scene.fibres[i].gap(&scene.fibres[target]) < reach)
        .collect();
    let jaw_frames = scene.rng().gen_range(6..=24);
    for i in &near {
        scene.hidden[*i] = true;
    }
    let mut target = Some(target);
    for f in 0..jaw_frames {
        if f == jaw_frames / 2 {
            let t = target.expect("acted once");
            let c = scene.fibres[t].middle();
            if nudge {
                for &i in near.iter().filter(|&&i| i != t) {
                    let m = scene.fibres[i].middle();
                    let (dx, dy) = (m[0] - c[0], m[1] - c[1]);
                    let d = 150.0 / UM_PER_PX / dx.hypot(dy).max(1e-9);
                    scene.fibres[i].moved(&Rigid::about(0.0, m, [dx * d, dy * d]));
                }
            }
            match kind {
                Kind::Lift => {
                    scene.remove(t);
                    target = None;
                }
                Kind::Leave => {}
                Kind::Push(um) => {
                    let a: f64 = scene.rng().gen_range(0.0..std::f64::consts::TAU);
                    let d = um / UM_PER_PX;
                    scene.fibres[t].moved(&Rigid::about(0.0, c, [d * a.cos(), d * a.sin()]));
                }
                Kind::Turn(deg) => {
                    let sign = if scene.rng().gen_bool(0.5) { 1.0 } else { -1.0 };
                    scene.fibres[t].moved(&Rigid::about((sign * deg).to_radians(), c, [0.0, 0.0]));
                }
            }
        }
        step(&mut scene, &mut seq);
    }
    for h in &mut scene.hidden {
        *h = false;
    }
    let mut verdict = tracking.attempt_end(Which::Track(track)).expect("open");
    for _ in 0..params.settle_frames {
        step(&mut scene, &mut seq);
    }
    verdict
        .try_recv()
        .expect("judged after the settle frames")
        .finished
}

fn print(title: &str, cells: &BTreeMap<(Outcome, Outcome), u64>) -> u64 {
    let shown = [Outcome::Lifted, Outcome::NotLifted, Outcome::Moved];
    println!("\n{title}\n");
    print!("| true \\ reported |");
    for r in shown {
        print!(" {} |", r.as_str());
    }
    println!("\n|---|---|---|---|");
    let mut off = 0;
    for t in shown {
        print!("| {} |", t.as_str());
        for r in shown {
            let n = cells.get(&(t, r)).copied().unwrap_or(0);
            if t != r {
                off += n;
            }
            print!(" {n} |");
        }
        println!();
    }
    off
}

/// `--attempts N` (400) and `--seed S` (1), or the same as two plain
/// numbers in that order.
fn arguments(mut args: impl Iterator<Item = String>) -> Result<(u64, u64), String> {
    let (mut n, mut seed) = (400u64, 1u64);
    let mut plain = 0;
    while let Some(a) = args.next() {
        let (name, value) = match a.as_str() {
            "--attempts" | "--seed" => {
                let v = args.next().ok_or_else(|| format!("{a} needs a number"))?;
                (a.clone(), v)
            }
            _ if !a.starts_with('-') && plain < 2 => {
                plain += 1;
                let name = if plain == 1 { "--attempts" } else { "--seed" };
                (name.to_string(), a.clone())
            }
            _ => return Err(format!("unknown argument `{a}`")),
        };
        let v: u64 = value
            .parse()
            .map_err(|_| format!("{name}: `{value}` is not a whole number"))?;
        if name == "--attempts" {
            n = v;
        } else {
            seed = v;
        }
    }
    Ok((n, seed))
}

fn main() {
    let (n, seed) = match arguments(std::env::args().skip(1)) {
        Ok(a) => a,
        Err(m) => {
            eprintln!("attempt_confusion: {m}\nusage: attempt_confusion [--attempts N] [--seed S]");
            std::process::exit(2);
        }
    };
    let params = AttemptParams::default();
    let mut all = BTreeMap::new();
    let mut clear_cells = BTreeMap::new();
    // The largest offset measured on a fibre left where it lay: the margin
    // the noise leaves below the tolerance.
    let (mut left_um, mut left_deg) = (0.0f64, 0.0f64);
    let mut rng = <rand_chacha::ChaCha8Rng as rand::SeedableRng>::seed_from_u64(seed);
    for i in 0..n {
        let kind = match rng.gen_range(0..4) {
            0 => Kind::Lift,
            1 => Kind::Leave,
            2 => Kind::Push(rng.gen_range(0.0..400.0)),
            _ => Kind::Turn(rng.gen_range(0.0..40.0)),
        };
        let nudge = rng.gen_bool(0.3);
        let finished = play(
            seed.wrapping_mul(1000).wrapping_add(i),
            kind,
            nudge,
            &params,
        );
        let (t, reported) = (truth(kind, &params), finished.outcome);
        if t != reported && clear(kind, &params) {
            let f = finished.found.as_ref();
            eprintln!(
                "attempt {i}: {kind:?}{} reported {} (found {:?} µm, {:?}°)",
                if nudge { " nudging" } else { "" },
                reported.as_str(),
                f.map(|f| f.displacement_um),
                f.map(|f| f.turn_deg)
            );
        }
        if let (Kind::Leave, Some(f)) = (kind, &finished.found) {
            left_um = left_um.max(f.displacement_um);
            left_deg = left_deg.max(f.turn_deg);
        }
        *all.entry((t, reported)).or_insert(0u64) += 1;
        if clear(kind, &params) {
            *clear_cells.entry((t, reported)).or_insert(0u64) += 1;
        }
    }
    println!(
        "{n} attempts (seed {seed}; tolerance {} µm, {}°; noise up to 0.7 px and 0.2° per frame; \
         a third nudging their neighbours 150 µm)",
        params.tolerance_um, params.tolerance_deg
    );
    print("All attempts:", &all);
    let off = print(
        "Pushes and turns beyond twice the tolerance (or none), lifts and misses:",
        &clear_cells,
    );
    println!(
        "\nFibres left where they lay measured at most {left_um:.0} µm and {left_deg:.1}° off."
    );
    if off > 0 {
        eprintln!("{off} attempts beyond twice the tolerance were misjudged");
        std::process::exit(1);
    }
}
