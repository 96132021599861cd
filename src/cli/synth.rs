//! `fibregrasp synth`: renders synthetic scenes with their ground truth.

use std::path::PathBuf;

use anyhow::Context;

use super::{CliResult, Failure};
use fibregrasp::analysis::params::Polarity;
use fibregrasp::config;
use fibregrasp::synth::{render, SceneSpec};

/// Arguments of `fibregrasp synth`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// What kind of frames: the evaluation set's clean ones, or the hard
    /// preset's (blur, noise, uneven light, faint and near-touching fibres).
    #[arg(long, value_enum, default_value = "default")]
    pub preset: PresetArg,
    /// Seed of the first scene; scene i uses seed + i.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Number of scenes.
    #[arg(long, default_value_t = 1)]
    pub count: u32,
    /// Directory for scene_NNNN.png, its truth scene_NNNN.json and the same
    /// truth as an annotation, scene_NNNN.annotation.json (created if missing).
    #[arg(long)]
    pub out: PathBuf,
    /// Range of the number of fibres of 1 mm or more per scene, e.g. 4..55.
    #[arg(long, value_parser = parse_range)]
    pub fibres: Option<(u32, u32)>,
    /// Image size, e.g. 2452x2056.
    #[arg(long, value_parser = parse_size)]
    pub size: Option<(u32, u32)>,
    /// Scale in µm per pixel.
    #[arg(long)]
    pub um_per_px: Option<f64>,
    /// Leave out the plastic ring.
    #[arg(long)]
    pub no_ring: bool,
    /// Bright fibres on dark (polarised backlight) or dark on bright.
    #[arg(long, value_enum, default_value = "bright")]
    pub polarity: PolarityArg,
    /// Configuration whose `[analysis]` parameters the oracle applies.
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// σ of the optics blur (px), instead of the preset's.
    #[arg(long)]
    pub blur_sigma_px: Option<f64>,
}

/// `--preset`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum PresetArg {
    /// The evaluation set's frames (`SceneSpec::default`).
    Default,
    /// Frames as the bench sees them at its worst (`SceneSpec::hard`).
    Hard,
    /// The evaluation set's frames with more curly and kinked fibres,
    /// kinks of 10–120° (`SceneSpec::morphology`).
    Morphology,
    /// Wide fibres, 60–110 µm at 7.6 µm/px, blur 0.8–1.5 px, no ring
    /// (`SceneSpec::wide`).
    Wide,
    /// Narrow hardwood-like fibres, 15–25 µm at 11 µm/px, blur 0.8–1.5 px
    /// (`SceneSpec::narrow`).
    Narrow,
}

/// `--polarity`.
#[derive(Debug, Clone, Copy, clap::ValueEnum)]
pub enum PolarityArg {
    /// Bright fibres on a dark background.
    Bright,
    /// Dark fibres on a bright background.
    Dark,
}

fn parse_range(s: &str) -> Result<(u32, u32), String> {
    let (a, b) = s
        .split_once("..")
        .ok_or_else(|| format!("expected A..B, e.g. 4..55, got {s:?}"))?;
    let a: u32 = a
        .trim()
        .parse()
        .map_err(|_| format!("bad lower bound in {s:?}"))?;
    let b: u32 = b
        .trim()
        .trim_start_matches('=')
        .parse()
        .map_err(|_| format!("bad upper bound in {s:?}"))?;
    if a > b {
        return Err(format!("empty range {s:?}"));
    }
    Ok((a, b))
}

fn parse_size(s: &str) -> Result<(u32, u32), String> {
    let (w, h) = s
        .split_once(['x', 'X'])
        .ok_or_else(|| format!("expected WxH, e.g. 2452x2056, got {s:?}"))?;
    let w: u32 = w
        .trim()
        .parse()
        .map_err(|_| format!("bad width in {s:?}"))?;
    let h: u32 = h
        .trim()
        .parse()
        .map_err(|_| format!("bad height in {s:?}"))?;
    Ok((w, h))
}

/// The scene description the arguments ask for.
pub fn spec_of(args: &Args) -> anyhow::Result<SceneSpec> {
    let mut spec = match args.preset {
        PresetArg::Default => SceneSpec::default(),
        PresetArg::Hard => SceneSpec::hard(),
        PresetArg::Morphology => SceneSpec::morphology(),
        PresetArg::Wide => SceneSpec::wide(),
        PresetArg::Narrow => SceneSpec::narrow(),
    };
    if let Some(path) = &args.config {
        spec.params = config::load(Some(path))?.into_raw().analysis;
        spec.um_per_px = spec.params.um_per_px;
    }
    if let Some((a, b)) = args.fibres {
        spec.fibres_min = a;
        spec.fibres_max = b;
    }
    if let Some((w, h)) = args.size {
        spec.width = w;
        spec.height = h;
    }
    if let Some(s) = args.um_per_px {
        spec.um_per_px = s;
    }
    if let Some(b) = args.blur_sigma_px {
        spec.blur_sigma_px = b;
        spec.blur_sigma_px_max = None;
    }
    spec.ring = spec.ring && !args.no_ring;
    spec.polarity = match args.polarity {
        PolarityArg::Bright => Polarity::Bright,
        PolarityArg::Dark => Polarity::Dark,
    };
    Ok(spec)
}

/// Runs the subcommand.
pub fn run(args: Args) -> CliResult {
    let spec = spec_of(&args).map_err(|e| Failure::usage(format!("synth: {e:#}")))?;
    spec.validate()
        .map_err(|e| Failure::usage(format!("synth: {e}")))?;
    std::fs::create_dir_all(&args.out)
        .with_context(|| format!("cannot create {}", args.out.display()))?;
    let progress = super::progress::Progress::new(u64::from(args.count), "scenes");
    for i in 0..args.count {
        let seed = args.seed.wrapping_add(i as u64);
        let scene = render(&spec, seed);
        let stem = args.out.join(format!("scene_{i:04}"));
        let png = stem.with_extension("png");
        scene
            .image
            .save(&png)
            .with_context(|| format!("cannot write {}", png.display()))?;
        let json = stem.with_extension("json");
        let file = std::fs::File::create(&json)
            .with_context(|| format!("cannot write {}", json.display()))?;
        serde_json::to_writer(std::io::BufWriter::new(file), &scene.truth)
            .with_context(|| format!("cannot write {}", json.display()))?;
        // The same truth as a person's annotation, for `eval --annotations`
        // and as a start for the annotation page.
        let name = format!("scene_{i:04}.png");
        let annotation = fibregrasp::annotation::from_truth(&scene.truth, &name);
        fibregrasp::annotation::write(&fibregrasp::annotation::path_for(&png), &annotation)?;
        let graspable = scene
            .truth
            .fibres
            .iter()
            .filter(|f| f.oracle.grasp.is_some())
            .count();
        progress.suspend(|| {
            println!(
                "{}  seed {seed}  {} fibres, {} graspable (oracle)",
                png.display(),
                scene.truth.fibres.len(),
                graspable
            )
        });
        progress.inc();
    }
    Ok(())
}
