//! The live view's pictures over real TCP and HTTP on 127.0.0.1: the
//! `snapshot` command and `GET /snapshot.png`, with a replay source of
//! generated scenes through the real pipeline.

use std::io::{BufRead, BufReader, Read, Write};
use std::net::{SocketAddr, TcpStream};
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use base64::Engine as _;
use fibregrasp::config::{PipelineConfig, RawConfig, SourceKind, WebConfig};
use fibregrasp::contract::AnalysisResult;
use fibregrasp::imageio::ImageLimits;
use fibregrasp::params::AnalysisParams;
use fibregrasp::service::{LocalService, Service};
use fibregrasp::source::replay::ReplaySource;
use fibregrasp::synth::SceneSpec;
use image::GrayImage;
use serde_json::{json, Value};

// ----- helpers, shared with the browser test -----

/// Generated scenes written as PNG files, with what they are.
pub struct Scenes {
    /// The files, in playing order (frame `seq` shows `files[seq % n]`).
    pub files: Vec<PathBuf>,
    /// Their pixels.
    pub images: Vec<GrayImage>,
    /// The parameters they are analysed with.
    pub params: AnalysisParams,
}

impl Scenes {
    /// `n` scenes of `width`x`height` px at 22 µm/px (so that the 16 mm ring fits).
    pub fn write(dir: &Path, n: u64, width: u32, height: u32) -> Scenes {
        let spec = SceneSpec {
            width,
            height,
            um_per_px: 22.0,
            fibres_min: 5,
            fibres_max: 9,
            ..SceneSpec::default()
        };
        let mut files = Vec::new();
        let mut images = Vec::new();
        for i in 0..n {
            let scene = fibregrasp::synth::render(&spec, 40 + i);
            let p = dir.join(format!("scene{i:02}.png"));
            scene.image.save(&p).unwrap();
            files.push(p);
            images.push(scene.image);
        }
        Scenes {
            files,
            images,
            params: spec.oracle_params(),
        }
    }

    /// What the service finds in scene `i`.
    pub fn analysis(&self, i: usize) -> AnalysisResult {
        fibregrasp::analysis::analyze(&self.images[i], &self.params)
    }
}

/// The service in this process: replay → pipeline → hub, with the TCP
/// server and the web page on one tokio runtime, as `fibregrasp serve` wires them.
pub struct LiveService {
    /// The web page (the TCP/JSON endpoint is `addr`).
    pub web: SocketAddr,
    service: LocalService,
}

impl std::ops::Deref for LiveService {
    type Target = LocalService;
    fn deref(&self) -> &LocalService {
        &self.service
    }
}

impl LiveService {
    /// Replays `files` at `fps` (looping unless `once`).
    pub fn start(files: Vec<PathBuf>, params: AnalysisParams, fps: f64, once: bool) -> LiveService {
        let source = ReplaySource::from_files(files, fps, once, ImageLimits::default()).unwrap();
        let cfg = RawConfig {
            analysis: params,
            pipeline: PipelineConfig {
                stale_after_ms: 5000,
                ..PipelineConfig::default()
            },
            web: WebConfig {
                enabled: true,
                max_render_rate: 20.0,
                max_viewers: 8,
                ..WebConfig::default()
            },
            ..RawConfig::default()
        };
        let service = Service::builder(&cfg.validate().unwrap())
            .source(SourceKind::Replay, Box::new(source))
            .without_tracking()
            .build()
            .unwrap()
            .start_local()
            .unwrap();
        LiveService {
            web: service.web_addr.unwrap(),
            service,
        }
    }

    /// Waits until a `once` replay has played and analysed everything.
    pub fn wait_until_played(&self, n: u64) {
        let deadline = Instant::now() + Duration::from_secs(60);
        loop {
            let c = self.hub.counts();
            if c.received >= n && c.in_flight == 0 {
                return;
            }
            assert!(Instant::now() < deadline, "not played: {c:?}");
            std::thread::sleep(Duration::from_millis(10));
        }
    }
}

/// One request line, one response line.
fn ask(addr: SocketAddr, request: Value) -> Value {
    let s = TcpStream::connect(addr).unwrap();
    s.set_read_timeout(Some(Duration::from_secs(30))).unwrap();
    let mut w = s.try_clone().unwrap();
    writeln!(w, "{request}").unwrap();
    let mut line = String::new();
    BufReader::new(s).read_line(&mut line).unwrap();
    serde_json::from_str(&line).unwrap_or_else(|e| panic!("not JSON ({e}): {line}"))
}

