//! `fibregrasp analyze`: output formats, order, errors and exit codes, overlays.

use fibregrasp::contract::{AnalysisResult, SCHEMA};

use crate::{dark_frame, run, stderr, stdout, write_image};

fn parse_lines(text: &str) -> Vec<AnalysisResult> {
    text.lines()
        .map(|l| serde_json::from_str(l).unwrap_or_else(|e| panic!("{e}: {l}")))
        .collect()
}

#[test]
fn json_output_is_the_contract_document_with_the_flags_applied() {
    let dir = tempfile::tempdir().unwrap();
    let a = write_image(dir.path(), "a.png", &dark_frame(64, 48));
    let b = write_image(dir.path(), "b.tif", &dark_frame(50, 70));
    let out = run([
        "analyze".as_ref(),
        "--json".as_ref(),
        "--threshold".as_ref(),
        "42".as_ref(),
        "--um-per-px".as_ref(),
        "5.5".as_ref(),
        a.as_os_str(),
        b.as_os_str(),
    ]);
    assert_eq!(out.status.code(), Some(0), "{}", stderr(&out));
    let docs = parse_lines(&stdout(&out));
    assert_eq!(docs.len(), 2);
    assert_eq!((docs[0].width, docs[0].height), (64, 48));
    assert_eq!((docs[1].width, docs[1].height), (50, 70));
    for d in &docs {
        assert_eq!(d.schema, SCHEMA);
        assert_eq!(d.um_per_px, 5.5);
        assert_eq!(d.params["threshold"], 42);
        assert_eq!(d.params["um_per_px"], 5.5);
        assert!(d.timing_ms.total >= 0.0);
    }
    // The raw text carries the contract's field names, nulls included.
    let first: serde_json::Value =
        serde_json::from_str(stdout(&out).lines().next().unwrap()).unwrap();
    for key in [
        "schema",
        "width",
        "height",
        "um_per_px",
        "params",
        "ring",
        "objects",
        "timing_ms",
    ] {
        assert!(first.get(key).is_some(), "{key}");
    }
}

#[test]
fn results_come_in_input_order_with_two_jobs() {
    let dir = tempfile::tempdir().unwrap();
    // Different sizes tell the results apart; the big ones first, so that
    // the small ones would finish first if order were not kept.
    let widths = [900u32, 700, 31, 32, 33, 500, 34, 35, 36, 37];
    let paths: Vec<_> = widths
        .iter()
        .enumerate()
        .map(|(i, &w)| write_image(dir.path(), &format!("f{i}.png"), &dark_frame(w, w)))
        .collect();
    let mut args = vec![
        "analyze".into(),
        "--json".into(),
        "--jobs".into(),
        "2".into(),
    ];
    args.extend(paths.iter().map(|p| p.clone().into_os_string()));
    let out = run(&args);
    assert_eq!(out.status.code(), Some(0), "{}", stderr(&out));
    let got: Vec<u32> = parse_lines(&stdout(&out)).iter().map(|d| d.width).collect();
    assert_eq!(got, widths);
}

#[test]
fn an_unreadable_file_gets_one_line_and_the_others_are_still_analysed() {
    let dir = tempfile::tempdir().unwrap();
    let good1 = write_image(dir.path(), "good1.png", &dark_frame(40, 30));
    let bad = dir.path().join("broken.png");
    // A PNG signature followed by garbage.
    let mut bytes = b"\x89PNG\r\n\x1a\n".to_vec();
    bytes.extend([0x42; 100]);
    std::fs::write(&bad, bytes).unwrap();
    let missing = dir.path().join("missing.bmp");
    let good2 = write_image(dir.path(), "good2.bmp", &dark_frame(30, 40));
    for json in [true, false] {
        let mut args = vec!["analyze".into()];
        if json {
            args.push("--json".into());
        }
        args.extend([&good1, &bad, &missing, &good2].map(|p| p.clone().into_os_string()));
        let out = run(&args);
        assert_eq!(out.status.code(), Some(1));
        let err = stderr(&out);
        let lines: Vec<&str> = err.lines().collect();
        assert_eq!(lines.len(), 2, "{err}");
        assert!(lines[0].contains(&*bad.display().to_string()), "{err}");
        assert!(lines[0].contains("cannot decode"), "{err}");
        assert!(lines[1].contains(&*missing.display().to_string()), "{err}");
        assert!(lines[1].contains("cannot read"), "{err}");
        let text = stdout(&out);
        if json {
            let docs = parse_lines(&text);
            assert_eq!(docs.iter().map(|d| d.width).collect::<Vec<_>>(), [40, 30]);
        } else {
            let a = text.find("good1.png").expect("good1 reported");
            let b = text.find("good2.bmp").expect("good2 reported");
            assert!(a < b);
            assert!(!text.contains("broken.png"), "{text}");
        }
    }
}

