//! `report.html`: the experiment record as one self-contained page — the
//! outcomes, the population of the tested fibres, and plots drawn by
//! `plotters` as SVG inlined in the page (no script, no style sheet, no
//! font fetched: it opens with no network).
//!
//! The plots: the length and curl distributions by outcome, the success
//! rate (share lifted) against length, curl index and kink index, and
//! where on the stage the grasps were (the middle of B and E, in stage µm
//! when the attempts were calibrated, else in pixels).

use std::fmt::Write;

use plotters::prelude::*;

use super::csv::fibres;
use crate::analysis::morphology::population::{population, FibreSummary, PopulationRule};
use crate::attempt::{Finished, Outcome};
use crate::pairs::PairAttempt;

/// Width and height of every plot (px).
const PLOT: (u32, u32) = (640, 360);

/// The colour of an outcome in the plots.
fn colour(o: Outcome) -> RGBColor {
    match o {
        Outcome::Lifted => RGBColor(0, 140, 60),
        Outcome::NotLifted => RGBColor(200, 30, 30),
        Outcome::Moved => RGBColor(30, 80, 200),
        Outcome::TimedOut => RGBColor(90, 90, 90),
        Outcome::Interrupted => RGBColor(200, 140, 0),
    }
}

/// Text made safe inside HTML.
fn escape(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
}

/// The page of `attempts` (the logs' names in `sources`, for the title).
pub fn report_html(attempts: &[Finished], sources: &[String]) -> String {
    report_page(attempts, &[], sources)
}

/// The page of `attempts` and, when there are any, of the pair attempts
/// `pairs` (the logs' names in `sources`, for the title).
pub fn report_page(attempts: &[Finished], pairs: &[PairAttempt], sources: &[String]) -> String {
    let mut h = String::new();
    let _ = write!(
        h,
        "<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\">\
         <title>fibregrasp: experiment record</title></head>\n\
         <body style=\"font-family: sans-serif; max-width: 60em; margin: 1em auto\">\n\
         <h1>Experiment record</h1>\n<p>From {}.</p>\n",
        escape(&sources.join(", "))
    );
    // The outcomes.
    let _ = write!(
        h,
        "<h2>Attempts</h2>\n<table id=\"outcomes\" border=\"1\" cellpadding=\"4\">\
         <tr><th>outcome</th><th>attempts</th></tr>\n"
    );
    for o in Outcome::ALL {
        let n = attempts.iter().filter(|f| f.outcome == o).count();
        let _ = writeln!(h, "<tr><td>{}</td><td>{n}</td></tr>", o.as_str());
    }
    let _ = writeln!(
        h,
        "<tr><td>all</td><td>{}</td></tr></table>",
        attempts.len()
    );
    // The population of the fibres tested, each once.
    let by = fibres(attempts);
    let summaries: Vec<FibreSummary> = by
        .values()
        .filter_map(|fs| fs[0].before.morphology.as_ref().map(FibreSummary::from))
        .collect();
    let p = population(&summaries, &PopulationRule::default());
    let o = |v: Option<f64>, d: usize| v.map_or("–".to_string(), |v| format!("{v:.d$}"));
    let _ = write!(
        h,
        "<h2>The fibres tested</h2>\n<p>Each fibre (track) once, as it lay before its first \
         attempt; {} fibres, {} with a morphology. Lower length cut-off {} µm (TAPPI T 232), \
         fines below {} µm.</p>\n<table id=\"population\" border=\"1\" cellpadding=\"4\">\n\
         <tr><td>N</td><td>{}</td></tr>\n<tr><td>L_n = Σl/N (µm)</td><td>{}</td></tr>\n\
         <tr><td>L_l = Σl²/Σl (µm)</td><td>{}</td></tr>\n<tr><td>fines share</td><td>{}</td></tr>\n\
         <tr><td>mean curl index</td><td>{}</td></tr>\n\
         <tr><td>mean kink index (per mm)</td><td>{}</td></tr>\n\
         <tr><td>width median, p10–p90 (µm)</td><td>{}</td></tr>\n</table>\n",
        by.len(),
        summaries.len(),
        p.rule.lower_cut_off_um,
        p.rule.fines_below_um,
        p.counted,
        o(p.l_n_um, 1),
        o(p.l_l_um, 1),
        o(p.fines_share, 3),
        o(p.curl_index_mean, 4),
        o(p.kink_index_mean_per_mm, 3),
        p.width_um.map_or("–".to_string(), |w| format!(
            "{:.1}, {:.1}–{:.1}",
            w.median, w.p10, w.p90
        )),
    );
    // The plots.
    let length = |f: &Finished| f.before.morphology.as_ref().map(|m| m.contour_um);
    let curl = |f: &Finished| f.before.morphology.as_ref().map(|m| m.curl_index);
    let kink = |f: &Finished| f.before.morphology.as_ref().map(|m| m.kink_index_per_mm);
    let _ = writeln!(h, "<h2>Distributions by outcome</h2>");
    h.push_str(&figure(distribution(attempts, "length (µm)", &length)));
    h.push_str(&figure(distribution(attempts, "curl index", &curl)));
    let _ = writeln!(h, "<h2>Success rate</h2>");
    h.push_str(&figure(success(attempts, "length (µm)", &length)));
    h.push_str(&figure(success(attempts, "curl index", &curl)));
    h.push_str(&figure(success(attempts, "kink index (per mm)", &kink)));
    let _ = writeln!(h, "<h2>Where the grasps were</h2>");
    h.push_str(&figure(positions(attempts)));
    if !pairs.is_empty() {
        h.push_str(&super::pairs::pairs_section(pairs));
    }
    h.push_str("</body></html>\n");
    h
}