/// The PNG of a `snapshot` response, decoded, after checking its fields.
fn picture(v: &Value) -> image::DynamicImage {
    assert_eq!(v["ok"], true, "{v}");
    assert_eq!(v["format"], "png");
    let png = base64::engine::general_purpose::STANDARD
        .decode(v["png_base64"].as_str().unwrap())
        .unwrap();
    assert_eq!(&png[..8], b"\x89PNG\r\n\x1a\n", "not a PNG file");
    let img = image::load_from_memory_with_format(&png, image::ImageFormat::Png).unwrap();
    assert_eq!(
        (img.width(), img.height()),
        (
            v["width"].as_u64().unwrap() as u32,
            v["height"].as_u64().unwrap() as u32
        ),
        "the response names another size than the picture has"
    );
    img
}

/// A plain HTTP/1.1 GET: status, headers (lower-case names), body.
pub fn http_get(addr: SocketAddr, path: &str) -> (u16, Vec<(String, String)>, Vec<u8>) {
    let mut s = TcpStream::connect(addr).unwrap();
    s.set_read_timeout(Some(Duration::from_secs(30))).unwrap();
    write!(
        s,
        "GET {path} HTTP/1.1\r\nHost: {addr}\r\nConnection: close\r\n\r\n"
    )
    .unwrap();
    let mut raw = Vec::new();
    s.read_to_end(&mut raw).unwrap();
    let split = raw
        .windows(4)
        .position(|w| w == b"\r\n\r\n")
        .expect("no header end");
    let head = String::from_utf8_lossy(&raw[..split]).to_string();
    let mut lines = head.lines();
    let status: u16 = lines
        .next()
        .unwrap()
        .split(' ')
        .nth(1)
        .unwrap()
        .parse()
        .unwrap();
    let headers: Vec<(String, String)> = lines
        .filter_map(|l| l.split_once(':'))
        .map(|(k, v)| (k.trim().to_ascii_lowercase(), v.trim().to_string()))
        .collect();
    let mut body = raw[split + 4..].to_vec();
    if headers
        .iter()
        .any(|(k, v)| k == "transfer-encoding" && v == "chunked")
    {
        body = unchunk(&body);
    }
    (status, headers, body)
}

fn unchunk(mut b: &[u8]) -> Vec<u8> {
    let mut out = Vec::new();
    loop {
        let eol = b.windows(2).position(|w| w == b"\r\n").unwrap();
        let n = usize::from_str_radix(std::str::from_utf8(&b[..eol]).unwrap().trim(), 16).unwrap();
        if n == 0 {
            return out;
        }
        out.extend_from_slice(&b[eol + 2..eol + 2 + n]);
        b = &b[eol + 2 + n + 2..];
    }
}

fn header<'a>(h: &'a [(String, String)], name: &str) -> Option<&'a str> {
    h.iter().find(|(k, _)| k == name).map(|(_, v)| v.as_str())
}

// ----- tests -----

#[test]
fn snapshot_is_a_png_of_the_frame_with_its_overlay_scale_and_crop() {
    let dir = tempfile::tempdir().unwrap();
    let scenes = Scenes::write(dir.path(), 1, 400, 300);
    let svc = LiveService::start(scenes.files.clone(), scenes.params.clone(), 50.0, true);
    svc.wait_until_played(1);
    assert_eq!(
        svc.pictures.renders(),
        0,
        "nothing is drawn while nobody asks"
    );

    let whole = ask(svc.addr, json!({"cmd": "snapshot"}));
    let img = picture(&whole).to_rgb8();
    assert_eq!(img.dimensions(), (400, 300));
    assert_eq!(whole["seq"], 0);
    assert!(
        whole["captured_unix_ms"].as_f64().unwrap() > 1.0e12,
        "{}",
        whole["captured_unix_ms"]
    );

    // The raw frame is the scene's pixels, exactly.
    let raw = picture(&ask(svc.addr, json!({"cmd": "snapshot", "raw": true}))).to_luma8();
    assert_eq!(raw, scenes.images[0]);
    // The overlay draws over them (ring, legend, skeletons).
    let grey = image::DynamicImage::ImageLuma8(scenes.images[0].clone()).to_rgb8();
    let drawn = img
        .pixels()
        .zip(grey.pixels())
        .filter(|(a, b)| a != b)
        .count();
    assert!(drawn > 500, "only {drawn} pixels differ from the frame");
    // The overlay is the one of the frame's analysis.
    let expected =
        fibregrasp::overlay::draw(&scenes.images[0], &scenes.analysis(0), &Default::default());
    assert_eq!(img, expected);

    let half = picture(&ask(svc.addr, json!({"cmd": "snapshot", "scale": 0.5})));
    assert_eq!((half.width(), half.height()), (200, 150));
    let crop = ask(
        svc.addr,
        json!({"cmd": "snapshot", "crop": [100, 50, 120, 80]}),
    );
    let cropped = picture(&crop).to_rgb8();
    assert_eq!(cropped.dimensions(), (120, 80));
    assert_eq!(crop["crop"], json!([100, 50, 120, 80]));
    assert_eq!(
        cropped,
        image::imageops::crop_imm(&img, 100, 50, 120, 80).to_image()
    );
    let both = picture(&ask(
        svc.addr,
        json!({"cmd": "snapshot", "crop": [100, 50, 120, 80], "scale": 0.25, "raw": true}),
    ));
    assert_eq!((both.width(), both.height()), (30, 20));

    // A highlighted object is drawn with the evidence of its reason.
    use fibregrasp::overlay::{OverlayStyle, EVIDENCE_COLOUR};
    let has_evidence = |p: &image::RgbImage| p.pixels().any(|c| *c == EVIDENCE_COLOUR);
    assert!(!has_evidence(&img), "evidence drawn without a highlight");
    let result = scenes.analysis(0);
    let lit = |id: u32| OverlayStyle {
        highlight: Some(id),
        ..OverlayStyle::default()
    };
    let id = (0..result.objects.len() as u32)
        .find(|&id| {
            has_evidence(&fibregrasp::overlay::draw(
                &scenes.images[0],
                &result,
                &lit(id),
            ))
        })
        .expect("an object with evidence to draw");
    let shown = picture(&ask(svc.addr, json!({"cmd": "snapshot", "highlight": id}))).to_rgb8();
    assert!(has_evidence(&shown));
    assert_eq!(
        shown,
        fibregrasp::overlay::draw(&scenes.images[0], &result, &lit(id))
    );
}

