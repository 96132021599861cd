//! The tracker in the running service, over TCP against the binary: ids
//! survive a turn of the table the bench announces (`stage_move`), `track`
//! answers for a fibre, and malformed requests name what is wrong.

use std::collections::HashMap;
use std::io::BufRead;
use std::sync::mpsc;
use std::time::Duration;

use fibregrasp::analysis::analyze;
use fibregrasp::analysis::params::AnalysisParams;
use fibregrasp::contract::AnalysisResult;
use fibregrasp::eval::matching::match_scene;
use fibregrasp::synth::{generate, render_layout, Layout, SceneSpec};
use serde_json::{json, Value};

use super::analysis::turned;
use crate::helpers::{code, Client, Serve};

/// The service's calibration: 11 µm per pixel, stage +Y up the image;
/// a channel that holds every frame, so none is dropped however slow
/// the machine.
const CONFIG: &str = "\
[pipeline]
channel_capacity = 16

[calibration]
px_to_stage_um = [[11.0, 0.0, 0.0], [0.0, -11.0, 0.0]]

[tracking]
max_lost_frames = 2
";

/// A client of the service waiting up to a minute for each line (a
/// frame of the camera's size takes a while to analyse on a loaded machine).
fn client(serve: &Serve) -> Client {
    let c = serve.client();
    c.reader
        .get_ref()
        .set_read_timeout(Some(Duration::from_secs(60)))
        .unwrap();
    c
}

/// Per true fibre (by its index in the first layout), the object that is
/// that fibre alone, if there is one. `original[j]` is the first layout's
/// index of this layout's fibre `j`.
fn own_objects(
    scene: &fibregrasp::synth::Scene,
    result: &AnalysisResult,
    original: &[usize],
) -> HashMap<usize, usize> {
    let m = match_scene(&scene.truth, result);
    m.fibres
        .iter()
        .enumerate()
        .filter_map(|(j, f)| match (f.primary, f.owns_primary) {
            (Some(o), true) if m.multi_fibre(o, &scene.truth).len() <= 1 => Some((original[j], o)),
            _ => None,
        })
        .collect()
}

