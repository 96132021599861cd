//! `fibregrasp eval`: analyses synthetic scenes and compares with their
//! ground truth (`--scenes`), or images with a person's annotations
//! (`--annotations`), as the paper's section 4.

use std::path::{Path, PathBuf};

use anyhow::Context;

use super::{CliResult, Failure};
use fibregrasp::config::{self, Config};
use fibregrasp::eval::morphology::{tally_morphology, MorphologyReport, MorphologyTally};
use fibregrasp::eval::{
    annotation_files, annotation_sample, scene_files, scene_sample, score_sample, Case, Report,
    Sample, Strictness, Tally,
};
use fibregrasp::overlay::{draw, OverlayStyle};
use fibregrasp::synth::GroundTruth;
use image::{Rgb, RgbImage};
use rayon::prelude::*;

/// Arguments of `fibregrasp eval`.
#[derive(Debug, clap::Args)]
#[command(group(clap::ArgGroup::new("set").required(true).args(["scenes", "annotations"])))]
pub struct Args {
    /// Directory of scene_NNNN.png + scene_NNNN.json (from `fibregrasp synth`).
    #[arg(long)]
    pub scenes: Option<PathBuf>,
    /// Directory of images with a person's annotations beside them
    /// (`NAME.annotation.json`, format `fibregrasp.annotation/1`).
    #[arg(long)]
    pub annotations: Option<PathBuf>,
    /// Configuration whose `[analysis]` parameters the analysis uses
    /// (default: with --scenes the parameters each scene's oracle applied,
    /// with --annotations the defaults).
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// Print the report as a JSON document instead of a table.
    #[arg(long)]
    pub json: bool,
    /// Skip the rotation study (four analyses per scene instead of one).
    #[arg(long)]
    pub no_rotation: bool,
    /// Write an overlay of every scene with cases here (NAME_overlay.png):
    /// the result as `analyze` draws it, the true centrelines of the fibres
    /// with cases in cyan.
    #[arg(long)]
    pub overlays: Option<PathBuf>,
    /// Exit with 1 when a target is missed.
    #[arg(long)]
    pub check: bool,
}

/// Counts a scene as done when dropped, whichever way its evaluation ends.
struct Counted<'a>(&'a super::progress::Progress);

impl Drop for Counted<'_> {
    fn drop(&mut self) {
        self.0.inc();
    }
}

/// Runs the subcommand.
pub fn run(args: Args) -> CliResult {
    // Without a file, each scene's own parameters (the oracle's).
    let config = match &args.config {
        Some(path) => {
            Some(config::load(Some(path)).map_err(|e| Failure::usage(format!("eval: {e}")))?)
        }
        None => None,
    };
    if let Some(dir) = &args.overlays {
        std::fs::create_dir_all(dir).with_context(|| format!("cannot create {}", dir.display()))?;
    }
    let outcomes = match (&args.scenes, &args.annotations) {
        (Some(dir), _) => eval_scenes(dir, config.as_ref(), &args)?,
        (None, Some(dir)) => eval_annotations(dir, config.as_ref(), &args)?,
        (None, None) => unreachable!("clap requires --scenes or --annotations"),
    };
    let mut total = Tally::default();
    let mut morphology = MorphologyTally::default();
    for o in outcomes {
        let (t, m) = o?;
        total.merge(t);
        morphology.merge(m);
    }
    let report = Report::new(total, Strictness::Targets);
    let morphology = MorphologyReport::new(&morphology);
    if args.json {
        println!("{}", serde_json::to_string_pretty(&report)?);
    } else {
        print!("{report}");
        print!("\n{morphology}");
        let n = report.cases.len();
        if n > 0 {
            println!("\n{n} cases (all of them with --json); the first 40:");
            for c in report.cases.iter().take(40) {
                println!(
                    "  {} {:?} fibre {} object {} truth {} analysis {} ({}): {}",
                    c.scene,
                    c.kind,
                    c.fibre.map_or("-".into(), |f| f.to_string()),
                    c.object.map_or("-".into(), |o| o.to_string()),
                    c.truth.map_or("-", |s| s.as_str()),
                    c.analysis.map_or("-", |s| s.as_str()),
                    c.rule.map_or("-", |r| r.as_str()),
                    c.detail
                );
            }
        }
    }
    if args.check && !report.all_met() {
        // The report above says which targets were missed.
        return Err(Failure::Reported);
    }
    Ok(())
}

