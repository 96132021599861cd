//! The record's numbers are the log's: every field of every attempt in
//! `attempts.csv`, each fibre once in `fibres.csv`, the counts and the
//! population in `report.html`.

use super::*;
use crate::analysis::morphology::population::{population, FibreSummary, PopulationRule};
use crate::attempt::{Outcome, Pose};
use crate::contract::{Grasp, Kink, KinkClasses, Morphology, Status, WidthSpread};

fn morphology(contour: f64, curl: f64, kinks: usize) -> Morphology {
    let kinks: Vec<Kink> = (0..kinks)
        .map(|i| Kink {
            at_px: [10.0 * i as f64, 5.0],
            angle_deg: 30.0 + 20.0 * i as f64,
            arc_um: 40.0,
        })
        .collect();
    let classes = KinkClasses::of(kinks.iter().map(|k| k.angle_deg));
    Morphology {
        contour_um: contour,
        projected_um: contour / (1.0 + curl),
        curl_index: curl,
        shape_factor_pct: 100.0 / (1.0 + curl),
        kink_index_per_mm: classes.weighted() as f64 / (contour / 1000.0),
        kinks,
        kink_classes: classes,
        width_um: WidthSpread {
            median: 33.5,
            p10: 30.25,
            p90: 36.125,
        },
    }
}

fn attempt(id: u64, track: u64, outcome: Outcome, m: Option<Morphology>) -> Finished {
    Finished {
        attempt: id,
        track_id: track,
        outcome,
        seqs: [Some(10 * id), Some(10 * id + 5)],
        settle_seqs: None,
        before: Pose {
            seq: 10 * id,
            status: Status::Graspable,
            skeleton_px: vec![[1, 2], [2, 2]],
            centre_px: [1.5, 2.0],
            axis_deg: 0.0,
            length_um: m.as_ref().map(|m| m.contour_um),
            grasp: Some(Grasp {
                points_px: [[100.5 + id as f64, 200.25], [300.0, 210.0 + id as f64]],
                span_um: 1500.0,
                axis_deg: 3.0,
                points_stage_um: id
                    .is_multiple_of(2)
                    .then_some([[1.0e4, -2.5e3], [1.2e4, -2.4e3]]),
                table_rotation_deg: None,
            }),
            morphology: m,
        },
        found: None,
        disturbed: vec![],
        warning: None,
        unix_ms: [1.0e12 + id as f64, 1.0e12 + id as f64 + 900.5],
    }
}

/// A log of five attempts on three fibres, as the service writes it.
fn log() -> String {
    let a = [
        attempt(
            1,
            7,
            Outcome::NotLifted,
            Some(morphology(1234.5, 0.0431, 1)),
        ),
        attempt(2, 7, Outcome::Lifted, Some(morphology(1240.0, 0.05, 2))),
        attempt(3, 9, Outcome::Moved, Some(morphology(2890.25, 0.125, 0))),
        attempt(4, 12, Outcome::Lifted, None),
        attempt(5, 9, Outcome::TimedOut, Some(morphology(2900.0, 0.12, 0))),
    ];
    let mut s = String::from("{\"begin\":1,\"track_id\":7}\n");
    for f in &a {
        s.push_str(&serde_json::to_string(f).unwrap());
        s.push('\n');
    }
    s
}

fn rows(csv: &str) -> (Vec<String>, Vec<Vec<String>>) {
    let mut lines = csv.lines();
    let header = lines.next().unwrap().split(',').map(String::from).collect();
    let rows = lines
        .map(|l| l.split(',').map(String::from).collect())
        .collect();
    (header, rows)
}

fn field<'a>(header: &[String], row: &'a [String], name: &str) -> &'a str {
    let i = header
        .iter()
        .position(|h| h == name)
        .unwrap_or_else(|| panic!("no column {name}"));
    &row[i]
}

fn num(s: &str) -> Option<f64> {
    (!s.is_empty()).then(|| s.parse().unwrap())
}

