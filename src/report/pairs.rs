//! The pair attempts of the record: the lines of the pairs' log
//! ([`crate::pairs::PairLog`], one `pair_check` each) as `pairs.csv` and a
//! section of `report.html` (the verdicts, and how far the crossings made
//! were from the plan).

use std::fmt::Write;
use std::path::{Path, PathBuf};

use super::error::ReportError;
use super::lines::{parse_lines, read_each};
use crate::pairs::{PairAttempt, PairVerdict};

/// The columns of `pairs.csv`.
pub const PAIR_COLUMNS: [&str; 22] = [
    "checked_unix_ms",
    "planned_seq",
    "checked_seq",
    "lift_track_id",
    "base_track_id",
    "outcome",
    "score",
    "planned_x_px",
    "planned_y_px",
    "planned_angle_deg",
    "measured_x_px",
    "measured_y_px",
    "measured_angle_deg",
    "angle_within_tolerance",
    "crossing_off_um",
    "angle_off_deg",
    "base_moved_um",
    "lift_free_0_um",
    "lift_free_1_um",
    "base_free_0_um",
    "base_free_1_um",
    "message",
];

/// The verdicts in the order the report lists them.
const VERDICTS: [PairVerdict; 4] = [
    PairVerdict::Crossed,
    PairVerdict::NotCrossed,
    PairVerdict::Moved,
    PairVerdict::Lost,
];

/// The pair attempts of the logs at `paths`, in the order read; lines that
/// are no pair attempt (no `plan` and `check`: a grasp attempt's, say) are
/// skipped, so one list of logs serves both.
pub fn read_pair_logs(paths: &[PathBuf]) -> Result<Vec<PairAttempt>, ReportError> {
    read_each(paths, parse_pair_log)
}

/// The pair attempts of one log's `text` (read from `path`).
///
/// ```
/// use fibregrasp::report::parse_pair_log;
/// let path = std::path::Path::new("pairs.jsonl");
/// assert!(parse_pair_log(path, "{\"begin\": 3}\n\n").unwrap().is_empty());
/// let e = parse_pair_log(path, "{\"plan\": 1, \"check\": 2}").unwrap_err();
/// assert!(e.to_string().starts_with("pairs.jsonl:1: "), "{e}");
/// ```
pub fn parse_pair_log(path: &Path, text: &str) -> Result<Vec<PairAttempt>, ReportError> {
    let wanted = |v: &serde_json::Value| v.get("plan").is_some() && v.get("check").is_some();
    parse_lines(path, text, wanted, "a pair attempt")
}

/// A number as a field; empty for none.
fn num(v: Option<f64>) -> String {
    v.filter(|x| x.is_finite())
        .map_or(String::new(), |x| x.to_string())
}

/// A message as a field: quoted, its quotes doubled (RFC 4180).
fn quoted(s: &str) -> String {
    format!("\"{}\"", s.replace('"', "\"\"").replace(['\r', '\n'], " "))
}

/// `pairs.csv`: one row per pair attempt, in the order given; measured
/// fields empty where nothing was measured (no crossing, a fibre lost).
///
/// ```
/// use fibregrasp::report::pairs_csv;
/// let csv = pairs_csv(&[]);
/// assert!(csv.starts_with("checked_unix_ms,planned_seq,checked_seq,lift_track_id,"));
/// assert_eq!(csv.lines().count(), 1);
/// ```
pub fn pairs_csv(attempts: &[PairAttempt]) -> String {
    let mut out = String::new();
    let _ = writeln!(out, "{}", PAIR_COLUMNS.join(","));
    for a in attempts {
        let (p, c) = (&a.plan, &a.check);
        let id = |v: Option<u64>| v.map_or(String::new(), |v| v.to_string());
        let free = c.free_um;
        let r = [
            num(Some(a.unix_ms)),
            a.planned_seq.to_string(),
            a.checked_seq.to_string(),
            id(p.lift.track_id),
            id(p.base.track_id),
            c.outcome.as_str().to_string(),
            num(Some(p.score)),
            num(Some(p.crossing_px[0])),
            num(Some(p.crossing_px[1])),
            num(Some(p.angle_deg)),
            num(c.crossing_px.map(|x| x[0])),
            num(c.crossing_px.map(|x| x[1])),
            num(c.angle_deg),
            c.angle_within_tolerance
                .map_or(String::new(), |b| b.to_string()),
            num(c.deviation.map(|d| d.crossing_um)),
            num(c.deviation.map(|d| d.angle_deg)),
            num(c.base_moved_um),
            num(free.map(|f| f.lift[0])),
            num(free.map(|f| f.lift[1])),
            num(free.map(|f| f.base[0])),
            num(free.map(|f| f.base[1])),
            quoted(&c.message),
        ];
        let _ = writeln!(out, "{}", r.join(","));
    }
    out
}

/// The median of `v` (none when empty).
fn median(mut v: Vec<f64>) -> Option<f64> {
    if v.is_empty() {
        return None;
    }
    v.sort_by(f64::total_cmp);
    let n = v.len();
    Some(if n % 2 == 1 {
        v[n / 2]
    } else {
        (v[n / 2 - 1] + v[n / 2]) / 2.0
    })
}

