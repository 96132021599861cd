//! The `gige` source alone against the simulators.

use super::*;

#[test]
fn full_manta_frames_arrive_byte_identical_over_gvsp() {
    let _port = take_port();
    let (w, h) = (2452, 2056);
    // Synthetic fibre scenes of the bench's size.
    let spec = fibregrasp::synth::SceneSpec {
        width: w,
        height: h,
        ..Default::default()
    };
    let scenes: Vec<GrayImage> = (0..3)
        .map(|seed| fibregrasp::synth::render(&spec, seed).image)
        .collect();
    let cam = LoopbackCamera::start("FG-FULL", scenes.clone()).unwrap();
    let mut cfg = config(PixelFormatName::Mono8);
    cfg.width = Some(w);
    cfg.height = Some(h);
    cfg.frame_rate_hz = Some(9.0);
    // The kernel charges each datagram's buffer overhead to the socket's
    // receive buffer; on loopback, large packets keep a full frame within
    // this machine's net.core.rmem_max (see the gige_loopback benchmark).
    cfg.packet_size = Some(60_000);
    let mut source = GigeSource::new(cfg).unwrap();
    let (frames, states) = collect(&mut source, 6, Duration::from_secs(30));
    let stats = source.stats();
    assert_eq!(frames.len(), 6, "states {states:?}, stats {stats}");
    let id = source.identity().unwrap();
    assert_eq!(
        (id.serial.as_str(), id.width, id.height),
        (cam.serial(), w, h)
    );
    assert_frames_are_scenes(&frames, &scenes);
    // Every scene went over the wire and came back.
    for s in &scenes {
        assert!(frames.iter().any(|f| f.image.as_raw() == s.as_raw()));
    }
    assert_eq!(source.state(), SourceState::Running);
    assert_eq!(stats["frames"], 6);
    assert!(
        stats["stream"]["completed"].as_u64().unwrap() >= 6,
        "{stats}"
    );
    eprintln!("full frames: {stats}");
}

#[test]
fn mono16_frames_are_reduced_to_eight_bits_by_the_shift() {
    let _port = take_port();
    let scenes = scenes(2, 320, 240);
    let cam = LoopbackCamera::start("FG-MONO16", scenes.clone()).unwrap();
    let mut cfg = config(PixelFormatName::Mono16);
    cfg.frame_rate_hz = Some(20.0);
    // The simulator puts the scene in the high byte and 0x5a in the low
    // byte: shifting by 8 must give the scene exactly.
    cfg.shift = Some(8);
    let mut source = GigeSource::new(cfg).unwrap();
    let (frames, states) = collect(&mut source, 4, Duration::from_secs(15));
    assert_eq!(
        frames.len(),
        4,
        "states {states:?}, stats {}",
        source.stats()
    );
    assert_eq!(source.identity().unwrap().serial, cam.serial());
    assert_eq!(source.identity().unwrap().pixel_format, "Mono16");
    assert_frames_are_scenes(&frames, &scenes);
}

#[test]
fn features_the_camera_lacks_or_rejects_are_errors_naming_them() {
    let _port = take_port();
    let _cam = LoopbackCamera::start("FG-FEAT", scenes(1, 320, 240)).unwrap();
    let cases: Vec<(GigeConfig, &str, &str)> = vec![
        (
            GigeConfig {
                features: [("NoSuchFeature".to_string(), toml::Value::Integer(1))].into(),
                ..config(PixelFormatName::Mono8)
            },
            "NoSuchFeature",
            "features.NoSuchFeature",
        ),
        (
            GigeConfig {
                width: Some(5000),
                ..config(PixelFormatName::Mono8)
            },
            "Width",
            "source.gige.width",
        ),
        (
            GigeConfig {
                pixel_format: PixelFormatName::Mono12Packed,
                ..config(PixelFormatName::Mono8)
            },
            "PixelFormat",
            "source.gige.pixel_format",
        ),
    ];
    for (cfg, feature, key) in cases {
        let mut source = GigeSource::new(cfg).unwrap();
        let t0 = Instant::now();
        while !matches!(source.state(), SourceState::Error(_))
            && t0.elapsed() < Duration::from_secs(10)
        {
            assert!(
                !matches!(source.next(), Next::Frame(_)),
                "{feature}: a frame despite the error"
            );
        }
        let SourceState::Error(msg) = source.state() else {
            panic!("{feature}: no error, state {:?}", source.state());
        };
        assert!(
            msg.contains(&format!("`{feature}`")) && msg.contains(key),
            "{msg}"
        );
    }
    // A good configuration on the same camera streams: the errors were the
    // configuration's, not the camera's.
    let mut source = GigeSource::new(config(PixelFormatName::Mono8)).unwrap();
    let (frames, _) = collect(&mut source, 1, Duration::from_secs(10));
    assert_eq!(frames.len(), 1);
}

