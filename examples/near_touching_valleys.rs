//! How deep a valley the near-touching pairs of a synthetic set leave in the
//! image, without noise, against whether `eval` found them fused.
//!
//! `cargo run --release --example near_touching_valleys -- --scenes DIR --eval EVAL.json [--blur-px S]`
//!
//! EVAL.json is `fibregrasp eval --scenes DIR --json` of the same set. For
//! each pair the ground truth lays 1.5 px or more apart (the pairs the
//! `fused` figure counts), the two fibres are modelled across their
//! closest point as two bars of equal brightness, of their widths there
//! (the median of 11 samples of `widths_um`) and the truth's gap, blurred
//! by a Gaussian of σ `--blur-px` (1.3 px, the hard preset's, by default).
//! The valley's depth is how far the profile falls between the two peaks,
//! as a share of the lower peak (the share `valley_depth` asks of the image,
//! there taken down to the background): 0 where the thinner fibre's peak
//! has merged into the other's shoulder. The table counts the pairs by that
//! depth, fused (one of the two is a `fused` case of the eval) or not.
//!
//! Equal brightness is the kind case: a fainter partner leaves a shallower
//! valley. Read noise is not modelled; the analysis averages five pixels
//! along a valley (read noise σ 7 becomes 3.1 grey levels).

use std::collections::BTreeSet;
use std::path::PathBuf;
use std::process::ExitCode;

use fibregrasp::eval::{read_truth, scene_files};

/// Upper ends of the depth classes of the table.
const CLASSES: [f64; 5] = [0.05, 0.1, 0.2, 0.3, f64::INFINITY];

mod common;

fn main() -> ExitCode {
    common::main_of("near_touching_valleys", run)
}

fn run() -> Result<(), String> {
    let mut blur = 1.3;
    let (scenes, eval) = common::scenes_and_eval(|key, v| {
        if key != "--blur-px" {
            return Ok(false);
        }
        blur = v
            .parse::<f64>()
            .ok()
            .filter(|s| *s > 0.0 && s.is_finite())
            .ok_or(format!("--blur-px: {v:?} is not a positive number"))?;
        Ok(true)
    })?;
    let fused = fused_cases(&eval)?;
    // Per class: pairs fused, pairs not.
    let mut table = [[0usize; 2]; CLASSES.len()];
    for s in scene_files(&scenes).map_err(|e| e.to_string())? {
        let truth = read_truth(&s.truth).map_err(|e| e.to_string())?;
        for pair in truth.near_touching.iter().filter(|p| p.gap_px >= 1.5) {
            let [a, b] = pair.fibres.map(|id| &truth.fibres[id as usize]);
            let (ia, ib) = closest(&a.centreline_px, &b.centreline_px);
            let width = |w: &[f64], i: usize| {
                let mut near = w[i.saturating_sub(5)..(i + 6).min(w.len())].to_vec();
                near.sort_by(f64::total_cmp);
                near[near.len() / 2] / truth.um_per_px
            };
            let depth = valley_depth(
                width(&a.widths_um, ia),
                width(&b.widths_um, ib),
                pair.gap_px,
                blur,
            );
            let class = CLASSES.iter().position(|&c| depth < c).expect("∞ last");
            let is_fused = pair
                .fibres
                .iter()
                .any(|&f| fused.contains(&(s.name.clone(), f)));
            table[class][usize::from(!is_fused)] += 1;
        }
    }
    println!("valley depth (two-bar model, blur σ {blur} px) | fused pairs | pairs not fused");
    let mut from = 0.0;
    for (c, row) in CLASSES.iter().zip(table) {
        let to = if c.is_finite() {
            format!("{c:.2}")
        } else {
            "1".into()
        };
        println!("{from:.2}–{to} | {} | {}", row[0], row[1]);
        from = *c;
    }
    Ok(())
}

