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
//! by the scene's own σ when its truth records it (`optics`), else by σ
//! `--blur-px` (1.3 px, the hard preset's, by default; given, it is used
//! for every scene). The model is the evaluation's (`eval::separable`),
//! whose `fused` figure counts only the pairs at least 0.1 deep.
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

use fibregrasp::eval::separable::pair_valley_depth;
use fibregrasp::eval::{read_truth, scene_files};

/// Upper ends of the depth classes of the table.
const CLASSES: [f64; 5] = [0.05, 0.1, 0.2, 0.3, f64::INFINITY];

mod common;

fn main() -> ExitCode {
    common::main_of("near_touching_valleys", run)
}

fn run() -> Result<(), String> {
    let mut blur = 1.3;
    let mut blur_given = false;
    let (scenes, eval) = common::scenes_and_eval(|key, v| {
        if key != "--blur-px" {
            return Ok(false);
        }
        blur_given = true;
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
            let [a, b] = pair.fibres;
            // The scene's own blur when the truth records it, else --blur-px.
            let depth = if truth.optics.is_some() && !blur_given {
                pair_valley_depth(&truth, a, b).unwrap_or(0.0)
            } else {
                model_depth(&truth, a, b, blur)
            };
            let class = CLASSES.iter().position(|&c| depth < c).expect("∞ last");
            let is_fused = pair
                .fibres
                .iter()
                .any(|&f| fused.contains(&(s.name.clone(), f)));
            table[class][usize::from(!is_fused)] += 1;
        }
    }
    let sigma = if blur_given {
        format!("blur σ {blur} px")
    } else {
        "each scene's blur".to_string()
    };
    println!("valley depth (two-bar model, {sigma}) | fused pairs | pairs not fused");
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

/// The valley depth of fibres `a` and `b` of `truth` under σ `blur` px
/// instead of the scene's own.
fn model_depth(truth: &fibregrasp::synth::GroundTruth, a: u32, b: u32, blur: f64) -> f64 {
    let mut t = truth.clone();
    t.optics = Some(fibregrasp::synth::OpticsTruth {
        blur_sigma_px: blur,
        noise_sigma: 0.0,
    });
    pair_valley_depth(&t, a, b).unwrap_or(0.0)
}
