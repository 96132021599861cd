//! `fibregrasp calibrate`: measures `[calibration] px_to_stage_um` against a
//! running service while the stage is jogged to known positions.
//!
//! For each position (from `--positions FILE` or typed), the stage is moved
//! (by the operator, who presses Enter; or, with `--jog-sim`, by the
//! simulated stage's `sim_jog`), then the results after the move are read
//! until `--frames` consecutive ones agree (the position has settled); each
//! fibre's point is its mean over them. The fibres are followed from
//! position to position by the shift they agree on, and the linear part of
//! the map is fitted to them all ([`fibregrasp::calibration::fit`]). The
//! report goes to standard output as TOML comments followed by the
//! `[calibration]` section, so it can be pasted (or redirected) into the
//! configuration; prompts and progress go to standard error. A residual over
//! `--tolerance-um` is a warning on both, and exit status 1.

use std::collections::VecDeque;
use std::fmt::Write as _;
use std::io::BufRead;
use std::path::PathBuf;
use std::time::{Duration, Instant};

use fibregrasp::calibration::fit::{self, Residual, Sighting, StageFit};
use fibregrasp::calibration::follow::Catalogue;
use fibregrasp::calibration::positions::{self, parse_line};
use fibregrasp::calibration::settle::{fibres_of, steady, FibreSeen};
use fibregrasp::contract::AnalysisResult;
use serde_json::json;

use super::{CliResult, Failure};

mod link;

use link::Link;

/// A sighting whose weighted residual is over this many times the typical
/// one is left out of the fit (and named in the report).
const LEAVE_OUT_FACTOR: f64 = 5.0;

/// Arguments of `fibregrasp calibrate`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// The service's address (or from `FIBREGRASP_ADDR`).
    #[arg(long, env = "FIBREGRASP_ADDR", default_value = "127.0.0.1:7878")]
    pub addr: String,
    /// The stage positions, one `x y` (µm) per line, `#` for comments;
    /// without it they are typed, one per move.
    #[arg(long, value_name = "FILE")]
    pub positions: Option<PathBuf>,
    /// Move the simulated stage to each position (`sim_jog`) instead of
    /// asking the operator: for a service on the simulated camera.
    #[arg(long)]
    pub jog_sim: bool,
    /// Largest residual allowed at a position (µm, root mean square over
    /// its fibres); over it the calibration is reported and exits 1.
    #[arg(long, default_value_t = 10.0, value_name = "UM")]
    pub tolerance_um: f64,
    /// Consecutive results after a move that must agree before a position
    /// counts as settled; each fibre's point is its mean over them.
    #[arg(long, default_value_t = 3, value_name = "N")]
    pub frames: usize,
    /// How far (px) a fibre's point may stray from its mean over those
    /// results and still count as still.
    #[arg(long, default_value_t = 1.0, value_name = "PX")]
    pub settle_px: f64,
    /// How far (px) a fibre may be from where the scene's shift puts it and
    /// still be the same fibre.
    #[arg(long, default_value_t = 5.0, value_name = "PX")]
    pub match_px: f64,
    /// How long to wait for a position to settle (s).
    #[arg(long, default_value_t = 60.0, value_name = "S")]
    pub timeout_s: f64,
    /// A pixel whose stage coordinates are known (`x,y`), to fix the map's
    /// offset; with --origin-stage-um. Default: the image's centre.
    #[arg(
        long,
        value_name = "X,Y",
        allow_hyphen_values = true,
        requires = "origin_stage_um"
    )]
    pub origin_px: Option<String>,
    /// The stage coordinates (µm, `x,y`) of --origin-px. Default: the first
    /// position.
    #[arg(
        long,
        value_name = "U,V",
        allow_hyphen_values = true,
        requires = "origin_px"
    )]
    pub origin_stage_um: Option<String>,
    /// The server's shared token (`[server] token`), if it has one (or
    /// from `FIBREGRASP_TOKEN`, which keeps it out of `ps`).
    #[arg(long, env = "FIBREGRASP_TOKEN", hide_env_values = true)]
    pub token: Option<String>,
}

/// Reads `x,y` of option `name`.
fn pair(name: &str, text: &str) -> Result<[f64; 2], Failure> {
    let numbers: Vec<f64> = text
        .split(|c: char| c == ',' || c.is_whitespace())
        .filter(|f| !f.is_empty())
        .map(|f| f.parse::<f64>().ok().filter(|v| v.is_finite()))
        .collect::<Option<_>>()
        .unwrap_or_default();
    match numbers[..] {
        [x, y] => Ok([x, y]),
        _ => Err(Failure::usage(format!(
            "{name}: expected two finite numbers `x,y`, got `{text}`"
        ))),
    }
}