#[test]
fn bad_snapshot_options_are_errors_naming_the_option() {
    let dir = tempfile::tempdir().unwrap();
    let scenes = Scenes::write(dir.path(), 1, 200, 160);
    let svc = LiveService::start(scenes.files.clone(), scenes.params.clone(), 50.0, true);
    svc.wait_until_played(1);
    for (request, names) in [
        (json!({"cmd": "snapshot", "scale": 0}), "scale"),
        (json!({"cmd": "snapshot", "scale": 5}), "scale"),
        (json!({"cmd": "snapshot", "scale": "big"}), "`scale`"),
        (json!({"cmd": "snapshot", "crop": [0, 0, 201, 10]}), "crop"),
        (
            json!({"cmd": "snapshot", "crop": [190, 150, 20, 20]}),
            "200x160",
        ),
        (json!({"cmd": "snapshot", "crop": [0, 0, 0, 10]}), "crop"),
        (json!({"cmd": "snapshot", "crop": [1, 2, 3]}), "crop"),
        (json!({"cmd": "snapshot", "crop": [-1, 0, 5, 5]}), "crop"),
        (
            json!({"cmd": "snapshot", "raw": true, "highlight": 1}),
            "highlight",
        ),
        (json!({"cmd": "snapshot", "sharpen": true}), "sharpen"),
    ] {
        let v = ask(svc.addr, request.clone());
        assert_eq!(v["ok"], false, "{request}: {v}");
        assert_eq!(v["error"]["code"], "bad_request", "{request}: {v}");
        let message = v["error"]["message"].as_str().unwrap();
        assert!(message.contains(names), "{request}: {message}");
    }
    // The connection's server still answers.
    picture(&ask(svc.addr, json!({"cmd": "snapshot"})));
}

#[test]
fn viewers_of_one_frame_share_one_picture() {
    let dir = tempfile::tempdir().unwrap();
    let scenes = Scenes::write(dir.path(), 1, 300, 200);
    let svc = LiveService::start(scenes.files.clone(), scenes.params.clone(), 50.0, true);
    svc.wait_until_played(1);
    let viewers: Vec<_> = (0..5)
        .map(|_| {
            let addr = svc.addr;
            std::thread::spawn(move || ask(addr, json!({"cmd": "snapshot", "scale": 0.5})))
        })
        .collect();
    let answers: Vec<Value> = viewers.into_iter().map(|t| t.join().unwrap()).collect();
    for a in &answers {
        assert_eq!(a["png_base64"], answers[0]["png_base64"]);
    }
    // Over HTTP too: the same picture, from the same cache.
    let (status, headers, body) = http_get(svc.web, "/snapshot.png?scale=0.5");
    assert_eq!(status, 200);
    assert_eq!(header(&headers, "content-type"), Some("image/png"));
    assert_eq!(header(&headers, "x-frame-seq"), Some("0"));
    let b64 = base64::engine::general_purpose::STANDARD.encode(&body);
    assert_eq!(b64, answers[0]["png_base64"].as_str().unwrap());
    assert_eq!(
        svc.pictures.renders(),
        1,
        "six viewers of one picture: one rendering"
    );
    // Another option is another picture.
    picture(&ask(svc.addr, json!({"cmd": "snapshot", "scale": 0.25})));
    assert_eq!(svc.pictures.renders(), 2);
}