#[test]
fn attempts_csv_holds_every_attempt_with_the_logs_numbers() {
    let attempts = parse_log(std::path::Path::new("log"), &log()).unwrap();
    assert_eq!(attempts.len(), 5, "the begin line is skipped");
    let (header, rows) = rows(&attempts_csv(&attempts));
    assert_eq!(header.len(), ATTEMPT_COLUMNS.len() + 13);
    assert_eq!(rows.len(), 5);
    for (f, r) in attempts.iter().zip(&rows) {
        assert_eq!(r.len(), header.len());
        assert_eq!(field(&header, r, "attempt"), f.attempt.to_string());
        assert_eq!(field(&header, r, "outcome"), f.outcome.as_str());
        assert_eq!(num(field(&header, r, "end_unix_ms")), Some(f.unix_ms[1]));
        let g = f.before.grasp.as_ref().unwrap();
        assert_eq!(num(field(&header, r, "b_x_px")), Some(g.points_px[0][0]));
        assert_eq!(num(field(&header, r, "e_y_px")), Some(g.points_px[1][1]));
        assert_eq!(
            num(field(&header, r, "e_x_stage_um")),
            g.points_stage_um.map(|p| p[1][0])
        );
        let m = f.before.morphology.as_ref();
        assert_eq!(
            num(field(&header, r, "contour_um")),
            m.map(|m| m.contour_um)
        );
        assert_eq!(
            num(field(&header, r, "curl_index")),
            m.map(|m| m.curl_index)
        );
        assert_eq!(
            num(field(&header, r, "kink_index_per_mm")),
            m.map(|m| m.kink_index_per_mm)
        );
        assert_eq!(
            num(field(&header, r, "kinks")),
            m.map(|m| m.kinks.len() as f64)
        );
        assert_eq!(
            num(field(&header, r, "width_p90_um")),
            m.map(|m| m.width_um.p90)
        );
    }
}

#[test]
fn fibres_csv_holds_each_fibre_once_as_first_tested() {
    let attempts = parse_log(std::path::Path::new("log"), &log()).unwrap();
    let (header, rows) = rows(&fibres_csv(&attempts));
    let ids: Vec<&str> = rows.iter().map(|r| field(&header, r, "track_id")).collect();
    assert_eq!(ids, ["7", "9", "12"]);
    let r7 = &rows[0];
    assert_eq!(field(&header, r7, "attempts"), "2");
    assert_eq!(field(&header, r7, "lifted"), "1");
    assert_eq!(num(field(&header, r7, "contour_um")), Some(1234.5));
    assert_eq!(field(&header, &rows[2], "contour_um"), "");
}

#[test]
fn the_report_counts_the_logs_outcomes_and_population_and_needs_no_network() {
    let attempts = parse_log(std::path::Path::new("log"), &log()).unwrap();
    let html = report_html(&attempts, &["log".into()]);
    for (o, n) in [
        ("lifted", 2),
        ("not_lifted", 1),
        ("moved", 1),
        ("timed_out", 1),
    ] {
        assert!(
            html.contains(&format!("<tr><td>{o}</td><td>{n}</td></tr>")),
            "{o}"
        );
    }
    let firsts = [morphology(1234.5, 0.0431, 1), morphology(2890.25, 0.125, 0)];
    let s: Vec<FibreSummary> = firsts.iter().map(FibreSummary::from).collect();
    let p = population(&s, &PopulationRule::default());
    assert!(html.contains(&format!("<td>{:.1}</td>", p.l_l_um.unwrap())));
    assert!(html.contains(&format!("<td>{:.4}</td>", p.curl_index_mean.unwrap())));
    // Six plots, inlined; nothing fetched.
    assert_eq!(html.matches("<svg").count(), 6, "{html}");
    assert!(!html.replace("http://www.w3.org/", "").contains("http"));
    assert!(!html.contains("src=") && !html.contains("<link") && !html.contains("<script"));
}

#[test]
fn a_bad_line_is_named_by_file_and_number() {
    let text = format!("{}\nnot json\n", log().lines().nth(1).unwrap());
    let e = parse_log(std::path::Path::new("a.jsonl"), &text).unwrap_err();
    assert!(e.to_string().starts_with("a.jsonl:2: not JSON"), "{e}");
}