#[test]
fn the_table_names_the_file_and_the_ring() {
    let dir = tempfile::tempdir().unwrap();
    let a = write_image(dir.path(), "plate.pgm", &dark_frame(40, 30));
    let out = run(["analyze".as_ref(), a.as_os_str()]);
    assert_eq!(out.status.code(), Some(0), "{}", stderr(&out));
    let text = stdout(&out);
    let first = text.lines().next().unwrap();
    assert!(first.starts_with(&*a.display().to_string()), "{text}");
    assert!(first.contains("40x30 px"), "{text}");
    assert!(
        text.lines()
            .nth(1)
            .unwrap()
            .trim_start()
            .starts_with("ring:"),
        "{text}"
    );
}

#[test]
fn a_bad_configuration_is_exit_code_2_naming_the_key() {
    let dir = tempfile::tempdir().unwrap();
    let img = write_image(dir.path(), "a.png", &dark_frame(20, 20));
    let cases = [
        ("[analysis]\nl_max_um = 500.0\n", "analysis.l_max_um"),
        ("[analysis]\nthreshhold = 50\n", "threshhold"),
        ("[image]\nbit_depth = 3\n", "image.bit_depth"),
    ];
    for (text, key) in cases {
        let cfg = dir.path().join("bad.toml");
        std::fs::write(&cfg, text).unwrap();
        let out = run([
            "analyze".as_ref(),
            "--config".as_ref(),
            cfg.as_os_str(),
            img.as_os_str(),
        ]);
        assert_eq!(out.status.code(), Some(2), "{text}");
        assert!(stderr(&out).contains(key), "{key}: {}", stderr(&out));
        assert!(out.stdout.is_empty());
    }
    // A flag that makes the configuration invalid is caught the same way.
    let out = run([
        "analyze".as_ref(),
        "--um-per-px".as_ref(),
        "-2".as_ref(),
        img.as_os_str(),
    ]);
    assert_eq!(out.status.code(), Some(2));
    assert!(stderr(&out).contains("um_per_px"), "{}", stderr(&out));
    let out = run([
        "analyze".as_ref(),
        "--threshold".as_ref(),
        "300".as_ref(),
        img.as_os_str(),
    ]);
    assert_eq!(out.status.code(), Some(2));
    assert!(stderr(&out).contains("--threshold"), "{}", stderr(&out));
    // No image at all is bad usage.
    assert_eq!(run(["analyze"]).status.code(), Some(2));
}

#[test]
fn the_config_file_is_used() {
    let dir = tempfile::tempdir().unwrap();
    let img = write_image(dir.path(), "a.png", &dark_frame(300, 20));
    let cfg = dir.path().join("c.toml");
    std::fs::write(
        &cfg,
        "[analysis]\nthreshold = 77\n[image]\nmax_width = 256\n",
    )
    .unwrap();
    let small = write_image(dir.path(), "b.png", &dark_frame(20, 20));
    let out = run([
        "analyze".as_ref(),
        "--json".as_ref(),
        "--config".as_ref(),
        cfg.as_os_str(),
        img.as_os_str(),
        small.as_os_str(),
    ]);
    // The image limit refuses the wide image; the threshold reaches the result.
    assert_eq!(out.status.code(), Some(1));
    assert!(stderr(&out).contains("300x20"), "{}", stderr(&out));
    let docs = parse_lines(&stdout(&out));
    assert_eq!(docs.len(), 1);
    assert_eq!(docs[0].params["threshold"], 77);
}

#[test]
fn overlays_are_written_per_image() {
    let dir = tempfile::tempdir().unwrap();
    let a = write_image(dir.path(), "a.png", &dark_frame(64, 48));
    let b = write_image(dir.path(), "b.tif", &dark_frame(50, 70));
    let outdir = dir.path().join("pictures");
    let out = run([
        "analyze".as_ref(),
        "--overlay".as_ref(),
        outdir.as_os_str(),
        a.as_os_str(),
        b.as_os_str(),
    ]);
    assert_eq!(out.status.code(), Some(0), "{}", stderr(&out));
    for (name, size) in [("a.png", (64, 48)), ("b.png", (50, 70))] {
        let pic = image::open(outdir.join(name)).unwrap_or_else(|e| panic!("{name}: {e}"));
        assert_eq!((pic.width(), pic.height()), size, "{name}");
        assert_eq!(pic.color(), image::ColorType::Rgb8);
    }
}