#[test]
fn ids_survive_an_announced_turn_and_track_answers_over_tcp() {
    let seed = 411;
    let spec = SceneSpec {
        fibres_min: 10,
        fibres_max: 14,
        fines: false,
        trash: false,
        hard_cases: false,
        ..SceneSpec::default()
    };
    let params = AnalysisParams::default();
    let l0 = generate(&spec, seed);
    let centre = l0.ring.as_ref().unwrap().center;
    let l1 = turned(&l0, 30.0);
    let render = |l: &Layout, k: u64| render_layout(&spec, l, seed, 500 + k);

    // The fibre the bench grasps after the turn: one seen alone.
    let s1 = render(&l1, 3);
    let r1 = analyze(&s1.image, &params);
    let all: Vec<usize> = (0..l0.fibres.len()).collect();
    let own1 = own_objects(&s1, &r1, &all);
    let (&grasped, _) = own1.iter().min().expect("a fibre seen alone");
    let mut l2 = l1.clone();
    l2.fibres.remove(grasped);
    let after: Vec<usize> = all.iter().copied().filter(|&j| j != grasped).collect();

    // Frames 0-2 the scene as it is, 3 after a 30° turn of the table,
    // 4-8 with the grasped fibre gone.
    let dir = tempfile::tempdir().unwrap();
    let frames = dir.path().join("frames");
    std::fs::create_dir(&frames).unwrap();
    let mut scenes = Vec::new();
    for k in 0..9u64 {
        let (layout, original) = match k {
            0..=2 => (&l0, &all),
            3 => (&l1, &all),
            _ => (&l2, &after),
        };
        let scene = if k == 3 {
            s1.clone()
        } else {
            render(layout, k)
        };
        scene
            .image
            .save(frames.join(format!("frame{k:04}.png")))
            .unwrap();
        let result = analyze(&scene.image, &params);
        let own = own_objects(&scene, &result, original);
        scenes.push((result, own));
    }
    let serve = Serve::builder()
        .config(CONFIG)
        .args(["--fps", "1", "--once", "--replay"])
        .arg(&frames)
        .env("RUST_LOG", "warn")
        .start();

    // Every result, in order, from a subscriber on its own thread.
    let (results_tx, results) = mpsc::channel::<Value>();
    let mut sub = client(&serve);
    assert_eq!(sub.ask(json!({"cmd": "subscribe"}))["subscribed"], true);
    std::thread::spawn(move || {
        // Until the connection ends (or a minute passes without a line).
        let mut line = String::new();
        while matches!(sub.reader.read_line(&mut line), Ok(n) if n > 0) {
            let v: Value = serde_json::from_str(&line).expect("a JSON line");
            line.clear();
            if v.get("frame").is_some() && results_tx.send(v).is_err() {
                break;
            }
        }
    });
    let mut c = client(&serve);

    // Malformed requests get an error naming what is wrong; the
    // connection goes on.
    for (request, named) in [
        (
            json!({"cmd": "stage_move", "rotation_deg": "30"}),
            "rotation_deg",
        ),
        (json!({"cmd": "stage_move", "center_px": [1]}), "center_px"),
        (json!({"cmd": "stage_move", "turn": 30}), "turn"),
        (
            json!({"cmd": "stage_move", "rotation_deg": 1e9}),
            "rotation_deg",
        ),
        (
            json!({"cmd": "stage_move", "center_px": [0, 0], "center_stage_um": [0, 0]}),
            "center_stage_um",
        ),
        (json!({"cmd": "track"}), "id"),
        (json!({"cmd": "track", "id": "seven"}), "id"),
    ] {
        let e = c.ask(request.clone());
        assert_eq!(code(&e), "bad_request", "{request}: {e}");
        let message = e["error"]["message"].as_str().unwrap();
        assert!(message.contains(named), "{request}: {message}");
    }

    let wait = Duration::from_secs(120);
    let next = |seen: &mut Vec<Value>| -> Value {
        let v = results
            .recv_timeout(wait)
            .expect("a result within two minutes");
        seen.push(v.clone());
        v
    };
    let mut seen = Vec::new();
    // After the last frame before the turn, the bench announces it, in
    // stage units: the table turned by -30° in stage coordinates (+30°
    // on screen, the stage's y axis pointing up the image) about its axis.
    let mut announced_after = None;
    while announced_after.is_none() {
        let v = next(&mut seen);
        if v["frame"]["seq"].as_u64().unwrap() >= 2 {
            let a = c.ask(json!({
                "cmd": "stage_move",
                "rotation_deg": -30.0,
                "center_stage_um": [11.0 * centre[0], -11.0 * centre[1]],
            }));
            assert_eq!(a["ok"], true, "{a}");
            let m = &a["move_px"];
            assert!(
                (m["rotation_deg"].as_f64().unwrap() - 30.0).abs() < 1e-9,
                "{a}"
            );
            let c_px = m["center_px"].as_array().unwrap();
            assert!((c_px[0].as_f64().unwrap() - centre[0]).abs() < 1e-6, "{a}");
            assert!((c_px[1].as_f64().unwrap() - centre[1]).abs() < 1e-6, "{a}");
            announced_after = Some(a["applies_after_seq"].as_u64().unwrap());
        }
    }
    let unknown = c.ask(json!({"cmd": "track", "id": 1_000_000}));
    assert_eq!(code(&unknown), "unknown_track", "{unknown}");

    // The grasped fibre's track, asked after every frame from the turn on.
    let mut grasped_id = None;
    let mut grasped_states = Vec::new();
    let mut v = seen.last().expect("a result").clone();
    loop {
        let seq = v["frame"]["seq"].as_u64().unwrap();
        if seq == 3 {
            grasped_id = v["objects"][own1[&grasped]]["track_id"].as_u64();
        }
        if let (true, Some(id)) = (seq >= 3, grasped_id) {
            let t = c.ask(json!({"cmd": "track", "id": id}));
            assert_eq!(t["ok"], true, "{t}");
            grasped_states.push((t["seq"].as_u64(), t["track"].clone()));
        }
        if seq >= 8 {
            break;
        }
        v = next(&mut seen);
    }

    // Every object served carries its track; the served objects are the
    // analysis's.
    let by_seq: HashMap<u64, &Value> = seen
        .iter()
        .map(|v| (v["frame"]["seq"].as_u64().unwrap(), v))
        .collect();
    for (seq, v) in &by_seq {
        let objects = v["objects"].as_array().unwrap();
        let (expected, _) = &scenes[*seq as usize];
        assert_eq!(objects.len(), expected.objects.len(), "frame {seq}");
        for (o, e) in objects.iter().zip(&expected.objects) {
            assert_eq!(o["bbox_px"], json!(e.bbox_px), "frame {seq}");
            assert!(o["track_id"].as_u64().unwrap() >= 1, "frame {seq}: {o}");
            assert!(
                o["stable_frames"].as_u64().unwrap() >= 1,
                "frame {seq}: {o}"
            );
        }
    }

    // Frame to frame, through the turn, each fibre seen alone keeps its
    // id, and no id moves to another fibre.
    let id_of = |seq: u64, fibre: usize| -> Option<u64> {
        let o = *scenes[seq as usize].1.get(&fibre)?;
        by_seq.get(&seq)?["objects"][o]["track_id"].as_u64()
    };
    let (mut kept, mut pairs) = (0, 0);
    let mut seqs: Vec<u64> = by_seq.keys().copied().collect();
    seqs.sort();
    for w in seqs.windows(2) {
        let mut owner_before: HashMap<u64, usize> = HashMap::new();
        for &f in &all {
            if let Some(id) = id_of(w[0], f) {
                owner_before.insert(id, f);
            }
        }
        for &f in &all {
            if let (Some(a), Some(b)) = (id_of(w[0], f), id_of(w[1], f)) {
                pairs += 1;
                kept += usize::from(a == b);
            }
            if let Some(b) = id_of(w[1], f) {
                if let Some(&before) = owner_before.get(&b) {
                    assert_eq!(before, f, "frames {w:?}: id {b} moved to another fibre");
                }
            }
        }
    }
    assert!(pairs >= 5 * 6, "only {pairs} associations");
    assert!(
        kept as f64 >= 0.95 * pairs as f64,
        "{kept}/{pairs} kept (announced after frame {announced_after:?})"
    );

    // `track` of a fibre still there: active, as served in that frame.
    let last = by_seq[&8];
    let survivor = last["objects"][0]["track_id"].as_u64().unwrap();
    let t = c.ask(json!({"cmd": "track", "id": survivor}));
    assert_eq!(t["track"]["state"], "active", "{t}");
    assert_eq!(t["seq"], 8, "{t}");
    assert_eq!(t["track"]["object"], last["objects"][0], "{t}");
    assert!(t["track"]["frames_seen"].as_u64().unwrap() >= 1, "{t}");

    // The grasped fibre: active at the turn, then lost for at most
    // `max_lost_frames` frames, then retired for good.
    let grasped_id = grasped_id.expect("the grasped fibre had an id at the turn");
    let states: Vec<&str> = grasped_states
        .iter()
        .map(|(_, s)| s["state"].as_str().unwrap())
        .collect();
    assert_eq!(states.first(), Some(&"active"), "{grasped_states:?}");
    assert_eq!(states.last(), Some(&"retired"), "{grasped_states:?}");
    assert!(states.contains(&"lost"), "{grasped_states:?}");
    let mut phase = 0;
    let mut lost_frames = 0;
    for (seq, s) in &grasped_states {
        let p = match s["state"].as_str().unwrap() {
            "active" => 0,
            "lost" => {
                let f = s["frames"].as_u64().unwrap();
                assert!(f > lost_frames && f <= 2, "frame {seq:?}: {s}");
                assert_eq!(s["last"]["track_id"], grasped_id);
                lost_frames = f;
                1
            }
            "retired" => 2,
            other => panic!("state {other}"),
        };
        assert!(p >= phase, "{grasped_states:?}");
        phase = p;
    }
    // No later fibre took the id.
    for v in &seen {
        if v["frame"]["seq"].as_u64().unwrap() >= 4 {
            for o in v["objects"].as_array().unwrap() {
                assert_ne!(o["track_id"].as_u64(), Some(grasped_id), "{o}");
            }
        }
    }
    drop(serve);
}
