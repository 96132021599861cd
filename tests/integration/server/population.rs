//! `population` over real TCP, and the page's `/population.json`, on a
//! replay of one generated scene played eight times through the real
//! pipeline with its tracker: every fibre is the same in each frame, so
//! each is one track, its median over its frames is what every result said
//! of it, and the statistics must be those of the results' single fibres
//! lying wholly inside the frame, each counted once.

use serde_json::{json, Value};

use crate::helpers::{code, Scenes, Service};
use crate::page::http_get;
use fibregrasp::analysis::morphology::population::{population, FibreSummary, PopulationRule};
use fibregrasp::contract::Morphology;

/// The single fibres of a result that the population counts: tracked,
/// measured, their box clear of the frame's edges.
fn counted(latest: &Value) -> Vec<(u64, FibreSummary)> {
    let (w, h) = (
        latest["width"].as_u64().unwrap(),
        latest["height"].as_u64().unwrap(),
    );
    latest["objects"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|o| !o["morphology"].is_null())
        .filter(|o| {
            let b: Vec<u64> = o["bbox_px"]
                .as_array()
                .unwrap()
                .iter()
                .map(|v| v.as_u64().unwrap())
                .collect();
            b[0] > 0 && b[1] > 0 && b[2] + 1 < w && b[3] + 1 < h
        })
        .map(|o| {
            let m: Morphology = serde_json::from_value(o["morphology"].clone()).unwrap();
            (o["track_id"].as_u64().unwrap(), FibreSummary::from(&m))
        })
        .collect()
}

#[test]
fn population_counts_each_tracked_fibre_once_as_the_results_said_and_the_page_agrees() {
    let dir = tempfile::tempdir().unwrap();
    let scenes = Scenes::write(dir.path(), 1, 640, 480);
    let files = vec![scenes.files[0].clone(); 8];
    let mut setup = scenes.setup(Default::default());
    setup.tracking = true;
    let svc = Service::replay(files, 40.0, true, setup);
    svc.wait_until_played(8);
    let mut c = svc.client();

    let latest = c.ask(json!({"cmd": "latest"}));
    assert_eq!(latest["ok"], true, "{latest}");
    assert_eq!(latest["frame"]["seq"], 7, "{latest}");
    let fibres = counted(&latest);
    assert!(
        fibres.len() >= 3,
        "too few single fibres to count: {latest}"
    );
    // One result's fibres are distinct tracks.
    let mut ids: Vec<u64> = fibres.iter().map(|f| f.0).collect();
    ids.dedup();
    assert_eq!(ids.len(), fibres.len());
    let summaries: Vec<FibreSummary> = fibres.iter().map(|f| f.1).collect();

    let p = c.ask(json!({"cmd": "population"}));
    assert_eq!(p["ok"], true, "{p}");
    assert_eq!(p["seq"], 7);
    let want = serde_json::to_value(population(&summaries, &PopulationRule::default())).unwrap();
    for key in [
        "n",
        "counted",
        "l_n_um",
        "l_l_um",
        "fines_share",
        "curl_index_mean",
        "kink_index_mean_per_mm",
        "width_um",
        "rule",
    ] {
        assert_eq!(p[key], want[key], "{key}: {p}");
    }
    assert_eq!(p["n"], fibres.len());
    assert_eq!(p["rule"]["fines_below_um"], 200.0);
    // Every counted fibre is in the length histogram once, in its bin.
    let h = &p["length_histogram_um"];
    let bins: Vec<u64> = h["counts"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_u64().unwrap())
        .collect();
    assert_eq!(
        bins.iter().sum::<u64>() + h["above"].as_u64().unwrap(),
        fibres.len() as u64
    );
    for f in &summaries {
        let k = (f.contour_um / h["step"].as_f64().unwrap()) as usize;
        if k < bins.len() {
            assert!(
                bins[k] > 0,
                "no fibre in the bin of {} µm: {h}",
                f.contour_um
            );
        }
    }
    assert_eq!(
        p["kept"],
        json!({"fibres": fibres.len(), "max_fibres": 20000, "frames_per_fibre": 9,
               "evicted": 0, "complete": true})
    );

    // A cut-off: the means leave the shorter fibres out, N does not.
    let cut = summaries.iter().map(|f| f.contour_um).fold(0.0, f64::max);
    let p_cut = c.ask(json!({"cmd": "population", "lower_cut_off_um": cut}));
    assert_eq!(
        (p_cut["n"].as_u64(), p_cut["counted"].as_u64()),
        (Some(fibres.len() as u64), Some(1))
    );
    assert_eq!(p_cut["l_n_um"], json!(cut));
    // Nothing was seen after the last frame.
    let later = c.ask(json!({"cmd": "population", "since_seq": 8}));
    assert_eq!(
        (later["n"].as_u64(), later["l_l_um"].clone()),
        (Some(0), Value::Null)
    );
    assert_eq!(later["since_seq"], 8);
    assert_eq!(
        c.ask(json!({"cmd": "population", "since_seq": 7}))["n"],
        p["n"]
    );
    // Bad options are named.
    for (request, named) in [
        (
            json!({"cmd": "population", "lower_cut_off_um": -1}),
            "lower_cut_off_um",
        ),
        (json!({"cmd": "population", "since": 3}), "since"),
        (json!({"cmd": "population", "since_seq": "x"}), "since_seq"),
    ] {
        let e = c.ask(request.clone());
        assert_eq!(code(&e), "bad_request", "{request}: {e}");
        assert!(
            e["error"]["message"].as_str().unwrap().contains(named),
            "{e}"
        );
    }

    // The page's data endpoint gives the command's numbers.
    let (status, _, body) = http_get(svc.web(), "/population.json");
    assert_eq!(status, 200, "{}", String::from_utf8_lossy(&body));
    let page: Value = serde_json::from_slice(&body).unwrap();
    assert_eq!(page, p);
    let (_, _, body) = http_get(
        svc.web(),
        &format!("/population.json?lower_cut_off_um={cut}"),
    );
    assert_eq!(serde_json::from_slice::<Value>(&body).unwrap(), p_cut);
    let (status, _, body) = http_get(svc.web(), "/population.json?since=3");
    assert_eq!(status, 400, "{}", String::from_utf8_lossy(&body));
    // The page draws them.
    let (_, _, body) = http_get(svc.web(), "/app.js");
    assert!(String::from_utf8_lossy(&body).contains("/population.json"));
}

#[test]
fn a_service_that_does_not_track_cannot_count_fibres_once_and_says_so() {
    let dir = tempfile::tempdir().unwrap();
    let scenes = Scenes::write(dir.path(), 1, 320, 240);
    let svc = Service::replay(
        scenes.files.clone(),
        40.0,
        true,
        scenes.setup(Default::default()),
    );
    svc.wait_until_played(1);
    let e = svc.client().ask(json!({"cmd": "population"}));
    assert_eq!(code(&e), "no_tracking", "{e}");
}
