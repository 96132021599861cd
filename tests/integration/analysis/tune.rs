//! `tune`: parameters deliberately wrong for a set of generated frames (a
//! threshold 25 grey levels too high, a width cap below the fibres drawn)
//! are fitted back, and the cross-validated figures meet the README's
//! targets; the command prints a section that parses as `[analysis]`, and
//! writes nothing.

use fibregrasp::analysis::params::{AnalysisParams, Threshold};
use fibregrasp::eval::{score_sample, Report, Sample, Strictness, Tally};
use fibregrasp::synth::{render, SceneSpec};
use fibregrasp::tune::{keys, tune, Options};

/// Frames without the ring, where many fibres are isolated enough to grasp.
fn frames(seeds: std::ops::Range<u64>) -> Vec<Sample> {
    let spec = SceneSpec {
        width: 1100,
        height: 900,
        ring: false,
        fibres_min: 4,
        fibres_max: 12,
        ..SceneSpec::default()
    };
    seeds
        .map(|seed| {
            let scene = render(&spec, seed);
            Sample {
                name: format!("open_{seed}"),
                image: scene.image,
                truth: scene.truth,
                complete: true,
            }
        })
        .collect()
}

fn report_of(samples: &[Sample], params: &AnalysisParams) -> Report {
    let mut total = Tally::default();
    for s in samples {
        total.merge(score_sample(s, params, false).0);
    }
    Report::new(total, Strictness::SmallSet)
}

fn missed(r: &Report) -> Vec<String> {
    r.targets
        .iter()
        .filter(|t| !t.met)
        .map(|t| format!("{} = {:?} ({})", t.figure, t.value, t.target))
        .collect()
}

#[test]
fn tune_recovers_from_a_threshold_too_high_and_a_width_cap_too_low() {
    let samples = frames(401..413);
    let oracle = samples[0].truth.params.clone();
    // The parameters the truth was made with meet the targets on this set.
    let with_oracle = report_of(&samples, &oracle);
    assert!(missed(&with_oracle).is_empty(), "{with_oracle}");
    let Threshold::Fixed(t) = oracle.threshold else {
        panic!("the generator applies a fixed threshold");
    };
    let wrong = AnalysisParams {
        threshold: Threshold::Fixed(t + 25),
        fibre_width_max_um: 40.0,
        ..oracle.clone()
    };
    // The wrong parameters do miss the targets: there is something to fit.
    let before = report_of(&samples, &wrong);
    assert!(!missed(&before).is_empty(), "{before}");
    let names = ["threshold".to_string(), "fibre_width_max_um".to_string()];
    let options = Options {
        keys: keys::parse(&names, &wrong).unwrap(),
        budget: std::time::Duration::from_secs(1800),
    };
    let searches = std::sync::atomic::AtomicUsize::new(0);
    let outcome = tune(&samples, &wrong, &options, &|done, of| {
        assert_eq!(of, samples.len() + 1);
        searches.store(done, std::sync::atomic::Ordering::Relaxed);
    });
    assert_eq!(searches.into_inner(), samples.len() + 1);
    let cv = Report::new(
        outcome.cross_validated.clone().expect("twelve images"),
        Strictness::SmallSet,
    );
    assert_eq!(cv.scenes, samples.len());
    assert!(cv.graspability.confusion.tp >= 15, "{cv}");
    assert!(
        missed(&cv).is_empty(),
        "cross-validated: {:?}\n{cv}",
        missed(&cv)
    );
    // Fitted on every image: the same parameters score as the outcome says.
    assert_eq!(
        report_of(&samples, &outcome.fitted),
        Report::new(outcome.in_sample.clone(), Strictness::SmallSet)
    );
    assert!(outcome.loss_after.value < outcome.loss_before.value);
    let Threshold::Fixed(fitted) = outcome.fitted.threshold else {
        panic!("a fixed threshold stays fixed");
    };
    assert!(fitted < t + 25, "threshold {fitted}");
    assert!(outcome.fitted.fibre_width_max_um > 40.0);
    // Only the keys named move.
    assert_eq!(
        AnalysisParams {
            threshold: wrong.threshold,
            fibre_width_max_um: wrong.fibre_width_max_um,
            ..outcome.fitted.clone()
        },
        wrong
    );
}