/// Smallest shift of the scene (px) that counts as a move.
const MOVED_PX: f64 = 0.5;

/// One position, measured.
struct Measured {
    /// The stage position (µm).
    stage_um: [f64; 2],
    /// The steady fibres' mean points.
    fibres: Vec<FibreSeen>,
    /// The results they are the mean of (first and last `seq`).
    seqs: (u64, u64),
    /// Each fibre's number in the catalogue (the same at every position).
    ids: Vec<usize>,
}

impl Measured {
    /// Fibre `id` as the operator sees it here: its `track_id` if it has one.
    fn label(&self, id: usize) -> String {
        let seen = self.ids.iter().position(|&k| k == id);
        match seen.and_then(|i| self.fibres[i].track_id) {
            Some(t) => format!("fibre {} (T{t})", id + 1),
            None => format!("fibre {}", id + 1),
        }
    }
}

/// What the results say of the image, from the first one read.
#[derive(Clone, Copy)]
struct ImageInfo {
    width: u32,
    height: u32,
    um_per_px: f64,
}

/// Runs the subcommand.
pub fn run(args: Args) -> CliResult {
    check_args(&args)?;
    let origin = match (&args.origin_px, &args.origin_stage_um) {
        (Some(p), Some(s)) => Some((pair("--origin-px", p)?, pair("--origin-stage-um", s)?)),
        _ => None,
    };
    let planned = match &args.positions {
        Some(path) => Some(positions::load(path).map_err(Failure::usage)?),
        None => None,
    };
    let mut link = Link::open(&args.addr, args.token.clone())?;
    // The simulated stage goes back to where it stood before the first
    // jog, however the calibration ends, so that the demo goes on as it was.
    let mut home = None;
    let outcome = calibrate(&mut link, &args, origin, planned.as_deref(), &mut home);
    if let Some(home) = home {
        match jog(&mut link, home) {
            Ok(_) => eprintln!(
                "the simulated stage is back at ({}, {}) µm, where it started",
                home[0], home[1]
            ),
            Err(Failure::Failed(e) | Failure::Usage(e)) => eprintln!(
                "fibregrasp: warning: the simulated stage could not be put back at ({}, {}) µm: {e}",
                home[0], home[1]
            ),
            Err(_) => {}
        }
    }
    outcome
}

/// The positions measured, the fit and its report; `home` is set to where
/// the simulated stage stood before its first jog.
fn calibrate(
    link: &mut Link,
    args: &Args,
    origin: Option<([f64; 2], [f64; 2])>,
    planned: Option<&[[f64; 2]]>,
    home: &mut Option<[f64; 2]>,
) -> CliResult {
    let stdin = std::io::stdin();
    let mut input = stdin.lock();
    let mut measured: Vec<Measured> = Vec::new();
    let mut info: Option<ImageInfo> = None;
    let mut catalogue = Catalogue::new();
    let mut sightings: Vec<Sighting> = Vec::new();
    loop {
        let j = measured.len();
        let Some(stage_um) = next_position(args, planned, j, &mut input)? else {
            break;
        };
        let after_seq = if args.jog_sim {
            let (seq, from) = jog(link, stage_um)?;
            home.get_or_insert(from);
            seq
        } else {
            latest_seq(link)?.map_or(0, |s| s + 1)
        };
        let (m, image) = settle(link, args, stage_um, after_seq, j)?;
        info.get_or_insert(image);
        let followed = catalogue.follow(&m.fibres, args.match_px).map_err(|e| {
            anyhow::anyhow!(
                "position {} ({}, {}) µm: {e}",
                j + 1,
                stage_um[0],
                stage_um[1]
            )
        })?;
        eprintln!(
            "position {}: ({}, {}) µm, {} fibres still over {} results (seq {}-{}), the scene \
             moved ({:.1}, {:.1}) px from the first position, {} fibres known again",
            j + 1,
            stage_um[0],
            stage_um[1],
            m.fibres.len(),
            args.frames,
            m.seqs.0,
            m.seqs.1,
            followed.shift_px[0],
            followed.shift_px[1],
            followed.matched
        );
        if let Some(first) = measured.first() {
            check_moved(
                first.stage_um,
                stage_um,
                followed.shift_px,
                image.um_per_px,
                j,
            )?;
        }
        for (f, &k) in m.fibres.iter().zip(&followed.fibre) {
            sightings.push(Sighting {
                weight: f.weight(),
                ..Sighting::new(k, j, f.px)
            });
        }
        measured.push(Measured {
            ids: followed.fibre,
            ..m
        });
    }
    let stage: Vec<[f64; 2]> = measured.iter().map(|m| m.stage_um).collect();
    positions::check_spread(&stage).map_err(Failure::usage)?;
    let info = info.expect("three positions measured");
    let (fitted, left_out) =
        fit::fit_leaving_out(&stage, &sightings, LEAVE_OUT_FACTOR).map_err(anyhow::Error::from)?;
    let (origin_px, origin_um, default_origin) = match origin {
        Some((p, s)) => (p, s, false),
        None => (
            [
                (info.width as f64 - 1.0) / 2.0,
                (info.height as f64 - 1.0) / 2.0,
            ],
            stage[0],
            true,
        ),
    };
    let over = report(
        &fitted,
        &left_out,
        &measured,
        &catalogue,
        info,
        (origin_px, origin_um, default_origin),
        args.tolerance_um,
    );
    if over.is_empty() {
        Ok(())
    } else {
        for w in over {
            eprintln!("fibregrasp: warning: {w}");
        }
        Err(Failure::Reported)
    }
}

