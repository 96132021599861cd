//! `fibregrasp tune`: fits the `[analysis]` parameters to annotated images
//! (`--annotations`) or synthetic scenes (`--scenes`), and prints the
//! figures before and after, cross-validated, with the section to paste
//! into the configuration. It never writes the configuration.

use std::path::PathBuf;
use std::time::{Duration, Instant};

use super::{CliResult, Failure};
use fibregrasp::analysis::params::AnalysisParams;
use fibregrasp::config;
use fibregrasp::eval::{count, load_annotations, load_scenes, Report, Strictness, Tally};
use fibregrasp::tune::{keys, tune, Options, Tuning, MARGIN};

/// The schema tag of `tune --json`.
const TUNE_SCHEMA: &str = "fibregrasp.tune/1";

/// Arguments of `fibregrasp tune`.
#[derive(Debug, clap::Args)]
#[command(group(clap::ArgGroup::new("set").required(true).args(["scenes", "annotations"])))]
pub struct Args {
    /// Directory of images with a person's annotations beside them
    /// (`NAME.annotation.json`).
    #[arg(long)]
    pub annotations: Option<PathBuf>,
    /// Directory of synthetic scenes (from `fibregrasp synth`).
    #[arg(long)]
    pub scenes: Option<PathBuf>,
    /// Configuration whose `[analysis]` parameters the search starts from
    /// (default: the defaults).
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// The parameters searched, by their `[analysis]` names, comma-separated
    /// (default: threshold, lambda_um, fibre_width_max_um,
    /// double_width_ratio, double_width_min_um, tip_bridge_um).
    #[arg(long, value_delimiter = ',')]
    pub keys: Vec<String>,
    /// Seconds for the whole search; searches still running then keep their
    /// best so far.
    #[arg(long, default_value_t = 600)]
    pub budget_s: u64,
    /// Print a JSON document instead of the tables.
    #[arg(long)]
    pub json: bool,
}

/// Runs the subcommand.
pub fn run(args: Args) -> CliResult {
    let config = match &args.config {
        Some(path) => {
            Some(config::load(Some(path)).map_err(|e| Failure::usage(format!("tune: {e}")))?)
        }
        None => None,
    };
    let limits = config.as_ref().map(|c| c.image.clone()).unwrap_or_default();
    let start = config
        .as_ref()
        .map(|c| c.analysis.clone())
        .unwrap_or_default();
    let names: Vec<String> = if args.keys.is_empty() {
        keys::DEFAULT_KEYS.iter().map(|k| k.to_string()).collect()
    } else {
        args.keys.clone()
    };
    let keys = keys::parse(&names, &start).map_err(Failure::usage)?;
    let samples = match (&args.scenes, &args.annotations) {
        (Some(dir), _) => load_scenes(dir, &limits)?,
        (None, Some(dir)) => load_annotations(dir, &limits, &start)?,
        (None, None) => unreachable!("clap requires --scenes or --annotations"),
    };
    let began = Instant::now();
    let progress = super::progress::Progress::new(samples.len() as u64 + 1, "searches");
    let options = Options {
        keys,
        budget: Duration::from_secs(args.budget_s),
    };
    let outcome = tune(&samples, &start, &options, &|_, _| progress.inc());
    drop(progress);
    if outcome.budget_reached {
        tracing::warn!(
            budget_s = args.budget_s,
            "the budget ended a search before it converged: the figures are those of its best so far (give more --budget-s)"
        );
    }
    if args.json {
        println!(
            "{}",
            serde_json::to_string_pretty(&document(&outcome, &options))?
        );
    } else {
        print_tables(&outcome, &options, samples.len(), began.elapsed());
    }
    Ok(())
}

fn report(t: &Tally) -> Report {
    Report::new(t.clone(), Strictness::Targets)
}