fn listing(dir: &std::path::Path) -> Vec<(String, Vec<u8>)> {
    let mut v: Vec<(String, Vec<u8>)> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| {
            let p = e.unwrap().path();
            (p.display().to_string(), std::fs::read(&p).unwrap())
        })
        .collect();
    v.sort();
    v
}

#[test]
fn tune_on_annotations_prints_a_section_to_paste_and_writes_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let set = dir.path().join("set");
    // Seed 38: since the tips are drawn round to the truth's end, seed 37's
    // three scenes leave one fold whose fit loses an overlap, and tune
    // rightly keeps T (its cross-validated loss is no better).
    crate::synth_small_set(&set, 38);
    let config = dir.path().join("wrong.toml");
    std::fs::write(&config, "[analysis]\nthreshold = 85\n").unwrap();
    let files_before = listing(&set);
    let config_before = std::fs::read(&config).unwrap();
    let args = |json: bool| {
        let mut a: Vec<std::ffi::OsString> = vec!["tune".into(), "--annotations".into()];
        a.push(set.clone().into());
        a.extend(["--config".into(), config.clone().into()]);
        a.extend(["--keys".into(), "threshold".into()]);
        if json {
            a.push("--json".into());
        }
        a
    };
    let out = crate::run(args(false));
    assert!(out.status.success(), "{}", crate::stderr(&out));
    let text = String::from_utf8(out.stdout).unwrap();
    for row in ["graspability sensitivity", "after (CV)", "loss "] {
        assert!(text.contains(row), "no {row:?} in\n{text}");
    }
    let section = &text[text.find("[analysis]\n").expect("a section") + "[analysis]\n".len()..];
    let fitted = AnalysisParams::from_toml_str(section)
        .unwrap_or_else(|e| panic!("the section does not parse: {e}\n{section}"));
    let Threshold::Fixed(t) = fitted.threshold else {
        panic!("{section}")
    };
    assert!(t < 85, "{section}");
    assert!(
        section.contains(&format!("# tuned: threshold 85 -> {t}")),
        "{section}"
    );
    // The JSON document says the same.
    let out = crate::run(args(true));
    assert!(out.status.success(), "{}", crate::stderr(&out));
    let doc: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(doc["schema"], "fibregrasp.tune/1");
    assert_eq!(doc["fitted"]["threshold"], t);
    assert_eq!(doc["folds"].as_array().unwrap().len(), 3);
    assert_eq!(doc["cross_validated"]["scenes"], 3);
    assert!(doc["loss_after"]["value"].as_f64() < doc["loss_before"]["value"].as_f64());
    // Nothing written: not the set, not the configuration.
    assert_eq!(listing(&set), files_before);
    assert_eq!(std::fs::read(&config).unwrap(), config_before);
}

#[test]
fn tune_names_a_key_it_cannot_search() {
    let dir = tempfile::tempdir().unwrap();
    let set = dir.path().join("set");
    crate::synth_small_set(&set, 37);
    for (key, says) in [("thresold", "thresold"), ("um_per_px", "um_per_px")] {
        let out = crate::run(
            ["tune", "--keys", key, "--scenes"]
                .iter()
                .map(std::ffi::OsStr::new)
                .chain([set.as_os_str()]),
        );
        assert_eq!(out.status.code(), Some(2), "{key}");
        let err = crate::stderr(&out);
        assert!(err.contains("--keys") && err.contains(says), "{err}");
    }
}

#[test]
fn tune_from_parameters_already_right_proposes_nothing_and_says_why() {
    let samples = frames(401..404);
    let oracle = samples[0].truth.params.clone();
    let names = ["threshold".to_string(), "double_width_ratio".to_string()];
    let options = Options {
        keys: keys::parse(&names, &oracle).unwrap(),
        budget: std::time::Duration::from_secs(1800),
    };
    let outcome = tune(&samples, &oracle, &options, &|_, _| {});
    assert_eq!(
        outcome.proposed, oracle,
        "left alone: {:?}",
        outcome.left_alone
    );
    let mut kept: Vec<&str> = outcome.left_alone.iter().map(|k| k.key.as_str()).collect();
    kept.sort_unstable();
    assert_eq!(kept, ["double_width_ratio", "threshold"]);
    for k in &outcome.left_alone {
        assert!(!k.why.is_empty());
        assert_eq!(
            Some(k.value),
            options
                .keys
                .iter()
                .find(|o| o.name == k.key)
                .map(|o| o.get(&oracle))
        );
    }
    assert_eq!(outcome.loss_proposed, outcome.loss_before);
}
