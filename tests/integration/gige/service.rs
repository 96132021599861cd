//! The service streaming from a simulated camera.

use super::*;

/// `fibregrasp serve --config config`, as a user runs it.
fn serve(config: &std::path::Path) -> Serve {
    Serve::builder().arg("--config").arg(config).start()
}

#[test]
fn serve_streams_from_the_camera_and_serves_the_scenes_results() {
    let _port = take_port();
    let spec = fibregrasp::synth::SceneSpec {
        width: 1200,
        height: 1000,
        ..Default::default()
    };
    let scenes: Vec<GrayImage> = (0..3)
        .map(|seed| fibregrasp::synth::render(&spec, 10 + seed).image)
        .collect();
    // What the analysis says about each scene, computed here directly.
    let params = fibregrasp::analysis::params::AnalysisParams::default();
    let expected: Vec<serde_json::Value> = scenes
        .iter()
        .map(|s| serde_json::to_value(fibregrasp::analysis::analyze(s, &params).objects).unwrap())
        .collect();
    assert!(
        expected.iter().any(|o| !o.as_array().unwrap().is_empty()),
        "the scenes should contain objects"
    );
    let cam = LoopbackCamera::start("FG-SERVE", scenes.clone()).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let config = dir.path().join("fibregrasp.toml");
    std::fs::write(
        &config,
        "[source]\nkind = \"gige\"\n\n[source.gige]\naddress = \"127.0.0.1\"\n\
         frame_rate_hz = 5.0\npacket_size = 60000\n",
    )
    .unwrap();
    let serve = serve(&config);
    let mut conn = serve.client();

    let ack = conn.ask(json!({"cmd": "subscribe"}));
    assert_eq!(ack["ok"], true, "{ack}");
    let mut matched = vec![false; scenes.len()];
    for _ in 0..6 {
        let r = conn.read();
        assert_eq!(r["ok"], true, "{r}");
        assert_eq!(r["source_state"], "running", "{r}");
        // The service's tracker adds `track_id` and `stable_frames`; the
        // analysis of one image has neither.
        let mut objects = r["objects"].clone();
        for o in objects.as_array_mut().unwrap() {
            let o = o.as_object_mut().unwrap();
            o.remove("track_id");
            o.remove("stable_frames");
        }
        let k = expected
            .iter()
            .position(|e| *e == objects)
            .unwrap_or_else(|| panic!("frame {}: objects of no scene", r["frame"]["seq"]));
        matched[k] = true;
    }
    assert!(
        matched.iter().all(|m| *m),
        "not every scene came through: {matched:?}"
    );

    // `status` names the camera we started and carries the stream counters.
    let mut conn = serve.client();
    let status = conn.ask(json!({"cmd": "status"}));
    let stats = &status["source"]["stats"];
    assert_eq!(status["source"]["state"], "running", "{status}");
    assert_eq!(stats["camera"]["serial"], cam.serial(), "{status}");
    assert!(
        stats["stream"]["completed"].as_u64().unwrap() >= 6,
        "{status}"
    );
    drop(serve);
}

/// A source that passes everything through and keeps the error of every
/// frame it skipped, so that a test sees what the pipeline only counts.
struct Recording<S> {
    inner: S,
    errors: Arc<Mutex<Vec<String>>>,
}

impl<S: FrameSource> FrameSource for Recording<S> {
    fn describe(&self) -> String {
        self.inner.describe()
    }
    fn next(&mut self) -> Next {
        let next = self.inner.next();
        if let Next::Skipped(e) = &next {
            self.errors.lock().unwrap().push(e.to_string());
        }
        next
    }
    fn state(&self) -> SourceState {
        self.inner.state()
    }
    fn stats(&self) -> serde_json::Value {
        self.inner.stats()
    }
}

/// [`wait_until`] of `done`, explained by `context` when it fails.
#[track_caller]
fn wait_explained(
    limit: Duration,
    what: &str,
    mut done: impl FnMut() -> bool,
    context: impl Fn() -> String,
) {
    wait_until(limit, what, || match done() {
        true => Ok(()),
        false => Err(context()),
    });
}

