//! The two tables of the experiment record, as CSV (RFC 4180: a header
//! row, commas, no field needs quoting): `attempts.csv`, one row per
//! attempt, and `fibres.csv`, each tested fibre once, as it lay before its
//! first attempt. An empty field is a value that does not apply (no
//! grasp, no morphology, no calibration).

use std::collections::BTreeMap;
use std::fmt::Write;

use crate::attempt::{Finished, Outcome};
use crate::contract::Morphology;

/// The columns of `attempts.csv` before the morphology's.
pub const ATTEMPT_COLUMNS: [&str; 16] = [
    "attempt",
    "track_id",
    "outcome",
    "begin_unix_ms",
    "end_unix_ms",
    "seq_before",
    "status_before",
    "length_um",
    "b_x_px",
    "b_y_px",
    "e_x_px",
    "e_y_px",
    "b_x_stage_um",
    "b_y_stage_um",
    "e_x_stage_um",
    "e_y_stage_um",
];

/// The columns of `fibres.csv` before the morphology's.
pub const FIBRE_COLUMNS: [&str; 4] = ["track_id", "attempts", "lifted", "first_attempt"];

/// The morphology's columns, last in both tables.
pub const MORPHOLOGY_COLUMNS: [&str; 13] = [
    "contour_um",
    "projected_um",
    "curl_index",
    "shape_factor_pct",
    "kinks",
    "kinks_10_20",
    "kinks_21_45",
    "kinks_46_90",
    "kinks_91_180",
    "kink_index_per_mm",
    "width_median_um",
    "width_p10_um",
    "width_p90_um",
];

/// A number as a field: the shortest text that reads back as the same
/// value; empty for none.
fn num(v: Option<f64>) -> String {
    v.filter(|x| x.is_finite())
        .map_or(String::new(), |x| x.to_string())
}

/// The morphology's fields (all empty without one).
fn morphology_fields(m: Option<&Morphology>) -> Vec<String> {
    let Some(m) = m else {
        return vec![String::new(); MORPHOLOGY_COLUMNS.len()];
    };
    let c = &m.kink_classes;
    vec![
        num(Some(m.contour_um)),
        num(Some(m.projected_um)),
        num(Some(m.curl_index)),
        num(Some(m.shape_factor_pct)),
        m.kinks.len().to_string(),
        c.from_10_to_20.to_string(),
        c.from_21_to_45.to_string(),
        c.from_46_to_90.to_string(),
        c.from_91_to_180.to_string(),
        num(Some(m.kink_index_per_mm)),
        num(Some(m.width_um.median)),
        num(Some(m.width_um.p10)),
        num(Some(m.width_um.p90)),
    ]
}

/// One CSV table: the header of `columns` then the morphology's, and the
/// rows.
fn table(columns: &[&str], rows: impl Iterator<Item = Vec<String>>) -> String {
    let mut out = String::new();
    let header: Vec<&str> = columns.iter().chain(&MORPHOLOGY_COLUMNS).copied().collect();
    let _ = writeln!(out, "{}", header.join(","));
    for r in rows {
        let _ = writeln!(out, "{}", r.join(","));
    }
    out
}

/// `attempts.csv`: one row per attempt, in the order given.
///
/// ```
/// use fibregrasp::report::attempts_csv;
/// let csv = attempts_csv(&[]);
/// assert!(csv.starts_with("attempt,track_id,outcome,"));
/// assert!(csv.trim_end().ends_with(",width_p90_um"));
/// ```
pub fn attempts_csv(attempts: &[Finished]) -> String {
    table(
        &ATTEMPT_COLUMNS,
        attempts.iter().map(|f| {
            let g = f.before.grasp.as_ref();
            let px = g.map(|g| g.points_px);
            let st = g.and_then(|g| g.points_stage_um);
            let mut r = vec![
                f.attempt.to_string(),
                f.track_id.to_string(),
                f.outcome.as_str().to_string(),
                num(Some(f.unix_ms[0])),
                num(Some(f.unix_ms[1])),
                f.before.seq.to_string(),
                f.before.status.as_str().to_string(),
                num(f.before.length_um),
            ];
            for p in [px, st] {
                for k in 0..4 {
                    r.push(num(p.map(|p| p[k / 2][k % 2])));
                }
            }
            r.extend(morphology_fields(f.before.morphology.as_ref()));
            r
        }),
    )
}

/// `fibres.csv`: each tested fibre (track) once, in the order of its
/// track id, with how often it was tried and lifted and its morphology as
/// it lay before its first attempt.
pub fn fibres_csv(attempts: &[Finished]) -> String {
    table(
        &FIBRE_COLUMNS,
        fibres(attempts).into_iter().map(|(id, fs)| {
            let first = fs[0];
            let mut r = vec![
                id.to_string(),
                fs.len().to_string(),
                fs.iter()
                    .filter(|f| f.outcome == Outcome::Lifted)
                    .count()
                    .to_string(),
                first.attempt.to_string(),
            ];
            r.extend(morphology_fields(first.before.morphology.as_ref()));
            r
        }),
    )
}

/// The attempts by the fibre (track) they were on, in the order read.
pub(super) fn fibres(attempts: &[Finished]) -> BTreeMap<u64, Vec<&Finished>> {
    let mut by: BTreeMap<u64, Vec<&Finished>> = BTreeMap::new();
    for f in attempts {
        by.entry(f.track_id).or_default().push(f);
    }
    by
}