#[test]
fn a_killed_and_restarted_camera_is_reconnected() {
    let _port = take_port();
    let mut cfg = config(PixelFormatName::Mono8);
    // Short enough to keep the test quick, long enough that a busy machine
    // delaying a frame is not taken for a loss.
    cfg.watchdog_ms = 1500;
    cfg.reconnect_max_ms = 1000;
    let mut source = GigeSource::new(cfg).unwrap();
    let mut states = vec![source.state()];
    let record = |source: &GigeSource, states: &mut Vec<SourceState>| {
        let s = source.state();
        if states.last() != Some(&s) {
            states.push(s);
        }
    };
    let mut camera = External::start(&serial("K"), &[]);
    let mut expected_serial = String::new();
    for round in 0..4 {
        // Streaming from this camera (the one we started, by its serial).
        let t0 = Instant::now();
        let mut frames = 0;
        while frames < 3 {
            assert!(
                t0.elapsed() < RECONNECT_LIMIT,
                "round {round}: no frames within {RECONNECT_LIMIT:?} of the camera's start; states {states:?}, stats {}",
                source.stats()
            );
            if let Next::Frame(_) = source.next() {
                if frames == 0 {
                    eprintln!(
                        "round {round}: first frame {:?} after the camera started",
                        t0.elapsed()
                    );
                }
                frames += 1;
            }
            record(&source, &mut states);
        }
        assert_eq!(source.state(), SourceState::Running);
        let serial_now = source.identity().unwrap().serial.clone();
        assert_ne!(
            serial_now, expected_serial,
            "round {round}: still the old camera"
        );
        expected_serial = serial_now;
        if round == 3 {
            break;
        }
        // Kill it: the watchdog notices, the state says so.
        let killed = std::time::SystemTime::now();
        camera.kill();
        let t0 = Instant::now();
        while !matches!(source.state(), SourceState::Reconnecting(_)) {
            assert!(
                t0.elapsed() < LOSS_LIMIT,
                "round {round}: loss not noticed; states {states:?}"
            );
            // Frames already received may still be queued; none is newer.
            if let Next::Frame(f) = source.next() {
                assert!(f.captured <= killed, "a frame from a dead camera");
            }
            record(&source, &mut states);
        }
        // Away for a while (the source keeps retrying), then back, with a
        // new serial so that we know which one answers.
        let t0 = Instant::now();
        while t0.elapsed() < Duration::from_millis(1500) {
            assert!(
                !matches!(source.next(), Next::Frame(_)),
                "a frame from no camera"
            );
            record(&source, &mut states);
        }
        assert!(
            matches!(source.state(), SourceState::Reconnecting(_)),
            "{states:?}"
        );
        camera = External::start(&serial("K"), &[]);
    }
    // Three kills, each noticed and followed by a connection. A frame held
    // up for longer than the watchdog on a very busy machine would be one
    // loss more, and one connection more: the two still agree.
    let stats = source.stats();
    let (losses, connects) = (
        stats["losses"].as_u64().unwrap(),
        stats["connects"].as_u64().unwrap(),
    );
    assert!(losses >= 3, "{stats}");
    assert_eq!(connects, losses + 1, "{stats}");
    let seen = |p: fn(&SourceState) -> bool| states.iter().any(p);
    assert!(seen(|s| *s == SourceState::Starting), "{states:?}");
    assert!(seen(|s| *s == SourceState::Running), "{states:?}");
    assert!(
        seen(|s| matches!(s, SourceState::Reconnecting(_))),
        "{states:?}"
    );
    drop(camera);
}

#[test]
fn damaged_frames_are_counted_and_never_delivered() {
    let _port = take_port();
    // 3 % of the packets lost and never resent: about two frames in three
    // (at 33 packets each) are damaged.
    let camera = External::start(&serial("L"), &["--gvsp-lost-ratio", "30"]);
    let mut cfg = config(PixelFormatName::Mono8);
    cfg.packet_resend = false;
    let mut source = GigeSource::new(cfg).unwrap();
    let (frames, states) = collect(&mut source, 15, Duration::from_secs(30));
    let stats = source.stats();
    assert_eq!(frames.len(), 15, "states {states:?}, stats {stats}");
    assert!(stats["failed_total"].as_u64().unwrap() > 0, "{stats}");
    assert!(
        stats["stream"]["missing_packets"].as_u64().unwrap() > 0,
        "{stats}"
    );
    // The simulator's picture is a diagonal ramp (a pixel depends on x + y
    // only); a frame patched from two frames, or with a hole, is not.
    for f in &frames {
        let img = &f.image;
        let (w, h) = img.dimensions();
        for y in 0..h - 1 {
            for x in 0..w - 1 {
                assert_eq!(
                    img.get_pixel(x + 1, y),
                    img.get_pixel(x, y + 1),
                    "frame {} damaged at ({x}, {y})",
                    f.seq
                );
            }
        }
    }
    drop(camera);
    eprintln!("lossy: {stats}");
}