#[test]
fn frames_of_the_wrong_size_or_pixel_format_are_named_counted_and_skipped() {
    let _port = take_port();
    let scenes = scenes(2, 320, 240);
    let cam = LoopbackCamera::start("FG-BADFRAME", scenes.clone()).unwrap();
    let mut cfg = config(PixelFormatName::Mono8);
    cfg.frame_rate_hz = Some(20.0);
    let errors = Arc::new(Mutex::new(Vec::new()));
    let source = Recording {
        inner: GigeSource::new(cfg).unwrap(),
        errors: errors.clone(),
    };
    // Through the real pipeline, whose counters `status` reports.
    let hub = Arc::new(Hub::new(
        HubSettings {
            source_kind: "gige".into(),
            source_description: source.describe(),
            params: AnalysisParams::default(),
            allow_set_params: false,
            subscriber_queue: 16,
            stale_after: Duration::from_secs(2),
            timing_window: 100,
        },
        Default::default(),
    ));
    let pipeline =
        Pipeline::start(Box::new(source), hub.clone(), PipelineSettings::default()).unwrap();
    let status = || hub.status().to_string();
    let errors_seen = || format!("{:?}", errors.lock().unwrap());
    wait_explained(
        RECONNECT_LIMIT,
        "two frames analysed",
        || hub.counts().analysed >= 2,
        status,
    );
    let has_error = |needle: &str| errors.lock().unwrap().iter().any(|e| e.contains(needle));

    // Mid-stream, the camera sends narrower frames than it was configured for ...
    cam.set_sent_format(300, 240, PixelFormatName::Mono8)
        .unwrap();
    let wrong_size = "bad frame: frame of 300×240 pixels, the camera was configured for 320×240";
    wait_explained(
        RECONNECT_LIMIT,
        "a frame of the wrong size",
        || has_error(wrong_size),
        errors_seen,
    );
    // ... then frames of as many bytes in another pixel format ...
    cam.set_sent_format(160, 240, PixelFormatName::Mono16)
        .unwrap();
    let wrong_format =
        "bad frame: frame in pixel format Mono16 (0x01100007), the camera was configured for Mono8";
    wait_explained(
        RECONNECT_LIMIT,
        "a frame in the wrong pixel format",
        || has_error(wrong_format),
        errors_seen,
    );
    // ... and then what it was configured for again: the source went on.
    cam.restore_format();
    let analysed = hub.counts().analysed;
    wait_explained(
        RECONNECT_LIMIT,
        "good frames analysed again",
        || hub.counts().analysed >= analysed + 3,
        status,
    );
    let latest = hub.latest().unwrap();
    assert_eq!((latest.result.width, latest.result.height), (320, 240));
    let running = hub.status();
    assert_eq!(running["source"]["state"], "running", "{running}");
    pipeline.stop(Duration::from_secs(10));

    // `status` counts every skipped frame; the source's own counter, the
    // bad frames among them (the others would be frames damaged on the way).
    let status = hub.status();
    let errors = errors.lock().unwrap().clone();
    let bad = errors
        .iter()
        .filter(|e| e.starts_with("bad frame: "))
        .count() as u64;
    assert!(bad >= 2, "{errors:?}");
    assert_eq!(status["frames"]["skipped"], errors.len() as u64, "{status}");
    assert_eq!(status["source"]["stats"]["bad_frames"], bad, "{status}");
    assert_eq!(status["frames"]["failed"], 0, "{status}");
    crate::helpers::assert_counters_add_up(&status);
    eprintln!(
        "bad frames: {bad} of {} skipped, frames {}",
        errors.len(),
        status["frames"]
    );
    // Nothing but frames of the wrong size (the two sizes sent) or format.
    for e in errors.iter().filter(|e| e.starts_with("bad frame: ")) {
        assert!(
            e.starts_with("bad frame: frame of ") || e.starts_with(wrong_format),
            "{e}"
        );
    }
}

fn unix_ms(t: SystemTime) -> f64 {
    t.duration_since(UNIX_EPOCH).unwrap().as_secs_f64() * 1e3
}

/// A line a client received, with when it sent the request (for a poller)
/// and when the answer arrived.
#[derive(Clone)]
struct Seen {
    sent: SystemTime,
    at: SystemTime,
    v: serde_json::Value,
}

/// A client that asks `latest`, then `status`, every 100 ms, and keeps
/// every answer.
fn poller(
    addr: std::net::SocketAddr,
    stop: Arc<AtomicBool>,
    seen: Arc<Mutex<Vec<Seen>>>,
) -> std::thread::JoinHandle<()> {
    std::thread::spawn(move || {
        let mut c = crate::helpers::Client::connect(addr);
        while !stop.load(Ordering::Relaxed) {
            for cmd in ["latest", "status"] {
                let sent = SystemTime::now();
                let v = c.ask(json!({ "cmd": cmd }));
                let at = SystemTime::now();
                seen.lock().unwrap().push(Seen { sent, at, v });
            }
            std::thread::sleep(Duration::from_millis(100));
        }
    })
}

