//! The demo as a user tries it: the simulated camera's drifting scene
//! through the real pipeline with the tracker on, read over TCP. Fibres keep
//! their `track_id` from frame to frame, `stable_frames` grows, fibres that
//! arrive get new ids, and `status` shows the configured and the measured
//! frame rate.

use std::collections::{BTreeMap, BTreeSet};

use fibregrasp::config::{PipelineConfig, RawConfig, SimConfig, SimMode, SourceKind};
use fibregrasp::service::{LocalService, Service};
use fibregrasp::source::sim::SimSource;
use fibregrasp::synth::SceneSpec;
use serde_json::{json, Value};

use crate::helpers::Client;

/// A small frame with a few fibres and no fines, for speed; the demo's
/// drift, no ring. Its seed's first frame has two graspable fibres among
/// three objects (small frames are crowded: most fibres are too close to
/// another or too long).
fn sim(fps: f64, churn_every_s: f64) -> SimConfig {
    SimConfig {
        mode: SimMode::Drift,
        seed: 5,
        fps,
        turn_every_s: 0.0,
        churn_every_s,
        spec: SceneSpec {
            width: 640,
            height: 512,
            ring: false,
            fibres_min: 3,
            fibres_max: 5,
            fines: false,
            hard_cases: false,
            ..SceneSpec::default()
        },
        ..SimConfig::default()
    }
}

/// The service on the sim source, tracking, on 127.0.0.1 (ports the system
/// picks); a channel that
/// holds every frame, so the tracker sees each one however slow the machine.
fn start(sim: SimConfig) -> LocalService {
    let cfg = RawConfig {
        analysis: sim.spec.oracle_params(),
        pipeline: PipelineConfig {
            channel_capacity: 16,
            ..PipelineConfig::default()
        },
        ..RawConfig::default()
    };
    Service::builder(&cfg.validate().unwrap())
        .source(SourceKind::Sim, Box::new(SimSource::new(sim)))
        .build()
        .unwrap()
        .start_local()
        .unwrap()
}

/// The next `n` result lines of a subscription.
fn results(c: &mut Client, n: usize) -> Vec<Value> {
    (0..n)
        .map(|_| {
            let r = c.read();
            assert_eq!(r["ok"], true, "{r}");
            assert_eq!(r["source_kind"], "sim", "{r}");
            r
        })
        .collect()
}

/// `track_id` → `stable_frames` of a result's graspable objects.
fn graspable(r: &Value) -> BTreeMap<u64, u64> {
    r["objects"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|o| o["status"] == "graspable")
        .map(|o| {
            let id = o["track_id"]
                .as_u64()
                .unwrap_or_else(|| panic!("no track_id: {o}"));
            (id, o["stable_frames"].as_u64().unwrap())
        })
        .collect()
}

/// Every `track_id` of a result.
fn ids(r: &Value) -> BTreeSet<u64> {
    r["objects"]
        .as_array()
        .unwrap()
        .iter()
        .filter_map(|o| o["track_id"].as_u64())
        .collect()
}

#[test]
fn the_drifting_demo_keeps_track_ids_and_stable_frames_grow() {
    let service = start(sim(12.0, 0.0));
    let mut c = Client::connect(service.addr);
    assert_eq!(c.ask(json!({"cmd": "subscribe"}))["ok"], true);
    let frames = results(&mut c, 11);
    // Ten consecutive frames after the first one seen: the fibres graspable
    // in the first keep their ids through all ten.
    let seqs: Vec<u64> = frames
        .iter()
        .map(|r| r["frame"]["seq"].as_u64().unwrap())
        .collect();
    assert!(
        seqs.windows(2).all(|w| w[1] == w[0] + 1),
        "frames lost: {seqs:?}"
    );
    let kept_over_ten = |first: Vec<u64>| {
        let kept = first
            .iter()
            .filter(|id| frames[1..].iter().all(|r| ids(r).contains(id)))
            .count();
        (kept, first.len())
    };
    let first = graspable(&frames[1]);
    assert!(
        first.len() >= 2,
        "too few graspable fibres to judge: {first:?}"
    );
    let (kept, of) = kept_over_ten(first.keys().copied().collect());
    assert!(
        kept as f64 >= 0.75 * of as f64,
        "{kept} of {of} graspable fibres kept their track_id over ten frames"
    );
    let (kept, of) = kept_over_ten(ids(&frames[1]).into_iter().collect());
    assert!(
        kept as f64 >= 0.75 * of as f64,
        "{kept} of {of} objects kept their track_id over ten frames"
    );
    // Still under one id, unchanged: stable_frames has counted the frames.
    let last = graspable(&frames[10]);
    let stable = last.values().filter(|&&s| s >= 5).count();
    assert!(
        stable * 2 >= last.len() && stable > 0,
        "stable_frames of the last frame's graspable fibres: {last:?}"
    );

    // `status`: the configured rate and the measured one.
    let s = c_status(&service);
    assert_eq!(s["source"]["kind"], "sim", "{s}");
    assert_eq!(s["source"]["stats"]["mode"], "drift", "{s}");
    assert_eq!(s["source"]["stats"]["fps"], 12.0, "{s}");
    let measured = s["frames"]["fps_measured"].as_f64();
    assert!(measured.is_some_and(|f| f > 0.0), "{s}");
    assert!(s["source"]["stats"]["render_ms"].as_f64().is_some(), "{s}");
}

#[test]
fn fibres_arriving_in_the_demo_get_new_ids() {
    // A fibre leaves or arrives about every other frame.
    let service = start(sim(12.0, 0.15));
    let mut c = Client::connect(service.addr);
    assert_eq!(c.ask(json!({"cmd": "subscribe"}))["ok"], true);
    let frames = results(&mut c, 16);
    let mut seen = BTreeSet::new();
    let mut newcomers = 0;
    for (k, r) in frames.iter().enumerate() {
        let now = ids(r);
        if k > 0 {
            newcomers += now.difference(&seen).count();
        }
        seen.extend(now);
    }
    let s = c_status(&service);
    let stats = &s["source"]["stats"];
    let (arrived, left) = (
        stats["arrived"].as_u64().unwrap(),
        stats["left"].as_u64().unwrap(),
    );
    assert!(arrived + left >= 2, "{stats}");
    if arrived > 0 {
        assert!(
            newcomers > 0,
            "{arrived} fibres arrived, no new track id: {stats}"
        );
    }
    let n = stats["fibres"].as_u64().unwrap();
    assert!((3..=5).contains(&n), "{stats}");
}

/// `status` over a connection of its own.
fn c_status(service: &LocalService) -> Value {
    let s = Client::connect(service.addr).ask(json!({"cmd": "status"}));
    assert_eq!(s["ok"], true, "{s}");
    s
}
