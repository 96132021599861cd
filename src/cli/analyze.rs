//! `fibregrasp analyze`: analyse image files and print the results.
//!
//! Images are read and analysed in parallel on a pool of `--jobs` threads;
//! the results are printed in input order as soon as each one's turn comes.
//! Workers take the next image from a shared counter, so they finish nearly
//! in order and only a few results ever wait to be printed. With `--threads`,
//! each image's blobs are inspected on that many threads more (one pool for
//! all images): the same results, each image's sooner.

use std::collections::{BTreeMap, HashMap};
use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};

use anyhow::Context as _;

use super::{CliResult, Failure};
use fibregrasp::analysis::params::Threshold;
use fibregrasp::analysis::Analyzer;
use fibregrasp::config;
use fibregrasp::contract::{AnalysisResult, Status};
use fibregrasp::imageio::read_gray;
use fibregrasp::overlay::{self, Evidence, OverlayStyle};

/// Arguments of `fibregrasp analyze`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Image files: PNG, TIFF, BMP, PGM/PNM or JPEG, 8- or 16-bit grey or colour.
    #[arg(value_name = "IMAGE", required = true)]
    images: Vec<PathBuf>,
    /// Configuration file; its `[analysis]` and `[image]` sections are used.
    #[arg(long, value_name = "FILE")]
    config: Option<PathBuf>,
    /// Global threshold T (grey level 1..=255), or `auto`; overrides the config.
    #[arg(long, value_name = "T|auto", value_parser = parse_threshold)]
    threshold: Option<Threshold>,
    /// Calibration in micrometres per pixel; overrides the config.
    #[arg(long, value_name = "S", allow_negative_numbers = true)]
    um_per_px: Option<f64>,
    /// Print the result document of each image as one line of JSON.
    #[arg(long)]
    json: bool,
    /// Write a picture of each result to DIR/<stem>.png.
    #[arg(long, value_name = "DIR")]
    overlay: Option<PathBuf>,
    /// In the table, the `why` column gives each object's reason as its
    /// sentence instead of its rule code; with --overlay, the pictures draw
    /// every object's evidence.
    #[arg(long)]
    explain: bool,
    /// Images analysed at once [default: the number of cores].
    #[arg(long, value_name = "N", value_parser = clap::value_parser!(u16).range(1..))]
    jobs: Option<u16>,
    /// Threads inspecting each image's blobs (the same results on any number).
    #[arg(long, value_name = "N", default_value_t = 1,
          value_parser = clap::value_parser!(u16).range(1..=64))]
    threads: u16,
}

fn parse_threshold(s: &str) -> Result<Threshold, String> {
    if s == "auto" {
        return Ok(Threshold::Auto);
    }
    match s.parse::<u8>() {
        Ok(t) if t >= 1 => Ok(Threshold::Fixed(t)),
        _ => Err("expected a grey level 1..=255 or `auto`".to_string()),
    }
}

/// What the analysis of one image gives to print.
enum Outcome {
    /// The analysis, and the overlay that could not be written, if any.
    Done(Box<AnalysisResult>, Option<String>),
    /// The image could not be read: one line saying why.
    Unreadable(String),
}