/// A subscriber that keeps every line until the service's last.
fn subscriber(
    addr: std::net::SocketAddr,
    seen: Arc<Mutex<Vec<Seen>>>,
) -> std::thread::JoinHandle<()> {
    std::thread::spawn(move || {
        let mut c = crate::helpers::Client::connect(addr);
        // Silence while the camera is away is normal: wait long.
        c.reader
            .get_ref()
            .set_read_timeout(Some(Duration::from_secs(600)))
            .unwrap();
        let ack = c.ask(json!({"cmd": "subscribe"}));
        assert_eq!(ack["subscribed"], true, "{ack}");
        loop {
            let v = c.read();
            let at = SystemTime::now();
            let last = v.get("event").is_some();
            seen.lock().unwrap().push(Seen { sent: at, at, v });
            if last {
                break;
            }
        }
    })
}

fn captured_ms(v: &serde_json::Value) -> Option<f64> {
    v["frame"]["captured_unix_ms"].as_f64()
}

/// Results are never called fresh unless the source runs and the frame is
/// younger than `pipeline.stale_after_ms`.
fn assert_fresh_only_when_it_is(v: &serde_json::Value, stale_after_ms: f64) {
    if v["fresh"] == true {
        assert_eq!(v["source_state"], "running", "{v}");
        assert!(v["age_ms"].as_f64().unwrap() <= stale_after_ms, "{v}");
    }
}