/// A plot in the page, or why it could not be drawn.
fn figure(svg: Result<String, String>) -> String {
    match svg {
        Ok(s) => format!("<figure>{s}</figure>\n"),
        Err(e) => format!("<p>(plot not drawn: {})</p>\n", escape(&e)),
    }
}

/// Bins of the values of `value` over `attempts`: (lower edge, width, count).
fn bins(values: &[f64]) -> Option<(f64, f64, usize)> {
    let lo = values.iter().copied().fold(f64::INFINITY, f64::min);
    let hi = values.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    if !lo.is_finite() || !hi.is_finite() {
        return None;
    }
    let n = ((values.len() as f64).sqrt().ceil() as usize).clamp(1, 20);
    let w = if hi > lo { (hi - lo) / n as f64 } else { 1.0 };
    Some((lo, w, n))
}

/// The bin of `v` among `n` bins of width `w` from `lo`.
fn bin_of(v: f64, lo: f64, w: f64, n: usize) -> usize {
    (((v - lo) / w).floor().max(0.0) as usize).min(n - 1)
}

type Value<'a> = &'a dyn Fn(&Finished) -> Option<f64>;

/// Histograms of `value` by outcome, as lines over the same bins.
fn distribution(attempts: &[Finished], label: &str, value: Value) -> Result<String, String> {
    let all: Vec<f64> = attempts.iter().filter_map(value).collect();
    let Some((lo, w, n)) = bins(&all) else {
        return Err(format!("no attempt has a {label}"));
    };
    let mut counts = vec![[0usize; Outcome::ALL.len()]; n];
    for f in attempts {
        if let Some(v) = value(f) {
            let k = Outcome::ALL
                .iter()
                .position(|&o| o == f.outcome)
                .unwrap_or(0);
            counts[bin_of(v, lo, w, n)][k] += 1;
        }
    }
    let top = counts.iter().flatten().copied().max().unwrap_or(1).max(1);
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, PLOT).into_drawing_area();
        root.fill(&WHITE).map_err(|e| e.to_string())?;
        let mut chart = ChartBuilder::on(&root)
            .caption(format!("{label} by outcome"), ("sans-serif", 18))
            .margin(10)
            .x_label_area_size(35)
            .y_label_area_size(45)
            .build_cartesian_2d(lo..lo + w * n as f64, 0usize..top + 1)
            .map_err(|e| e.to_string())?;
        chart
            .configure_mesh()
            .x_desc(label)
            .y_desc("attempts")
            .draw()
            .map_err(|e| e.to_string())?;
        for (k, o) in Outcome::ALL.iter().enumerate() {
            if counts.iter().all(|c| c[k] == 0) {
                continue;
            }
            let c = colour(*o);
            let pts = counts
                .iter()
                .enumerate()
                .flat_map(|(i, row)| {
                    let x = lo + w * i as f64;
                    [(x, row[k]), (x + w, row[k])]
                })
                .collect::<Vec<_>>();
            chart
                .draw_series(LineSeries::new(pts, c.stroke_width(2)))
                .map_err(|e| e.to_string())?
                .label(o.as_str())
                .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], c));
        }
        chart
            .configure_series_labels()
            .background_style(WHITE.mix(0.8))
            .border_style(BLACK)
            .draw()
            .map_err(|e| e.to_string())?;
        root.present().map_err(|e| e.to_string())?;
    }
    Ok(svg)
}