/// The (scene, fibre) of every `fused` case of an eval document.
fn fused_cases(path: &PathBuf) -> Result<BTreeSet<(String, u32)>, String> {
    Ok(common::cases_of_kind(path, "fused")?
        .iter()
        .filter_map(|c| {
            Some((
                c["scene"].as_str()?.to_string(),
                c["fibre"].as_u64()? as u32,
            ))
        })
        .collect())
}

/// The indices of the closest points of two centrelines.
fn closest(a: &[[f64; 2]], b: &[[f64; 2]]) -> (usize, usize) {
    let mut best = (f64::INFINITY, 0, 0);
    for (i, p) in a.iter().enumerate() {
        for (j, q) in b.iter().enumerate() {
            let d = (p[0] - q[0]).powi(2) + (p[1] - q[1]).powi(2);
            if d < best.0 {
                best = (d, i, j);
            }
        }
    }
    (best.1, best.2)
}

/// The depth of the valley between bars `w1` and `w2` px wide, `gap` px
/// apart edge to edge, blurred by σ `blur`: the lower peak less the
/// valley's floor, over the lower peak (0 where there is no valley).
fn valley_depth(w1: f64, w2: f64, gap: f64, blur: f64) -> f64 {
    let bar =
        |x: f64, c: f64, w: f64| phi((x - c + w / 2.0) / blur) - phi((x - c - w / 2.0) / blur);
    let (c1, c2) = (0.0, w1 / 2.0 + gap + w2 / 2.0);
    let profile = |x: f64| bar(x, c1, w1) + bar(x, c2, w2);
    // Samples every 0.01 px from one centre to the other.
    let n = ((c2 - c1) / 0.01).ceil() as usize;
    let p: Vec<f64> = (0..=n).map(|k| profile(c1 + k as f64 * 0.01)).collect();
    let half = n / 2;
    let k1 = argmax(&p[..=half]);
    let k2 = half + argmax(&p[half..]);
    let floor = p[k1..=k2].iter().cloned().fold(f64::INFINITY, f64::min);
    let low = p[k1].min(p[k2]);
    ((low - floor) / low).max(0.0)
}

fn argmax(v: &[f64]) -> usize {
    (0..v.len()).fold(0, |m, i| if v[i] > v[m] { i } else { m })
}

/// The standard normal distribution function, by Abramowitz and Stegun
/// 7.1.26 (error below 1.5e-7).
fn phi(x: f64) -> f64 {
    let z = x.abs() / std::f64::consts::SQRT_2;
    let t = 1.0 / (1.0 + 0.327_591_1 * z);
    let poly = t
        * (0.254_829_592
            + t * (-0.284_496_736
                + t * (1.421_413_741 + t * (-1.453_152_027 + t * 1.061_405_429))));
    let erf = 1.0 - poly * (-z * z).exp();
    0.5 * (1.0 + erf.copysign(x))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_normal_distribution_function_to_seven_places() {
        for (x, want) in [(0.0, 0.5), (1.0, 0.841_344_75), (-1.96, 0.024_997_9)] {
            assert!((phi(x) - want).abs() < 2e-7, "Φ({x}) = {}", phi(x));
        }
    }

    #[test]
    fn two_wide_fibres_3_px_apart_leave_a_deep_valley_a_thin_one_beside_a_wide_one_none() {
        // 4 px bars 3 px apart: a floor of about 2·(1 − Φ(1.5/1.3)) = 0.25
        // against peaks of about 2·Φ(2/1.3) − 1 = 0.88.
        let deep = valley_depth(4.0, 4.0, 3.0, 1.3);
        assert!((0.5..0.8).contains(&deep), "{deep}");
        assert_eq!(valley_depth(1.3, 3.5, 1.6, 1.3), 0.0);
        // The sharper the optics, the deeper the valley.
        assert!(valley_depth(1.8, 1.8, 1.8, 0.9) > valley_depth(1.8, 1.8, 1.8, 1.3));
    }
}