#[test]
fn the_service_rides_out_ten_camera_losses_and_never_serves_a_stale_result_as_fresh() {
    const CYCLES: usize = 10;
    const STALE_AFTER_MS: f64 = 1000.0;
    let _port = take_port();
    let scenes = scenes(3, 320, 240);
    let dir = tempfile::tempdir().unwrap();
    let config = dir.path().join("fibregrasp.toml");
    std::fs::write(
        &config,
        format!(
            "[source]\nkind = \"gige\"\n\n[source.gige]\naddress = \"127.0.0.1\"\n\
             frame_rate_hz = 10.0\npacket_size = 8192\nwatchdog_ms = 1500\n\
             reconnect_max_ms = 500\n\n[pipeline]\nstale_after_ms = {STALE_AFTER_MS}\n"
        ),
    )
    .unwrap();
    // The service starts before any camera: it keeps trying.
    let mut serve = serve(&config);
    let stop = Arc::new(AtomicBool::new(false));
    let polls = Arc::new(Mutex::new(Vec::<Seen>::new()));
    let subs = Arc::new(Mutex::new(Vec::<Seen>::new()));
    let poll_thread = poller(serve.addr, stop.clone(), polls.clone());
    let sub_thread = subscriber(serve.addr, subs.clone());
    let last_status = |polls: &Arc<Mutex<Vec<Seen>>>| {
        polls
            .lock()
            .unwrap()
            .iter()
            .rev()
            .find(|s| s.v.get("source").is_some())
            .cloned()
    };

    // Before any camera: `status` says the source is not running yet.
    wait_explained(
        LOSS_LIMIT,
        "a first status",
        || last_status(&polls).is_some(),
        || "none".into(),
    );
    let first = last_status(&polls).unwrap().v;
    let state = first["source"]["state"].as_str().unwrap();
    assert!(state == "starting" || state == "reconnecting", "{first}");
    // Each absence: from the loss reported by `status` to the next start.
    let mut away: Vec<(SystemTime, SystemTime)> = Vec::new();
    let mut camera = None;
    for k in 0..=CYCLES {
        let serial = format!("FG-LOSS{k:02}");
        while !loopback::port_is_free() {
            std::thread::sleep(Duration::from_millis(20));
        }
        let started = SystemTime::now();
        camera = Some(LoopbackCamera::start(&serial, scenes.clone()).unwrap());
        // Reconnected: the subscriber has results of frames this camera
        // sent, and `status` runs and names it.
        wait_explained(
            RECONNECT_LIMIT,
            &format!("cycle {k}: streaming from {serial}"),
            || {
                let fresh_result = subs
                    .lock()
                    .unwrap()
                    .iter()
                    .filter(|s| captured_ms(&s.v).is_some_and(|c| c > unix_ms(started)))
                    .count()
                    >= 3;
                let status = last_status(&polls);
                fresh_result
                    && status.is_some_and(|s| {
                        s.v["source"]["state"] == "running"
                            && s.v["source"]["stats"]["camera"]["serial"] == serial.as_str()
                    })
            },
            || format!("{:?}", last_status(&polls).map(|s| s.v)),
        );
        assert!(
            serve.child.try_wait().unwrap().is_none(),
            "the service exited"
        );
        if k == CYCLES {
            break;
        }
        // Gone: `status` says so.
        drop(camera.take());
        let killed = SystemTime::now();
        let mut noticed = None;
        wait_explained(
            LOSS_LIMIT,
            &format!("cycle {k}: the loss reported"),
            || {
                noticed = polls
                    .lock()
                    .unwrap()
                    .iter()
                    .find(|s| s.sent > killed && s.v["source"]["state"] == "reconnecting")
                    .map(|s| s.at);
                noticed.is_some()
            },
            || format!("{:?}", last_status(&polls).map(|s| s.v)),
        );
        // Away a while longer, the clients asking all along.
        std::thread::sleep(Duration::from_millis(1500));
        assert!(
            serve.child.try_wait().unwrap().is_none(),
            "the service exited"
        );
        away.push((noticed.unwrap(), SystemTime::now()));
    }
    let final_status = serve.client().ask(json!({"cmd": "status"}));
    stop.store(true, Ordering::Relaxed);
    poll_thread
        .join()
        .expect("the poller was answered throughout");
    serve.terminate();
    sub_thread
        .join()
        .expect("the subscriber was served throughout");
    let exit = serve.wait_exit(Duration::from_secs(30));
    assert!(exit.success(), "{exit:?}");
    drop(camera);

    // Every loss noticed and followed by a connection (a frame held up past
    // the watchdog on a very busy machine would add one of each).
    let stats = &final_status["source"]["stats"];
    let (losses, connects) = (
        stats["losses"].as_u64().unwrap(),
        stats["connects"].as_u64().unwrap(),
    );
    assert!(losses >= CYCLES as u64, "{final_status}");
    assert_eq!(connects, losses + 1, "{final_status}");
    assert_eq!(stats["camera"]["serial"], format!("FG-LOSS{CYCLES:02}"));
    assert_eq!(final_status["frames"]["failed"], 0, "{final_status}");
    crate::helpers::assert_counters_add_up(&final_status);

    let within =
        |t: f64, (from, to): &(SystemTime, SystemTime)| t > unix_ms(*from) && t < unix_ms(*to);
    // The subscriber: results in order, none of a frame from no camera.
    let subs = subs.lock().unwrap().clone();
    assert_eq!(subs.last().unwrap().v["event"], "shutdown");
    let results: Vec<&Seen> = subs.iter().filter(|s| s.v.get("frame").is_some()).collect();
    for w in results.windows(2) {
        let (a, b) = (
            w[0].v["frame"]["seq"].as_u64(),
            w[1].v["frame"]["seq"].as_u64(),
        );
        assert!(b > a, "subscriber: {a:?} then {b:?}");
    }
    for s in &results {
        assert_eq!(s.v["ok"], true, "{}", s.v);
        assert_fresh_only_when_it_is(&s.v, STALE_AFTER_MS);
        let c = captured_ms(&s.v).unwrap();
        assert!(
            !away.iter().any(|a| within(c, a)),
            "a frame from no camera: {}",
            s.v["frame"]
        );
    }

    // The poller: every status adds up; while the camera was away, `latest`
    // said so, was never fresh, and aged.
    let polls = polls.lock().unwrap().clone();
    let mut states = Vec::new();
    for s in polls.iter().filter(|s| s.v.get("source").is_some()) {
        crate::helpers::assert_counters_add_up(&s.v);
        let state = s.v["source"]["state"].as_str().unwrap().to_string();
        if states.last() != Some(&state) {
            states.push(state);
        }
    }
    let latest: Vec<&Seen> = polls
        .iter()
        .filter(|s| s.v.get("frame").is_some())
        .collect();
    for s in &latest {
        assert_fresh_only_when_it_is(&s.v, STALE_AFTER_MS);
    }
    for (i, a) in away.iter().enumerate() {
        let during: Vec<&&Seen> = latest
            .iter()
            .filter(|s| s.sent > a.0 && s.at < a.1)
            .collect();
        assert!(!during.is_empty(), "absence {i}: no `latest` asked");
        for s in &during {
            assert_eq!(
                (&s.v["source_state"], &s.v["fresh"]),
                (&json!("reconnecting"), &json!(false)),
                "absence {i}: {}",
                s.v
            );
            assert!(
                captured_ms(&s.v).unwrap() < unix_ms(a.0),
                "absence {i}: {}",
                s.v["frame"]
            );
        }
        for w in during.windows(2) {
            if w[0].v["frame"]["seq"] == w[1].v["frame"]["seq"] {
                assert!(
                    w[1].v["age_ms"].as_f64() > w[0].v["age_ms"].as_f64(),
                    "absence {i}: the age did not grow: {} then {}",
                    w[0].v["age_ms"],
                    w[1].v["age_ms"]
                );
            }
        }
    }
    // `status` showed each state, every cycle.
    let runs = states.iter().filter(|s| *s == "running").count();
    let reconnects = states.iter().filter(|s| *s == "reconnecting").count();
    assert!(runs > CYCLES && reconnects >= CYCLES, "{states:?}");
    eprintln!(
        "{CYCLES} camera losses: {} `latest`/`status` answers, {} results to the subscriber, states {:?}..., final {}",
        polls.len(),
        results.len(),
        &states[..states.len().min(6)],
        final_status["frames"]
    );
}