/// Runs the subcommand.
pub fn run(args: Args) -> CliResult {
    let cfg = config::load_with(args.config.as_deref(), |flags| {
        if let Some(t) = args.threshold {
            flags.set("analysis.threshold").analysis.threshold = t;
        }
        if let Some(s) = args.um_per_px {
            flags.set("analysis.um_per_px").analysis.um_per_px = s;
        }
        Ok(())
    })
    .map_err(Failure::usage)?;

    let overlays = match &args.overlay {
        Some(dir) => Some(
            overlay_paths(dir, &args.images)
                .map_err(|msg| Failure::usage(format!("--overlay: {msg}")))?,
        ),
        None => None,
    };
    if let Some(dir) = &args.overlay {
        std::fs::create_dir_all(dir)
            .with_context(|| format!("--overlay: cannot create {}", dir.display()))?;
    }

    let jobs = args
        .jobs
        .map(usize::from)
        .unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()))
        .min(args.images.len())
        .max(1);
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(jobs)
        .thread_name(|i| format!("analyze-{i}"))
        .build()?;
    let analyzer = Analyzer::new(args.threads.into())?;

    // With --explain the pictures show why, as the table does.
    let style = OverlayStyle {
        evidence: if args.explain {
            Evidence::Every
        } else {
            Evidence::Off
        },
        ..OverlayStyle::default()
    };
    let process = |i: usize| -> Outcome {
        let path = &args.images[i];
        let image = match read_gray(path, &cfg.image) {
            Ok(img) => img,
            Err(e) => return Outcome::Unreadable(e.to_string()),
        };
        let result = analyzer.analyze(&image, &cfg.analysis);
        let overlay_error = overlays.as_ref().and_then(|paths| {
            let picture = overlay::draw(&image, &result, &style);
            let out = &paths[i];
            picture
                .save_with_format(out, image::ImageFormat::Png)
                .err()
                .map(|e| format!("{}: cannot write overlay: {e}", out.display()))
        });
        Outcome::Done(Box::new(result), overlay_error)
    };

    let images = &args.images;
    let next = AtomicUsize::new(0);
    let (tx, rx) = crossbeam_channel::bounded::<(usize, Outcome)>(jobs * 2);
    let mut failed = false;
    std::thread::scope(|s| -> anyhow::Result<()> {
        s.spawn(|| {
            pool.scope(|ps| {
                for _ in 0..jobs {
                    let tx = tx.clone();
                    let (next, process) = (&next, &process);
                    ps.spawn(move |_| loop {
                        let i = next.fetch_add(1, Ordering::Relaxed);
                        if i >= images.len() || tx.send((i, process(i))).is_err() {
                            break;
                        }
                    });
                }
            });
            drop(tx);
        });

        let progress = super::progress::Progress::new(images.len() as u64, "images");
        let stdout = std::io::stdout();
        let mut out = stdout.lock();
        let mut waiting = BTreeMap::new();
        let mut due = 0;
        // Owning the receiver here means returning early drops it, which
        // stops the workers (their sends fail) instead of blocking them.
        for (i, outcome) in rx {
            waiting.insert(i, outcome);
            while let Some(outcome) = waiting.remove(&due) {
                let path = &images[due];
                due += 1;
                progress.inc();
                let written = progress.suspend(|| match outcome {
                    Outcome::Unreadable(line) => {
                        failed = true;
                        let _ = out.flush();
                        eprintln!("fibregrasp: {line}");
                        Ok(())
                    }
                    Outcome::Done(result, overlay_error) => {
                        let written = if args.json {
                            serde_json::to_writer(&mut out, &result)
                                .map_err(std::io::Error::from)
                                .and_then(|()| writeln!(out))
                        } else {
                            out.write_all(table(path, &result, args.explain).as_bytes())
                        };
                        if let Some(line) = overlay_error {
                            failed = true;
                            let _ = out.flush();
                            eprintln!("fibregrasp: {line}");
                        }
                        written
                    }
                });
                if let Err(e) = written.and_then(|()| out.flush()) {
                    // Stop the workers: nobody reads what is left.
                    next.store(usize::MAX / 2, Ordering::Relaxed);
                    if e.kind() == std::io::ErrorKind::BrokenPipe {
                        return Ok(());
                    }
                    return Err(anyhow::Error::from(e).context("writing the results"));
                }
            }
        }
        Ok(())
    })?;
    if failed {
        // Each image's error was printed among the results.
        return Err(Failure::Reported);
    }
    Ok(())
}

/// `DIR/<stem>.png` for every image; refuses when two images would share a
/// picture or a picture would overwrite an input.
fn overlay_paths(dir: &Path, images: &[PathBuf]) -> Result<Vec<PathBuf>, String> {
    let mut seen: HashMap<PathBuf, &Path> = HashMap::new();
    let inputs: Vec<Option<PathBuf>> = images.iter().map(|p| p.canonicalize().ok()).collect();
    let mut paths = Vec::with_capacity(images.len());
    for image in images {
        let stem = image
            .file_stem()
            .ok_or_else(|| format!("{} has no file name", image.display()))?;
        let mut name = stem.to_os_string();
        name.push(".png");
        let out = dir.join(name);
        if let Some(other) = seen.insert(out.clone(), image) {
            return Err(format!(
                "{} and {} would both be drawn to {}",
                other.display(),
                image.display(),
                out.display()
            ));
        }
        if let Ok(canonical) = out.canonicalize() {
            if inputs.iter().any(|p| p.as_ref() == Some(&canonical)) {
                return Err(format!(
                    "{} is an input image; choose another directory",
                    out.display()
                ));
            }
        }
        paths.push(out);
    }
    Ok(paths)
}