/// The share of attempts lifted in each bin of `value`.
fn success(attempts: &[Finished], label: &str, value: Value) -> Result<String, String> {
    let all: Vec<f64> = attempts.iter().filter_map(value).collect();
    let Some((lo, w, n)) = bins(&all) else {
        return Err(format!("no attempt has a {label}"));
    };
    let mut tried = vec![(0usize, 0usize); n];
    for f in attempts {
        if let Some(v) = value(f) {
            let b = &mut tried[bin_of(v, lo, w, n)];
            b.0 += 1;
            b.1 += (f.outcome == Outcome::Lifted) as usize;
        }
    }
    let pts: Vec<(f64, f64)> = tried
        .iter()
        .enumerate()
        .filter(|(_, t)| t.0 > 0)
        .map(|(i, t)| (lo + w * (i as f64 + 0.5), t.1 as f64 / t.0 as f64))
        .collect();
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, PLOT).into_drawing_area();
        root.fill(&WHITE).map_err(|e| e.to_string())?;
        let mut chart = ChartBuilder::on(&root)
            .caption(format!("share lifted against {label}"), ("sans-serif", 18))
            .margin(10)
            .x_label_area_size(35)
            .y_label_area_size(45)
            .build_cartesian_2d(lo..lo + w * n as f64, 0.0..1.05)
            .map_err(|e| e.to_string())?;
        chart
            .configure_mesh()
            .x_desc(label)
            .y_desc("share lifted")
            .draw()
            .map_err(|e| e.to_string())?;
        let c = colour(Outcome::Lifted);
        chart
            .draw_series(LineSeries::new(pts.clone(), c.stroke_width(2)))
            .map_err(|e| e.to_string())?;
        chart
            .draw_series(pts.iter().map(|&p| Circle::new(p, 4, c.filled())))
            .map_err(|e| e.to_string())?;
        root.present().map_err(|e| e.to_string())?;
    }
    Ok(svg)
}

/// The grasps' middles on the stage (µm; pixels for attempts without a
/// calibration), coloured by outcome.
fn positions(attempts: &[Finished]) -> Result<String, String> {
    let staged = attempts.iter().any(|f| {
        f.before
            .grasp
            .as_ref()
            .is_some_and(|g| g.points_stage_um.is_some())
    });
    let at: Vec<(f64, f64, Outcome)> = attempts
        .iter()
        .filter_map(|f| {
            let g = f.before.grasp.as_ref()?;
            let p = if staged {
                g.points_stage_um?
            } else {
                g.points_px
            };
            Some((
                (p[0][0] + p[1][0]) / 2.0,
                (p[0][1] + p[1][1]) / 2.0,
                f.outcome,
            ))
        })
        .collect();
    if at.is_empty() {
        return Err("no attempt has grasp points".into());
    }
    let range = |k: usize| {
        let v = at.iter().map(|p| if k == 0 { p.0 } else { p.1 });
        let (lo, hi) = v.fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), x| {
            (a.min(x), b.max(x))
        });
        let pad = ((hi - lo) * 0.05).max(1.0);
        lo - pad..hi + pad
    };
    let unit = if staged { "stage µm" } else { "image px" };
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, PLOT).into_drawing_area();
        root.fill(&WHITE).map_err(|e| e.to_string())?;
        let mut chart = ChartBuilder::on(&root)
            .caption(format!("grasps ({unit})"), ("sans-serif", 18))
            .margin(10)
            .x_label_area_size(35)
            .y_label_area_size(55)
            .build_cartesian_2d(range(0), range(1))
            .map_err(|e| e.to_string())?;
        chart
            .configure_mesh()
            .x_desc(format!("x ({unit})"))
            .y_desc(format!("y ({unit})"))
            .draw()
            .map_err(|e| e.to_string())?;
        for o in Outcome::ALL {
            let c = colour(o);
            let pts: Vec<(f64, f64)> = at.iter().filter(|p| p.2 == o).map(|p| (p.0, p.1)).collect();
            if pts.is_empty() {
                continue;
            }
            chart
                .draw_series(pts.iter().map(|&p| Circle::new(p, 4, c.filled())))
                .map_err(|e| e.to_string())?
                .label(o.as_str())
                .legend(move |(x, y)| Circle::new((x + 10, y), 4, c.filled()));
        }
        chart
            .configure_series_labels()
            .background_style(WHITE.mix(0.8))
            .border_style(BLACK)
            .draw()
            .map_err(|e| e.to_string())?;
        root.present().map_err(|e| e.to_string())?;
    }
    Ok(svg)
}
