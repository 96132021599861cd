//! Tracking through the real analysis: one synthetic scene rendered again
//! after drift and turns of the table, analysed, tracked, and the ids checked
//! against the scene's ground truth.

use fibregrasp::analysis::analyze;
use fibregrasp::eval::matching::match_scene;
use fibregrasp::synth::{generate, render_layout, Layout, SceneSpec};
use fibregrasp::track::{MotionSource, StageMove, Tracker, TrackingParams};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// Every fibre moves on its own by up to `max_px` and turns a little.
fn drifted(layout: &Layout, rng: &mut ChaCha8Rng, max_px: f64) -> Layout {
    let mut l = layout.clone();
    for f in &mut l.fibres {
        let (d, a): (f64, f64) = (
            rng.gen_range(0.0..=max_px),
            rng.gen_range(0.0..std::f64::consts::TAU),
        );
        let mid = f.points[f.points.len() / 2];
        *f = f.transformed(d * a.cos(), d * a.sin(), rng.gen_range(-0.5..0.5), mid);
    }
    l
}

/// The whole scene turned by `deg` about the ring's centre (the table's
/// axis), as a turn of the rotary table moves it.
fn turned(layout: &Layout, deg: f64) -> Layout {
    let centre = layout.ring.as_ref().expect("a ring").center;
    let mut l = layout.clone();
    for f in &mut l.fibres {
        *f = f.transformed(0.0, 0.0, deg, centre);
    }
    let (s, c) = deg.to_radians().sin_cos();
    for sp in &mut l.specks {
        let (x, y) = (sp.center[0] - centre[0], sp.center[1] - centre[1]);
        sp.center = [centre[0] + c * x - s * y, centre[1] + s * x + c * y];
    }
    l
}

/// Renders seven frames of scene `seed` — drift, an unannounced 30° turn,
/// an announced −90° turn about the table's axis, an announced 45° turn about
/// the ring found in the image — analyses and tracks them; returns (correct,
/// total) frame-to-frame associations.
fn track_sequence(spec: &SceneSpec, seed: u64) -> (usize, usize) {
    let params = spec.oracle_params();
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut tracker = Tracker::new(TrackingParams::default()).unwrap();

    let l0 = generate(spec, seed);
    let centre = l0.ring.as_ref().unwrap().center;
    let l1 = drifted(&l0, &mut rng, 3.0);
    let l2 = drifted(&turned(&l1, 30.0), &mut rng, 2.0);
    let l3 = drifted(&l2, &mut rng, 3.0);
    let l4 = drifted(&turned(&l3, -90.0), &mut rng, 2.0);
    let l5 = drifted(&l4, &mut rng, 3.0);
    let l6 = drifted(&turned(&l5, 45.0), &mut rng, 2.0);
    // The bench knows the table's axis in pixels (its calibration) ...
    let minus_90 = StageMove {
        rotation_deg: -90.0,
        center_px: Some(centre),
        translation_px: [0.0, 0.0],
    };
    // ... or leaves it to the ring found in the image.
    let plus_45 = StageMove {
        rotation_deg: 45.0,
        center_px: None,
        translation_px: [0.0, 0.0],
    };
    // (layout, announced move, turn in degrees if unannounced)
    let frames: Vec<(Layout, Option<StageMove>, Option<f64>)> = vec![
        (l0, None, None),
        (l1, None, None),
        (l2, None, Some(30.0)),
        (l3, None, None),
        (l4, Some(minus_90), None),
        (l5, None, None),
        (l6, Some(plus_45), None),
    ];

    let mut previous: Option<Vec<Option<u64>>> = None;
    let (mut associations, mut correct) = (0, 0);
    for (k, (layout, announced, unannounced_turn)) in frames.into_iter().enumerate() {
        let scene = render_layout(spec, &layout, seed, 1000 + k as u64);
        let mut result = analyze(&scene.image, &params);
        let summary = tracker.update(&mut result, announced.as_ref()).unwrap();
        let what = format!("seed {seed}, frame {k}: {summary:?}");
        if let Some(deg) = unannounced_turn {
            assert_eq!(summary.motion.source, MotionSource::Searched, "{what}");
            assert!(
                (summary.motion.motion.angle_deg() - deg).abs() < 1.0,
                "{what}"
            );
        } else if k > 0 {
            // Drift is within the tolerance of "no motion" and the announced
            // moves are right; the one about the ring's centre as found in
            // the image may need correcting by the search.
            if k != 6 {
                assert_ne!(summary.motion.source, MotionSource::Searched, "{what}");
            }
            let deg = announced.map_or(0.0, |m| m.rotation_deg);
            assert!(
                (summary.motion.motion.angle_deg() - deg).abs() < 1.0,
                "{what}"
            );
        }
        assert!(result.objects.iter().all(|o| o.track_id.is_some()));

        // The track id of each true fibre, through the object that is its
        // own and made of it alone. (When touching fibres form one blob that
        // later splits, only one piece can continue the blob's id.)
        let m = match_scene(&scene.truth, &result);
        let ids: Vec<Option<u64>> = m
            .fibres
            .iter()
            .map(|f| match (f.primary, f.owns_primary) {
                (Some(o), true) if m.multi_fibre(o, &scene.truth).len() <= 1 => {
                    result.objects[o].track_id
                }
                _ => None,
            })
            .collect();
        if let Some(prev) = &previous {
            for (a, b) in prev.iter().zip(&ids) {
                if let (Some(a), Some(b)) = (a, b) {
                    associations += 1;
                    correct += usize::from(a == b);
                }
            }
        }
        previous = Some(ids);
    }
    (correct, associations)
}