/// The `--json` document.
fn document(o: &Tuning, options: &Options) -> serde_json::Value {
    let folds: Vec<serde_json::Value> = o
        .folds
        .iter()
        .map(|f| {
            let values: serde_json::Map<String, serde_json::Value> = options
                .keys
                .iter()
                .map(|k| (k.name.clone(), k.get(&f.params).into()))
                .collect();
            serde_json::json!({"held_out": f.held_out, "params": values})
        })
        .collect();
    serde_json::json!({
        "schema": TUNE_SCHEMA,
        "keys": options.keys.iter().map(|k| k.name.clone()).collect::<Vec<_>>(),
        "start": o.start,
        "fitted": o.fitted,
        "proposed": o.proposed,
        "left_alone": o.left_alone,
        "margin": MARGIN,
        "loss_before": o.loss_before,
        "loss_after": o.loss_after,
        "loss_proposed": o.loss_proposed,
        "before": report(&o.before),
        "in_sample": report(&o.in_sample),
        "cross_validated": o.cross_validated.as_ref().map(report),
        "folds": folds,
        "analyses": o.analyses,
        "budget_reached": o.budget_reached,
    })
}

fn print_tables(o: &Tuning, options: &Options, images: usize, took: Duration) {
    let names: Vec<&str> = options.keys.iter().map(|k| k.name.as_str()).collect();
    println!(
        "tune: {}, keys {}; {} analyses in {:.0} s",
        count(images, "image", "images"),
        names.join(", "),
        o.analyses,
        took.as_secs_f64()
    );
    let before = report(&o.before);
    let after = report(&o.in_sample);
    let cv = o.cross_validated.as_ref().map(report);
    println!(
        "\n  {:<42} {:>10} {:>12} {:>12} {:>10}",
        "figure", "before", "after (CV)", "after (fit)", "target"
    );
    let value = |r: &Report, figure: &str| {
        r.targets
            .iter()
            .find(|t| t.figure == figure)
            .and_then(|t| t.value)
            .map_or("n/a".to_string(), |v| format!("{v:.3}"))
    };
    for t in &before.targets {
        println!(
            "  {:<42} {:>10} {:>12} {:>12} {:>10}",
            t.figure,
            value(&before, &t.figure),
            cv.as_ref().map_or("n/a".into(), |r| value(r, &t.figure)),
            value(&after, &t.figure),
            t.target
        );
    }
    let (lb, la) = (o.loss_before, o.loss_after);
    println!(
        "\n  loss {:.2} -> {:.2} (false graspable {} -> {}, missed graspable {} -> {}, overlap errors {} -> {}, detection errors {} -> {})",
        lb.value,
        la.value,
        lb.false_graspable,
        la.false_graspable,
        lb.missed_graspable,
        la.missed_graspable,
        lb.overlap_errors,
        la.overlap_errors,
        lb.detection_errors,
        la.detection_errors
    );
    if cv.is_none() {
        println!("  (one image: no cross-validation; annotate more images)");
    } else {
        println!("  after (CV): each image analysed with the parameters fitted on the others");
        for k in &options.keys {
            let values: Vec<f64> = o.folds.iter().map(|f| k.get(&f.params)).collect();
            let lo = values.iter().copied().fold(f64::INFINITY, f64::min);
            let hi = values.iter().copied().fold(f64::NEG_INFINITY, f64::max);
            println!("    {}: {lo} ..= {hi} over the folds", k.name);
        }
    }
    if o.proposed == o.start {
        println!("\nNothing to change: no key's change lowers the loss by the margin {MARGIN}.");
    }
    for k in &o.left_alone {
        println!("  left alone: {} = {} ({})", k.key, k.value, k.why);
    }
    let on = if images == 1 {
        "fitted on the one image".to_string()
    } else {
        format!("fitted on all {images} images")
    };
    println!("\nPaste into the configuration ({on}):\n");
    print!("{}", section(&o.start, &o.proposed, options));
}

/// The `[analysis]` section of `fitted` (the parameters proposed), with a
/// comment on each key changed.
fn section(start: &AnalysisParams, fitted: &AnalysisParams, options: &Options) -> String {
    let mut out = String::from("[analysis]\n");
    for k in &options.keys {
        let (a, b) = (k.get(start), k.get(fitted));
        if a != b {
            out.push_str(&format!("# tuned: {} {a} -> {b}\n", k.name));
        }
    }
    let body = toml::to_string(fitted).unwrap_or_default();
    out.push_str(&body);
    out
}