/// The readable form of one result; `explain`: the `why` column gives the
/// reason's sentence rather than its rule code.
fn table(path: &Path, r: &AnalysisResult, explain: bool) -> String {
    use std::fmt::Write as _;
    let mut s = String::new();
    let threshold = &r.params["threshold"];
    let _ = writeln!(
        s,
        "{}: {}x{} px, {} µm/px, threshold {}, {:.1} ms",
        path.display(),
        r.width,
        r.height,
        r.um_per_px,
        threshold,
        r.timing_ms.total
    );
    match &r.ring {
        Some(ring) => {
            let _ = writeln!(
                s,
                "  ring: centre ({:.1}, {:.1}) px, inner radius {:.1} px ({:.2} mm)",
                ring.center_px[0],
                ring.center_px[1],
                ring.inner_radius_px,
                ring.inner_radius_px * r.um_per_px / 1000.0
            );
        }
        None => s.push_str("  ring: none\n"),
    }
    if r.objects.is_empty() {
        s.push_str("  no objects\n\n");
        return s;
    }
    let _ = writeln!(
        s,
        "  {:>4}  {:<15}  {:>9}  {:>6}  {:>8}  {:>9}  {:<30}  why",
        "id", "status", "length mm", "curl", "width µm", "clear. mm", "grasp points (px)"
    );
    let num = |v: Option<f64>, scale: f64, prec: usize| {
        v.map_or("-".to_string(), |v| format!("{:.*}", prec, v * scale))
    };
    for o in &r.objects {
        let grasp = o.grasp.as_ref().map_or("-".to_string(), |g| {
            let [b, e] = g.points_px;
            format!("({:.1}, {:.1}) ({:.1}, {:.1})", b[0], b[1], e[0], e[1])
        });
        let why = o.reason.as_ref().map_or("-".to_string(), |r| {
            if explain {
                r.message.clone()
            } else {
                r.rule.as_str().to_string()
            }
        });
        let _ = writeln!(
            s,
            "  {:>4}  {:<15}  {:>9}  {:>6}  {:>8}  {:>9}  {:<30}  {}",
            o.id,
            o.status.as_str(),
            num(o.length_um, 1e-3, 2),
            num(o.curl, 1.0, 3),
            num(o.width_um, 1.0, 1),
            num(o.clearance_um, 1e-3, 2),
            grasp,
            why
        );
    }
    let graspable = r
        .objects
        .iter()
        .filter(|o| o.status == Status::Graspable)
        .count();
    let _ = writeln!(
        s,
        "  {} object{}, {} graspable\n",
        r.objects.len(),
        if r.objects.len() == 1 { "" } else { "s" },
        graspable
    );
    s
}

#[cfg(test)]
mod tests {
    use super::*;
    use fibregrasp::contract::{FibreObject, Grasp, Reason, Ring, Rule, Timing, SCHEMA};

    #[test]
    fn threshold_flag_accepts_levels_and_auto_only() {
        assert_eq!(parse_threshold("auto"), Ok(Threshold::Auto));
        assert_eq!(parse_threshold("60"), Ok(Threshold::Fixed(60)));
        for bad in ["0", "256", "-3", "otsu", ""] {
            assert!(parse_threshold(bad).is_err(), "{bad}");
        }
    }

    #[test]
    fn table_shows_every_column_and_dashes_for_missing_values() {
        let fibre = FibreObject {
            length_um: Some(2890.5),
            curl: Some(0.0431),
            clearance_um: Some(812.0),
            width_um: Some(38.5),
            grasp: Some(Grasp {
                points_px: [[160.0, 228.0], [290.0, 240.0]],
                span_um: 1436.0,
                axis_deg: 5.3,
                points_stage_um: None,
                table_rotation_deg: None,
            }),
            ..FibreObject::new(3, Status::Graspable, [0, 0, 10, 10], 40, vec![])
        };
        let why = Reason::new(
            Rule::FeretOverLMax,
            "Feret diameter 4.42 mm is more than l_max_um = 4000 µm".to_string(),
            Some(4420.0),
            Some(4000.0),
            vec![],
        );
        let cluster = FibreObject::decided(4, why, [0, 0, 10, 10], 40, vec![]);
        let r = AnalysisResult {
            schema: SCHEMA.to_string(),
            width: 2452,
            height: 2056,
            um_per_px: 11.0,
            params: serde_json::json!({ "threshold": 60 }),
            ring: Some(Ring {
                center_px: [1226.0, 1028.0],
                inner_radius_px: 727.0,
            }),
            objects: vec![fibre, cluster],
            timing_ms: Timing {
                total: 21.4,
                ..Default::default()
            },
            width_reference: None,
        };
        let t = table(Path::new("a.png"), &r, false);
        assert!(
            t.starts_with("a.png: 2452x2056 px, 11 µm/px, threshold 60, 21.4 ms\n"),
            "{t}"
        );
        assert!(t.contains("inner radius 727.0 px (8.00 mm)"), "{t}");
        let row3 = t
            .lines()
            .find(|l| l.trim_start().starts_with("3 "))
            .unwrap();
        for cell in [
            "graspable",
            "2.89",
            "0.043",
            "38.5",
            "0.81",
            "(160.0, 228.0) (290.0, 240.0)",
        ] {
            assert!(row3.contains(cell), "{cell} missing: {row3}");
        }
        let row4 = t
            .lines()
            .find(|l| l.trim_start().starts_with("4 "))
            .unwrap();
        assert!(row4.contains("too_long"), "{row4}");
        assert!(row4.trim_end().ends_with("  feret_over_l_max"), "{row4}");
        assert_eq!(row4.matches(" -").count(), 5, "{row4}");
        assert!(t.contains("2 objects, 1 graspable"), "{t}");
        // An object without a reason (made by hand) shows a dash.
        assert!(row3.trim_end().ends_with(" -"), "{row3}");
        let explained = table(Path::new("a.png"), &r, true);
        let row4 = explained
            .lines()
            .find(|l| l.trim_start().starts_with("4 "))
            .unwrap();
        assert!(
            row4.ends_with("Feret diameter 4.42 mm is more than l_max_um = 4000 µm"),
            "{row4}"
        );
    }
}