/// Every synthetic scene of `dir` against its truth.
fn eval_scenes(
    dir: &Path,
    config: Option<&Config>,
    args: &Args,
) -> Result<Vec<anyhow::Result<Scored>>, Failure> {
    let limits = config.map(|c| c.image.clone()).unwrap_or_default();
    let files = scene_files(dir)?;
    let progress = super::progress::Progress::new(files.len() as u64, "scenes");
    Ok(files
        .par_iter()
        .map(|s| {
            let _counted = Counted(&progress);
            let sample = scene_sample(s, &limits)?;
            let params = match config {
                Some(c) => c.analysis.clone(),
                None => sample.truth.params.clone(),
            };
            if params != sample.truth.params {
                tracing::warn!(scene = %s.name, "the analysis parameters differ from the oracle's");
            }
            score(&sample, &params, args)
        })
        .collect())
}

/// Every annotated image of `dir` against its annotation. Where an
/// annotation is not `complete`, a graspable object on no marked fibre is
/// not counted against the analysis (the person may not have marked it).
fn eval_annotations(
    dir: &Path,
    config: Option<&Config>,
    args: &Args,
) -> Result<Vec<anyhow::Result<Scored>>, Failure> {
    let limits = config.map(|c| c.image.clone()).unwrap_or_default();
    let params = config.map(|c| c.analysis.clone()).unwrap_or_default();
    let files = annotation_files(dir)?;
    let progress = super::progress::Progress::new(files.len() as u64, "images");
    Ok(files
        .par_iter()
        .map(|path| {
            let _counted = Counted(&progress);
            let sample = annotation_sample(path, &limits, &params)?;
            score(&sample, &params, args)
        })
        .collect())
}

/// An image's tally, and its morphology's.
type Scored = (Tally, MorphologyTally);

/// Analyses one image, scores it (the morphology too), and draws its
/// overlay when asked and it has cases.
fn score(
    sample: &Sample,
    params: &fibregrasp::analysis::params::AnalysisParams,
    args: &Args,
) -> anyhow::Result<Scored> {
    let (tally, result) = score_sample(sample, params, !args.no_rotation);
    let morphology = tally_morphology(&sample.truth, &result);
    if let Some(dir) = &args.overlays {
        if !tally.cases.is_empty() {
            write_overlay(
                dir,
                &sample.name,
                &sample.image,
                &sample.truth,
                &result,
                &tally.cases,
            )?;
        }
    }
    Ok((tally, morphology))
}

fn write_overlay(
    dir: &Path,
    name: &str,
    image: &image::GrayImage,
    truth: &GroundTruth,
    result: &fibregrasp::contract::AnalysisResult,
    cases: &[Case],
) -> anyhow::Result<()> {
    let style = OverlayStyle {
        scale: 0.5,
        ..OverlayStyle::default()
    };
    let mut pic: RgbImage = draw(image, result, &style);
    let cyan = Rgb([0, 255, 255]);
    for c in cases {
        let Some(fid) = c.fibre else { continue };
        let Some(f) = truth.fibres.iter().find(|f| f.id == fid) else {
            continue;
        };
        for p in &f.centreline_px {
            let (x, y) = ((p[0] * style.scale) as i64, (p[1] * style.scale) as i64);
            if x >= 0 && y >= 0 && (x as u32) < pic.width() && (y as u32) < pic.height() {
                pic.put_pixel(x as u32, y as u32, cyan);
            }
        }
    }
    let path = dir.join(format!("{name}_overlay.png"));
    pic.save(&path)
        .with_context(|| format!("cannot write {}", path.display()))?;
    Ok(())
}