#[test]
fn the_web_endpoints_serve_pictures_results_and_errors() {
    let dir = tempfile::tempdir().unwrap();
    let scenes = Scenes::write(dir.path(), 1, 320, 240);
    let svc = LiveService::start(scenes.files.clone(), scenes.params.clone(), 50.0, true);
    svc.wait_until_played(1);

    let (status, headers, body) = http_get(svc.web, "/snapshot.png?scale=0.5&crop=40,20,200,100");
    assert_eq!(status, 200, "{}", String::from_utf8_lossy(&body));
    assert_eq!(header(&headers, "x-frame-seq"), Some("0"));
    let img = image::load_from_memory_with_format(&body, image::ImageFormat::Png).unwrap();
    assert_eq!((img.width(), img.height()), (100, 50));
    let (_, _, body) = http_get(svc.web, "/snapshot.png?raw=true");
    let raw = image::load_from_memory(&body).unwrap().to_luma8();
    assert_eq!(raw, scenes.images[0]);

    for (path, names) in [
        ("/snapshot.png?scale=0", "scale"),
        ("/snapshot.png?scale=x", "scale"),
        ("/snapshot.png?crop=1,2,3", "crop"),
        ("/snapshot.png?crop=300,0,100,10", "320x240"),
        ("/snapshot.png?zoom=2", "zoom"),
    ] {
        let (status, headers, body) = http_get(svc.web, path);
        assert_eq!(status, 400, "{path}");
        assert_eq!(header(&headers, "content-type"), Some("application/json"));
        let v: Value = serde_json::from_slice(&body).unwrap();
        assert_eq!(v["error"]["code"], "bad_request", "{path}: {v}");
        assert!(
            v["error"]["message"].as_str().unwrap().contains(names),
            "{path}: {v}"
        );
    }

    let (status, _, body) = http_get(svc.web, "/latest.json");
    assert_eq!(status, 200);
    let latest: Value = serde_json::from_slice(&body).unwrap();
    let expected = serde_json::to_value(scenes.analysis(0)).unwrap();
    assert_eq!(latest["frame"]["seq"], 0);
    assert_eq!(
        latest["objects"].as_array().unwrap().len(),
        expected["objects"].as_array().unwrap().len()
    );
    assert_eq!(latest["width"], 320);

    let (status, _, body) = http_get(svc.web, "/status.json");
    assert_eq!(status, 200);
    let s: Value = serde_json::from_slice(&body).unwrap();
    assert_eq!(s["frames"]["analysed"], 1);
    assert!(s["web"]["pictures_rendered"].as_u64().unwrap() >= 2, "{s}");

    let (status, headers, body) = http_get(svc.web, "/");
    assert_eq!(status, 200);
    assert!(header(&headers, "content-type")
        .unwrap()
        .starts_with("text/html"));
    assert!(String::from_utf8_lossy(&body).contains("/app.js"));
    let (status, _, _) = http_get(svc.web, "/app.js");
    assert_eq!(status, 200);
}

#[test]
fn the_event_stream_announces_every_analysed_frame_without_drawing() {
    let dir = tempfile::tempdir().unwrap();
    let scenes = Scenes::write(dir.path(), 2, 240, 200);
    let svc = LiveService::start(scenes.files.clone(), scenes.params.clone(), 10.0, false);
    let mut s = TcpStream::connect(svc.web).unwrap();
    s.set_read_timeout(Some(Duration::from_secs(20))).unwrap();
    write!(s, "GET /events HTTP/1.1\r\nHost: {}\r\n\r\n", svc.web).unwrap();
    let mut r = BufReader::new(s);
    let mut seqs = Vec::new();
    let mut line = String::new();
    let mut event = String::new();
    while seqs.len() < 4 {
        line.clear();
        assert!(r.read_line(&mut line).unwrap() > 0, "stream ended");
        let l = line.trim_end();
        if let Some(e) = l.strip_prefix("event: ") {
            event = e.to_string();
        } else if let Some(d) = l.strip_prefix("data: ") {
            if event == "frame" {
                let f: Value = serde_json::from_str(d).unwrap();
                let seq = f["seq"].as_u64().unwrap();
                let expected = scenes.analysis((seq % 2) as usize);
                let objects = f["objects"].as_array().unwrap();
                assert_eq!(objects.len(), expected.objects.len(), "frame {seq}");
                for (o, e) in objects.iter().zip(&expected.objects) {
                    assert_eq!(o["id"], e.id);
                    assert_eq!(o["status"], e.status.as_str());
                    assert!(o.get("skeleton_px").is_none(), "events carry no skeletons");
                }
                seqs.push(seq);
            }
        }
    }
    assert!(seqs.windows(2).all(|w| w[0] < w[1]), "{seqs:?}");
    assert_eq!(svc.pictures.renders(), 0, "announcing frames draws nothing");
}