#[test]
fn fibres_keep_their_ids_through_drift_and_turns_of_the_table() {
    let (mut correct, mut associations) = (0, 0);
    for (seed, fibres) in [(301, 20..=30), (302, 40..=55)] {
        let spec = SceneSpec {
            fibres_min: *fibres.start(),
            fibres_max: *fibres.end(),
            ..SceneSpec::default()
        };
        let (c, a) = track_sequence(&spec, seed);
        assert!(a >= 6 * 12, "seed {seed}: only {a} associations");
        correct += c;
        associations += a;
    }
    assert!(
        correct as f64 >= 0.99 * associations as f64,
        "{correct}/{associations} associations correct"
    );
}

// ----- the tracker in the running service, over TCP -----

mod service {
    use std::collections::HashMap;
    use std::io::{BufRead, BufReader, Write};
    use std::net::{SocketAddr, TcpStream};
    use std::process::{Child, Stdio};
    use std::sync::mpsc;
    use std::time::Duration;

    use fibregrasp::analysis::analyze;
    use fibregrasp::contract::AnalysisResult;
    use fibregrasp::eval::matching::match_scene;
    use fibregrasp::params::AnalysisParams;
    use fibregrasp::synth::{generate, render_layout, Layout, SceneSpec};
    use serde_json::{json, Value};

    use super::turned;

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

    /// The binary, killed when the test ends however it ends.
    struct Serve(Child);

    impl Drop for Serve {
        fn drop(&mut self) {
            let _ = self.0.kill();
            let _ = self.0.wait();
        }
    }

    struct Client {
        reader: BufReader<TcpStream>,
        writer: TcpStream,
    }

    impl Client {
        fn connect(addr: SocketAddr) -> Client {
            let s = TcpStream::connect(addr).unwrap();
            s.set_read_timeout(Some(Duration::from_secs(60))).unwrap();
            Client {
                writer: s.try_clone().unwrap(),
                reader: BufReader::new(s),
            }
        }

        fn read(&mut self) -> Option<Value> {
            let mut line = String::new();
            match self.reader.read_line(&mut line) {
                Ok(n) if n > 0 => Some(serde_json::from_str(&line).expect("a JSON line")),
                _ => None,
            }
        }

        fn ask(&mut self, request: Value) -> Value {
            writeln!(self.writer, "{request}").unwrap();
            self.read().expect("an answer")
        }
    }

    fn code(v: &Value) -> &str {
        assert_eq!(v["ok"], false, "{v}");
        v["error"]["code"].as_str().unwrap()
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
                (Some(o), true) if m.multi_fibre(o, &scene.truth).len() <= 1 => {
                    Some((original[j], o))
                }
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
        let config = dir.path().join("fibregrasp.toml");
        std::fs::write(&config, CONFIG).unwrap();

        let mut child = crate::fibregrasp()
            .arg("serve")
            .arg("--config")
            .arg(&config)
            .args([
                "--listen",
                "127.0.0.1:0",
                "--fps",
                "1",
                "--once",
                "--replay",
            ])
            .arg(&frames)
            .env("RUST_LOG", "warn")
            .stdout(Stdio::piped())
            .spawn()
            .unwrap();
        let mut out = BufReader::new(child.stdout.take().unwrap());
        let serve = Serve(child);
        let mut line = String::new();
        out.read_line(&mut line).unwrap();
        let addr: SocketAddr = line
            .trim()
            .strip_prefix("listening on ")
            .unwrap_or_else(|| panic!("unexpected first line {line:?}"))
            .parse()
            .unwrap();

        // Every result, in order, from a subscriber on its own thread.
        let (results_tx, results) = mpsc::channel::<Value>();
        let mut sub = Client::connect(addr);
        assert_eq!(sub.ask(json!({"cmd": "subscribe"}))["subscribed"], true);
        std::thread::spawn(move || {
            while let Some(v) = sub.read() {
                if v.get("frame").is_some() && results_tx.send(v).is_err() {
                    break;
                }
            }
        });
        let mut c = Client::connect(addr);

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
}