/// Whether the scene moved as a stage move from `from` to `to` (µm) should
/// move it: not at all is a failure (the stage was not moved, or the fibres
/// are not on it); by a scale far from the analysis' `um_per_px`, a warning.
fn check_moved(
    from: [f64; 2],
    to: [f64; 2],
    shift_px: [f64; 2],
    um_per_px: f64,
    j: usize,
) -> Result<(), Failure> {
    let moved_um = (to[0] - from[0]).hypot(to[1] - from[1]);
    let moved_px = shift_px[0].hypot(shift_px[1]);
    if moved_um == 0.0 {
        return Ok(());
    }
    if moved_px < MOVED_PX {
        return Err(Failure::Failed(anyhow::anyhow!(
            "position {}: the stage was to move {moved_um:.0} µm from the first position, \
             but the scene moved {moved_px:.2} px: was the stage moved (and are the fibres on it)?",
            j + 1
        )));
    }
    let scale = moved_um / moved_px;
    if !(0.5..=2.0).contains(&(scale / um_per_px)) {
        eprintln!(
            "fibregrasp: warning: position {}: {moved_um:.0} µm moved the scene {moved_px:.1} px, \
             {scale:.2} µm/px, far from the analysis' um_per_px = {um_per_px}: is the position right?",
            j + 1
        );
    }
    Ok(())
}

/// Refuses options out of range before anything is asked.
fn check_args(args: &Args) -> Result<(), Failure> {
    let positive = |name: &str, v: f64| {
        if v.is_finite() && v > 0.0 {
            Ok(())
        } else {
            Err(Failure::usage(format!(
                "{name} must be a positive number, got {v}"
            )))
        }
    };
    positive("--tolerance-um", args.tolerance_um)?;
    positive("--settle-px", args.settle_px)?;
    positive("--match-px", args.match_px)?;
    positive("--timeout-s", args.timeout_s)?;
    if !(1..=100).contains(&args.frames) {
        return Err(Failure::usage(format!(
            "--frames must be within 1..=100, got {}",
            args.frames
        )));
    }
    Ok(())
}

/// The next position (the `j`-th, from 0): from the file (the operator
/// moves the stage there and presses Enter, unless the simulated stage is
/// jogged), or typed. `None` when there are no more.
fn next_position(
    args: &Args,
    planned: Option<&[[f64; 2]]>,
    j: usize,
    input: &mut impl BufRead,
) -> Result<Option<[f64; 2]>, Failure> {
    if let Some(list) = planned {
        let Some(&p) = list.get(j) else {
            return Ok(None);
        };
        if !args.jog_sim {
            eprint!(
                "position {}/{}: move the stage to ({}, {}) µm, then press Enter: ",
                j + 1,
                list.len(),
                p[0],
                p[1]
            );
            let mut line = String::new();
            if input.read_line(&mut line)? == 0 {
                return Err(Failure::Failed(anyhow::anyhow!(
                    "standard input ended before position {} was confirmed",
                    j + 1
                )));
            }
        }
        return Ok(Some(p));
    }
    loop {
        eprint!(
            "position {}: move the stage, then type where it stands (`x y` in µm) and Enter{}: ",
            j + 1,
            if j >= 3 { "; an empty line ends" } else { "" }
        );
        let mut line = String::new();
        if input.read_line(&mut line)? == 0 {
            eprintln!();
            return Ok(None);
        }
        match parse_line(&line) {
            Ok(Some(p)) => return Ok(Some(p)),
            Ok(None) if j >= 3 => return Ok(None),
            Ok(None) => eprintln!("at least three positions are needed"),
            Err(e) => eprintln!("{e}"),
        }
    }
}