#[test]
fn overlays_never_overwrite_inputs_or_each_other() {
    let dir = tempfile::tempdir().unwrap();
    let a = write_image(dir.path(), "a.png", &dark_frame(20, 20));
    let before = std::fs::read(&a).unwrap();
    let out = run([
        "analyze".as_ref(),
        "--overlay".as_ref(),
        dir.path().as_os_str(),
        a.as_os_str(),
    ]);
    assert_eq!(out.status.code(), Some(2));
    assert!(stderr(&out).contains("input"), "{}", stderr(&out));
    assert_eq!(std::fs::read(&a).unwrap(), before);

    std::fs::create_dir(dir.path().join("sub")).unwrap();
    let other = write_image(&dir.path().join("sub"), "a.bmp", &dark_frame(20, 20));
    let outdir = dir.path().join("out");
    let out = run([
        "analyze".as_ref(),
        "--overlay".as_ref(),
        outdir.as_os_str(),
        a.as_os_str(),
        other.as_os_str(),
    ]);
    assert_eq!(out.status.code(), Some(2));
    assert!(stderr(&out).contains("both"), "{}", stderr(&out));
}

/// A backlit plate: the ring, and one straight 3.3 mm fibre well inside it.
fn one_straight_fibre() -> image::GrayImage {
    use fibregrasp::synth::draw::{draw_fibre, draw_ring};
    let mut img = dark_frame(1000, 1000);
    draw_ring(&mut img, [500.0, 500.0], 420.0, 470.0, 220);
    draw_fibre(&mut img, &[[350.0, 480.0], [650.0, 520.0]], 3.5, 200);
    img
}

#[test]
fn one_straight_fibre_in_a_ring_is_one_graspable_object() {
    let dir = tempfile::tempdir().unwrap();
    let path = write_image(dir.path(), "plate.png", &one_straight_fibre());
    let outdir = dir.path().join("pictures");
    let out = run([
        "analyze".as_ref(),
        "--json".as_ref(),
        "--overlay".as_ref(),
        outdir.as_os_str(),
        path.as_os_str(),
    ]);
    assert_eq!(out.status.code(), Some(0), "{}", stderr(&out));
    let docs = parse_lines(&stdout(&out));
    let r = &docs[0];
    let ring = r.ring.expect("the ring is found");
    assert!((ring.center_px[0] - 500.0).abs() < 2.0 && (ring.center_px[1] - 500.0).abs() < 2.0);
    assert!(
        (ring.inner_radius_px - 420.0).abs() < 3.0,
        "{}",
        ring.inner_radius_px
    );
    assert_eq!(r.objects.len(), 1, "{:?}", r.objects);
    let fibre = &r.objects[0];
    assert_eq!(fibre.status, fibregrasp::contract::Status::Graspable);
    // 302.6 px of fibre at 11 µm/px.
    let length = fibre.length_um.unwrap();
    assert!((length - 3329.0).abs() < 100.0, "{length}");
    let grasp = fibre.grasp.as_ref().unwrap();
    // Both grasp points lie on the fibre, between its ends.
    for [x, y] in grasp.points_px {
        assert!((350.0..=650.0).contains(&x), "{x}");
        let on_line = 480.0 + (x - 350.0) * 40.0 / 300.0;
        assert!((y - on_line).abs() < 2.0, "({x}, {y})");
    }
    let axis = (40.0f64 / 300.0).atan().to_degrees();
    assert!((grasp.axis_deg - axis).abs() < 2.0, "{}", grasp.axis_deg);

    // The overlay outlines the fibre in the graspable colour, close beside
    // its skeleton, and leaves the skeleton's own pixels to be seen.
    let pic = image::open(outdir.join("plate.png")).unwrap().to_rgb8();
    let green = fibregrasp::overlay::status_colour(fibregrasp::contract::Status::Graspable);
    let near_green = |x: u32, y: u32| {
        (y.saturating_sub(8)..=y + 8)
            .any(|yy| (x.saturating_sub(8)..=x + 8).any(|xx| pic[(xx, yy)] == green))
    };
    let outlined = fibre
        .skeleton_px
        .iter()
        .filter(|[x, y]| near_green(*x, *y))
        .count();
    let covered = fibre
        .skeleton_px
        .iter()
        .filter(|[x, y]| pic[(*x, *y)] == green)
        .count();
    let n = fibre.skeleton_px.len();
    assert!(outlined * 10 >= n * 9, "{outlined} of {n} outlined");
    assert!(covered * 10 <= n, "{covered} of {n} covered");

    // And the table says so.
    let out = run(["analyze".as_ref(), path.as_os_str()]);
    let text = stdout(&out);
    assert!(text.contains("1 object, 1 graspable"), "{text}");
    assert!(text.contains("graspable"), "{text}");
}