/// The report's section of pair attempts: the verdicts counted, and for
/// the crossings made, how far C and the angle came from the plan.
pub fn pairs_section(attempts: &[PairAttempt]) -> String {
    let mut h = String::new();
    let _ = write!(
        h,
        "<h2>Pair attempts</h2>\n<table id=\"pair_outcomes\" border=\"1\" cellpadding=\"4\">\
         <tr><th>outcome</th><th>pair attempts</th></tr>\n"
    );
    for v in VERDICTS {
        let n = attempts.iter().filter(|a| a.check.outcome == v).count();
        let _ = writeln!(h, "<tr><td>{}</td><td>{n}</td></tr>", v.as_str());
    }
    let _ = writeln!(
        h,
        "<tr><td>all</td><td>{}</td></tr></table>",
        attempts.len()
    );
    let crossed: Vec<_> = attempts
        .iter()
        .filter_map(|a| {
            a.check
                .deviation
                .filter(|_| a.check.outcome == PairVerdict::Crossed)
        })
        .collect();
    let o = |v: Option<f64>, unit: &str| v.map_or("–".to_string(), |v| format!("{v:.1} {unit}"));
    let within = attempts
        .iter()
        .filter(|a| a.check.outcome == PairVerdict::Crossed)
        .filter(|a| a.check.angle_within_tolerance == Some(true))
        .count();
    let _ = writeln!(
        h,
        "<table id=\"pair_deviation\" border=\"1\" cellpadding=\"4\">\n\
         <tr><td>crossed, angle within tolerance</td><td>{within} of {}</td></tr>\n\
         <tr><td>C measured to C planned, median</td><td>{}</td></tr>\n\
         <tr><td>C measured to C planned, largest</td><td>{}</td></tr>\n\
         <tr><td>angle measured − planned, median |·|</td><td>{}</td></tr>\n</table>",
        crossed.len(),
        o(
            median(crossed.iter().map(|d| d.crossing_um).collect()),
            "µm"
        ),
        o(crossed.iter().map(|d| d.crossing_um).reduce(f64::max), "µm"),
        o(
            median(crossed.iter().map(|d| d.angle_deg.abs()).collect()),
            "°"
        ),
    );
    h
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::pairs::{FreeLengths, PairCheck, PairDeviation, PairMember, PairPlan};

    fn attempt(outcome: PairVerdict, crossing: Option<[f64; 2]>) -> PairAttempt {
        let free = FreeLengths {
            lift: [800.0, 900.0],
            base: [700.0, 1000.0],
        };
        PairAttempt {
            unix_ms: 1.5e12,
            planned_seq: 40,
            checked_seq: 61,
            plan: PairPlan {
                lift: PairMember {
                    track_id: Some(7),
                    object: 3,
                },
                base: PairMember {
                    track_id: Some(2),
                    object: 0,
                },
                crossing_px: [812.4, 530.1],
                crossing_stage_um: None,
                angle_deg: 90.0,
                free_um: free,
                grasp_px: [[0.0, 0.0], [10.0, 0.0]],
                place_px: [[5.0, 5.0], [5.0, 15.0]],
                place_stage_um: None,
                turn_deg: 90.0,
                score: 0.8,
            },
            check: PairCheck {
                outcome,
                message: "A crosses B, \"near\" C".into(),
                crossing_px: crossing,
                crossing_stage_um: None,
                angle_deg: crossing.map(|_| 88.5),
                angle_within_tolerance: crossing.map(|_| true),
                free_um: crossing.map(|_| free),
                deviation: crossing.map(|_| PairDeviation {
                    crossing_um: 6.0,
                    angle_deg: -1.5,
                    free_um: free,
                    place_um: [3.0, 4.0],
                }),
                base_moved_um: Some(2.0),
                lift_grasp_px: None,
                objects: [Some(1), Some(1)],
            },
        }
    }

    #[test]
    fn pair_lines_become_rows_and_a_section_and_other_lines_are_skipped() {
        let crossed = attempt(PairVerdict::Crossed, Some([813.0, 530.4]));
        let lost = attempt(PairVerdict::Lost, None);
        let text = format!(
            "{{\"begin\":{{\"attempt\":1}}}}\n{}\n\n{}\n",
            serde_json::to_string(&crossed).unwrap(),
            serde_json::to_string(&lost).unwrap()
        );
        let read = parse_pair_log(Path::new("pairs.jsonl"), &text).unwrap();
        assert_eq!(read, vec![crossed, lost]);

        let csv = pairs_csv(&read);
        let rows: Vec<&str> = csv.lines().collect();
        assert_eq!(rows.len(), 3, "{csv}");
        let cols = |r: &str| r.split(',').map(str::to_string).collect::<Vec<_>>();
        let outcome = PAIR_COLUMNS.iter().position(|c| *c == "outcome").unwrap();
        let off = PAIR_COLUMNS
            .iter()
            .position(|c| *c == "crossing_off_um")
            .unwrap();
        assert_eq!(cols(rows[1])[outcome], "crossed");
        assert_eq!(cols(rows[1])[off], "6");
        assert_eq!(cols(rows[2])[outcome], "lost");
        assert_eq!(cols(rows[2])[off], "", "nothing measured is an empty field");
        assert!(
            rows[1].ends_with(",\"A crosses B, \"\"near\"\" C\""),
            "{}",
            rows[1]
        );

        let html = pairs_section(&read);
        assert!(
            html.contains("<tr><td>crossed</td><td>1</td></tr>"),
            "{html}"
        );
        assert!(html.contains("<tr><td>lost</td><td>1</td></tr>"), "{html}");
        assert!(html.contains("<tr><td>all</td><td>2</td></tr>"), "{html}");
        assert!(html.contains("1 of 1"), "{html}");
    }
}
