//! How well `fibregrasp calibrate`'s measurement recovers a known map: the
//! simulated camera on its simulated stage (a still scene, true map 11 ×
//! 11.05 µm/px turned by 2° and mirrored), jogged to a set of positions,
//! each frame analysed, the fibres' points settled, followed and fitted as
//! the command does (without the service in between). Prints, per seed, how
//! far a 1 mm move measured through the fitted map is from 1 mm at worst
//! (µm per mm), the fibres followed and the residuals, then the median and
//! the largest over the seeds.
//!
//! ```sh
//! cargo run --release --example calibration_accuracy -- --positions corners
//! cargo run --release --example calibration_accuracy -- --positions cross --size 1024x800 --fibres 8-12
//! ```

use clap::Parser;
use fibregrasp::calibration::fit::{fit_leaving_out, Sighting};
use fibregrasp::calibration::follow::Catalogue;
use fibregrasp::calibration::settle::{fibres_of, steady};
use fibregrasp::config::{SimConfig, SimMode};
use fibregrasp::mat2::{self, Mat2};
use fibregrasp::source::sim::SimSource;
use fibregrasp::source::sim::SimStage;
use fibregrasp::source::{FrameSource, Next};
use fibregrasp::synth::SceneSpec;

/// The options.
#[derive(Debug, Parser)]
struct Args {
    /// `corners` (the centre and the corners of ±1.5 mm), `cross` (the
    /// centre and ±1.5 mm along each axis) or `grid` (3×3 over ±1.5 mm).
    #[arg(long, default_value = "corners")]
    positions: String,
    /// Seeds 1..=N.
    #[arg(long, default_value_t = 8)]
    seeds: u64,
    /// Frames averaged per position.
    #[arg(long, default_value_t = 3)]
    frames: usize,
    /// Frame size, `WxH`.
    #[arg(long, default_value = "2452x2056")]
    size: String,
    /// Fibres per scene, `MIN-MAX`.
    #[arg(long, default_value = "40-55")]
    fibres: String,
}

/// The true map of the simulated stage.
fn true_map() -> Mat2 {
    let (s, c) = 2f64.to_radians().sin_cos();
    mat2::mul([[c, -s], [s, c]], [[11.0, 0.0], [0.0, -11.05]])
}

fn pair(text: &str, sep: char) -> (u32, u32) {
    let (a, b) = text.split_once(sep).expect("two numbers");
    (a.parse().expect("a number"), b.parse().expect("a number"))
}

/// What one calibration gave.
struct Outcome {
    /// How far a 1 mm move is from 1 mm at worst (µm).
    worst_um_per_mm: f64,
    /// Fibres followed.
    fibres: usize,
    /// Sightings fitted.
    sightings: usize,
    /// Root mean square of the residuals (µm).
    rms_um: f64,
    /// Sightings left out.
    left_out: usize,
}

/// One calibration, or why it failed.
fn calibrate(args: &Args, seed: u64, positions: &[[f64; 2]]) -> Result<Outcome, String> {
    let (width, height) = pair(&args.size, 'x');
    let (fibres_min, fibres_max) = pair(&args.fibres, '-');
    let cfg = SimConfig {
        mode: SimMode::Drift,
        seed,
        fps: 1000.0,
        drift_um_per_s: 0.0,
        turn_every_s: 0.0,
        churn_every_s: 0.0,
        stage_px_to_um: Some(true_map()),
        spec: SceneSpec {
            width,
            height,
            ring: false,
            fibres_min,
            fibres_max,
            fines: false,
            hard_cases: false,
            ..SceneSpec::default()
        },
        ..SimConfig::default()
    };
    let params = cfg.spec.oracle_params();
    let stage = SimStage::new();
    let mut camera = SimSource::on_stage(cfg, stage.clone());
    let mut catalogue = Catalogue::new();
    let mut sightings = Vec::new();
    for (j, p) in positions.iter().enumerate() {
        stage.jog(*p).expect("a position within reach");
        let frames: Vec<_> = (0..args.frames)
            .map(|_| loop {
                if let Next::Frame(f) = camera.next() {
                    break fibres_of(&fibregrasp::analysis::analyze(&f.image, &params));
                }
            })
            .collect();
        let still = steady(&frames, 1.0).unwrap_or_default();
        let followed = catalogue
            .follow(&still, 5.0)
            .map_err(|e| format!("position {}: {e}", j + 1))?;
        for (f, &k) in still.iter().zip(&followed.fibre) {
            sightings.push(Sighting {
                weight: f.weight(),
                ..Sighting::new(k, j, f.px)
            });
        }
    }
    let (f, out) = fit_leaving_out(positions, &sightings, 5.0).map_err(|e| e.to_string())?;
    let seen = mat2::inverse(true_map()).expect("invertible");
    let worst = (0..360)
        .step_by(5)
        .map(|deg| {
            let (s, c) = (deg as f64).to_radians().sin_cos();
            let v = [1000.0 * c, 1000.0 * s];
            let back = mat2::mul_vec(f.px_to_um, mat2::mul_vec(seen, v));
            (back[0] - v[0]).hypot(back[1] - v[1])
        })
        .fold(0.0, f64::max);
    let n = f.residuals.len();
    let rms = (f
        .residuals
        .iter()
        .map(|r| r.um[0].powi(2) + r.um[1].powi(2))
        .sum::<f64>()
        / n as f64)
        .sqrt();
    Ok(Outcome {
        worst_um_per_mm: worst,
        fibres: catalogue.len(),
        sightings: n,
        rms_um: rms,
        left_out: out.len(),
    })
}

fn main() {
    let args = Args::parse();
    let r = 1500.0;
    let positions: Vec<[f64; 2]> = match args.positions.as_str() {
        "corners" => vec![[0.0, 0.0], [r, r], [-r, r], [r, -r], [-r, -r]],
        "cross" => vec![[0.0, 0.0], [r, 0.0], [-r, 0.0], [0.0, r], [0.0, -r]],
        "grid" => [-r, 0.0, r]
            .iter()
            .flat_map(|&x| [-r, 0.0, r].map(|y| [x, y]))
            .collect(),
        other => panic!("--positions {other}: corners, cross or grid"),
    };
    let mut worst: Vec<f64> = Vec::new();
    let mut failed = 0;
    for seed in 1..=args.seeds {
        match calibrate(&args, seed, &positions) {
            Ok(o) => {
                println!(
                    "seed {seed}: {:.3} µm per mm off at worst; {} fibres, {} sightings \
                     ({} left out), residual rms {:.2} µm",
                    o.worst_um_per_mm, o.fibres, o.sightings, o.left_out, o.rms_um
                );
                worst.push(o.worst_um_per_mm);
            }
            Err(e) => {
                println!("seed {seed}: failed: {e}");
                failed += 1;
            }
        }
    }
    worst.sort_by(f64::total_cmp);
    let (median, largest) = match worst.len() {
        0 => (f64::NAN, f64::NAN),
        n => (worst[n / 2], worst[n - 1]),
    };
    println!(
        "{} positions ({}), {} frames each, {} px, {} fibres: median {median:.3}, largest \
         {largest:.3} µm per mm; {failed} of {} seeds failed",
        positions.len(),
        args.positions,
        args.frames,
        args.size,
        args.fibres,
        args.seeds
    );
}