/// Moves the simulated stage: the first result that shows it moved, and
/// where it stood before.
fn jog(link: &mut Link, to: [f64; 2]) -> Result<(u64, [f64; 2]), Failure> {
    match link.ask(json!({"cmd": "sim_jog", "position_stage_um": to}))? {
        Ok(a) => {
            let seq = a["shown_from_seq"].as_u64();
            let from = serde_json::from_value::<[f64; 2]>(a["from_stage_um"].clone()).ok();
            seq.zip(from).ok_or_else(|| {
                Failure::Failed(anyhow::anyhow!(
                    "sim_jog's answer has no shown_from_seq or from_stage_um: {a}"
                ))
            })
        }
        Err(r) => Err(Failure::Failed(anyhow::anyhow!(
            "--jog-sim: the service refused sim_jog ({}): {}",
            r.code,
            r.message
        ))),
    }
}

/// The latest result's `seq`, `None` before the first.
fn latest_seq(link: &mut Link) -> Result<Option<u64>, Failure> {
    match link.ask(json!({"cmd": "status"}))? {
        Ok(s) => Ok(s["latest"]["seq"].as_u64()),
        Err(r) => Err(refused("status", r)),
    }
}

fn refused(what: &str, r: link::Refusal) -> Failure {
    Failure::Failed(anyhow::anyhow!(
        "the service refused `{what}` ({}): {}",
        r.code,
        r.message
    ))
}

/// Reads results from `after_seq` on until `--frames` consecutive ones agree.
fn settle(
    link: &mut Link,
    args: &Args,
    stage_um: [f64; 2],
    after_seq: u64,
    j: usize,
) -> Result<(Measured, ImageInfo), Failure> {
    let deadline = Instant::now() + Duration::from_secs_f64(args.timeout_s);
    let mut window: VecDeque<(u64, Vec<FibreSeen>)> = VecDeque::new();
    let mut next = after_seq;
    let mut last = (0, 0);
    loop {
        if Instant::now() > deadline {
            return Err(Failure::Failed(anyhow::anyhow!(
                "position {} ({}, {}) µm did not settle in {} s: {} of {} fibres kept still \
                 (within --settle-px {}) over {} results; is the stage or the scene still moving?",
                j + 1,
                stage_um[0],
                stage_um[1],
                args.timeout_s,
                last.0,
                last.1,
                args.settle_px,
                args.frames
            )));
        }
        let doc = match link.ask(json!({"cmd": "latest", "min_seq": next}))? {
            Ok(d) => d,
            Err(r) if r.code == "timeout" || r.code == "no_result" => continue,
            Err(r) => return Err(refused("latest", r)),
        };
        let seq = doc["frame"]["seq"].as_u64().unwrap_or(next);
        next = seq + 1;
        let result: AnalysisResult = serde_json::from_value(doc)
            .map_err(|e| anyhow::anyhow!("a result that is not of the result contract: {e}"))?;
        let image = ImageInfo {
            width: result.width,
            height: result.height,
            um_per_px: result.um_per_px,
        };
        window.push_back((seq, fibres_of(&result)));
        if window.len() > args.frames {
            window.pop_front();
        }
        if window.len() < args.frames {
            continue;
        }
        let frames: Vec<Vec<FibreSeen>> = window.iter().map(|(_, f)| f.clone()).collect();
        match steady(&frames, args.settle_px) {
            Ok(fibres) => {
                let seqs = (window[0].0, seq);
                return Ok((
                    Measured {
                        stage_um,
                        fibres,
                        seqs,
                        ids: Vec::new(),
                    },
                    image,
                ));
            }
            Err(counts) => last = counts,
        }
    }
}

