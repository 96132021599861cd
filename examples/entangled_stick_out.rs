//! How far the partner of each graspable object of two fibres sticks out of
//! the fibre it lies on, against how much that fibre's own width varies.
//!
//! `cargo run --release --example entangled_stick_out -- --scenes DIR --eval EVAL.json`
//!
//! EVAL.json is `fibregrasp eval --scenes DIR --json` of the same set. For
//! each `multi_fibre_graspable` case, from the ground truth: the wider and
//! the narrower of the object's two fibres; along the stretch where they
//! overlap, how far the narrower one's outer edge lies beyond the wider
//! one's (the median; negative where it lies wholly inside), and the wider
//! fibre's own width over that stretch (its 10th and 90th percentiles, so
//! that a tapered tip does not count). The image shows
//! the pair as one fibre widened by the stick-out: where that is a fraction
//! of a pixel and less than the wider fibre's own variation, nothing in a
//! width profile tells the pair from one fibre. The generator draws a
//! fibre over another as the brighter of the two (no added brightness), so
//! the overlap itself leaves no trace either.

use std::path::PathBuf;
use std::process::ExitCode;

use fibregrasp::eval::{read_truth, scene_files};
use fibregrasp::synth::truth::FibreTruth;

mod common;

fn main() -> ExitCode {
    common::main_of("entangled_stick_out", run)
}

fn run() -> Result<(), String> {
    let (scenes, eval) = common::scenes_and_eval(|_, _| Ok(false))?;
    let cases = multi_fibre_cases(&eval)?;
    println!("scene | fibres (wider, narrower) | widths (px) | stick-out (px) | wider fibre's own width along the overlap, 10th–90th percentile (px)");
    let files = scene_files(&scenes).map_err(|e| e.to_string())?;
    for (scene, covers) in cases {
        let file = files
            .iter()
            .find(|s| s.name == scene)
            .ok_or(format!("{}: no truth for {scene}", scenes.display()))?;
        let truth = read_truth(&file.truth).map_err(|e| e.to_string())?;
        let [a, b] = match covers[..] {
            [a, b] => [a, b].map(|id| &truth.fibres[id as usize]),
            _ => {
                println!("{scene} | {covers:?} | (not a pair)");
                continue;
            }
        };
        let (wide, thin) = if a.width_um >= b.width_um {
            (a, b)
        } else {
            (b, a)
        };
        let px = truth.um_per_px;
        match stick_out(wide, thin, px) {
            Some((out, lo, hi)) => println!(
                "{scene} | {}, {} | {:.2}, {:.2} | {out:.2} | {lo:.2}–{hi:.2}",
                wide.id,
                thin.id,
                wide.width_um / px,
                thin.width_um / px
            ),
            None => println!("{scene} | {}, {} | (they do not overlap)", wide.id, thin.id),
        }
    }
    Ok(())
}

/// Each `multi_fibre_graspable` case's scene and the fibres its object
/// covers, once per object.
fn multi_fibre_cases(path: &PathBuf) -> Result<Vec<(String, Vec<u32>)>, String> {
    let mut out: Vec<(String, Vec<u32>)> = Vec::new();
    for c in common::cases_of_kind(path, "multi_fibre_graspable")? {
        let scene = c["scene"].as_str().unwrap_or_default().to_string();
        // "covers fibres [5, 14]"
        let detail = c["detail"].as_str().unwrap_or_default();
        let mut covers: Vec<u32> = detail
            .split(|ch: char| !ch.is_ascii_digit())
            .filter_map(|s| s.parse().ok())
            .collect();
        covers.sort_unstable();
        if !out.iter().any(|(s, f)| *s == scene && *f == covers) {
            out.push((scene, covers));
        }
    }
    Ok(out)
}

/// Along the stretch where `thin` overlaps `wide`: the median of how far
/// `thin`'s outer edge lies beyond `wide`'s (px), and the 10th and 90th
/// percentiles of `wide`'s width there (px). `None` if they do not overlap.
fn stick_out(wide: &FibreTruth, thin: &FibreTruth, um_per_px: f64) -> Option<(f64, f64, f64)> {
    let half =
        |f: &FibreTruth| -> Vec<f64> { f.widths_um.iter().map(|w| w / um_per_px / 2.0).collect() };
    stick_out_px(
        &wide.centreline_px,
        &half(wide),
        &thin.centreline_px,
        &half(thin),
    )
}

/// [`stick_out`] on centrelines and half-widths in pixels.
fn stick_out_px(
    wide: &[[f64; 2]],
    wide_hw: &[f64],
    thin: &[[f64; 2]],
    thin_hw: &[f64],
) -> Option<(f64, f64, f64)> {
    let (mut out, mut widths) = (Vec::new(), Vec::new());
    for (p, &ht) in thin.iter().zip(thin_hw) {
        let (j, d) = wide
            .iter()
            .enumerate()
            .map(|(j, q)| (j, (p[0] - q[0]).hypot(p[1] - q[1])))
            .min_by(|a, b| a.1.total_cmp(&b.1))?;
        let hw = wide_hw[j];
        if ht > 0.0 && d < ht + hw {
            out.push(d + ht - hw);
            widths.push(2.0 * hw);
        }
    }
    if out.is_empty() {
        return None;
    }
    out.sort_by(f64::total_cmp);
    widths.sort_by(f64::total_cmp);
    let at = |q: f64| widths[((widths.len() - 1) as f64 * q).round() as usize];
    Some((out[out.len() / 2], at(0.1), at(0.9)))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_thin_fibre_along_a_wide_one_sticks_out_by_its_offset_and_half_width_beyond_the_edge() {
        // A 3 px fibre along y = 0 and a 1.6 px one along y = 1: its outer
        // edge at 1.8, the wide one's at 1.5.
        let wide: Vec<[f64; 2]> = (0..50).map(|x| [x as f64, 0.0]).collect();
        let thin: Vec<[f64; 2]> = (10..40).map(|x| [x as f64, 1.0]).collect();
        let (out, lo, hi) = stick_out_px(&wide, &[1.5; 50], &thin, &[0.8; 30]).unwrap();
        assert!((out - 0.3).abs() < 1e-9, "{out}");
        assert_eq!((lo, hi), (3.0, 3.0));
        // Lying beyond the other's edge: no overlap.
        let apart: Vec<[f64; 2]> = (10..40).map(|x| [x as f64, 2.5]).collect();
        assert_eq!(stick_out_px(&wide, &[1.5; 50], &apart, &[0.8; 30]), None);
    }
}