/// Prints the report and the section; returns the warnings (residuals over
/// the tolerance).
fn report(
    f: &StageFit,
    left_out: &[Residual],
    measured: &[Measured],
    catalogue: &Catalogue,
    info: ImageInfo,
    (origin_px, origin_um, default_origin): ([f64; 2], [f64; 2], bool),
    tolerance_um: f64,
) -> Vec<String> {
    let mut out = String::new();
    let by = f.by_position();
    let used = f.residuals.len();
    let _ = writeln!(
        out,
        "# fibregrasp calibrate: {} positions, {} fibres followed, {used} sightings fitted, \
         {} left out",
        measured.len(),
        catalogue.len(),
        left_out.len()
    );
    let _ = writeln!(
        out,
        "# position  stage_um              fibres  rms_um  max_um"
    );
    let mut warnings = Vec::new();
    for (m, p) in measured.iter().zip(&by) {
        let max = p.max.map_or("-".to_string(), |(v, _)| format!("{v:.2}"));
        let _ = writeln!(
            out,
            "# {:>8}  {:<20}  {:>6}  {:>6.2}  {:>6}",
            p.position + 1,
            format!("({}, {})", m.stage_um[0], m.stage_um[1]),
            p.fibres,
            p.rms_um,
            max
        );
        if p.rms_um > tolerance_um {
            warnings.push(format!(
                "position {} ({}, {}) µm: residual {:.2} µm (rms over {} fibres) is over \
                 --tolerance-um {tolerance_um}",
                p.position + 1,
                m.stage_um[0],
                m.stage_um[1],
                p.rms_um,
                p.fibres
            ));
        }
        if p.fibres == 0 {
            warnings.push(format!(
                "position {}: none of its fibres was seen at another position",
                p.position + 1
            ));
        }
    }
    for r in left_out {
        let _ = writeln!(
            out,
            "# left out: {} at position {}, {:.1} µm ({:.2} px weighted) from where the \
             fit puts it: over {LEAVE_OUT_FACTOR} times the typical",
            measured[r.position].label(r.fibre),
            r.position + 1,
            r.um[0].hypot(r.um[1]),
            r.weighted_px
        );
    }
    let scale = f.scale_um_per_px();
    let [sx, sy] = f.axis_scales_um();
    let _ = writeln!(
        out,
        "# scale |det A|^(1/2) = {scale:.4} µm/px (the results' um_per_px is {}, {:+.2}% off); \
         per pixel along image x {sx:.4} µm, along y {sy:.4} µm, axes at {:.3}°",
        info.um_per_px,
        100.0 * (info.um_per_px - scale) / scale,
        f.axes_angle_deg()
    );
    let _ = writeln!(
        out,
        "# {}; the image's +x axis points {:.3}° from the stage's +X towards +Y",
        if f.mirrored() {
            "mirrored (det A < 0): the stage's +Y runs up the image while rows count down"
        } else {
            "not mirrored (det A > 0): the stage's +Y runs down the image, as rows do"
        },
        f.x_axis_deg()
    );
    let _ = writeln!(
        out,
        "# offset: pixel ({}, {}) is stage ({}, {}) µm{}",
        origin_px[0],
        origin_px[1],
        origin_um[0],
        origin_um[1],
        if default_origin {
            " (default: the image's centre is the first position; --origin-px and \
             --origin-stage-um name a known point instead)"
        } else {
            ""
        }
    );
    for w in &warnings {
        let _ = writeln!(out, "# WARNING: {w}");
    }
    let m = f.px_to_stage_um(origin_px, origin_um);
    let _ = writeln!(out, "[calibration]");
    let _ = writeln!(
        out,
        "px_to_stage_um = [[{:.6}, {:.6}, {:.3}], [{:.6}, {:.6}, {:.3}]]",
        m[0][0], m[0][1], m[0][2], m[1][0], m[1][1], m[1][2]
    );
    print!("{out}");
    warnings
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_point_option_takes_two_finite_numbers() {
        assert_eq!(
            pair("--origin-px", "1225.5,1027.5").ok(),
            Some([1225.5, 1027.5])
        );
        assert_eq!(
            pair("--origin-stage-um", "-100, 50").ok(),
            Some([-100.0, 50.0])
        );
        for bad in ["3", "1,2,3", "x,1", "nan,0", ""] {
            let Err(Failure::Usage(e)) = pair("--origin-px", bad) else {
                panic!("{bad:?} was taken");
            };
            assert!(e.to_string().starts_with("--origin-px: "), "{e}");
        }
    }

    #[test]
    fn a_scene_that_did_not_move_with_the_stage_is_an_error() {
        assert!(check_moved([0.0, 0.0], [1500.0, 0.0], [136.4, 0.0], 11.0, 1).is_ok());
        assert!(check_moved([0.0, 0.0], [0.0, 0.0], [0.0, 0.0], 11.0, 1).is_ok());
        let Err(Failure::Failed(e)) = check_moved([0.0, 0.0], [1500.0, 0.0], [0.1, 0.0], 11.0, 1)
        else {
            panic!("a still scene passed");
        };
        assert!(
            e.to_string().contains("position 2") && e.to_string().contains("1500 µm"),
            "{e}"
        );
    }
}
