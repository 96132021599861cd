//! `fibregrasp annotate`'s HTTP API, over real TCP on 127.0.0.1: the
//! analysis' suggestions for an image without annotation, saving (validated,
//! atomic, unknown fields kept, the image untouched), bad bodies answered
//! with errors naming the field, and names outside the directory's list of
//! images refused.

use std::io::{BufRead, BufReader, Read, Write};
use std::net::{SocketAddr, TcpStream};
use std::path::{Path, PathBuf};
use std::process::{Child, Stdio};
use std::time::Duration;

use fibregrasp::analysis::analyze;
use fibregrasp::analysis::params::AnalysisParams;
use fibregrasp::annotation;
use serde_json::{json, Value};

/// `fibregrasp annotate DIR` on a free loopback port; stopped when dropped.
pub struct AnnotatePage {
    child: Child,
    /// Where the page listens.
    pub addr: SocketAddr,
}

impl AnnotatePage {
    /// Starts the page on `dir` and waits for the line naming its address.
    pub fn start(dir: &Path) -> AnnotatePage {
        AnnotatePage::start_with(dir, &[])
    }

    /// As [`AnnotatePage::start`], with more arguments (e.g. `--config`).
    pub fn start_with(dir: &Path, args: &[&std::ffi::OsStr]) -> AnnotatePage {
        let mut child = crate::fibregrasp()
            .arg("annotate")
            .arg(dir)
            .args(["--listen", "127.0.0.1:0"])
            .args(args)
            .stdout(Stdio::piped())
            .stderr(Stdio::inherit())
            .spawn()
            .expect("the binary runs");
        let mut line = String::new();
        BufReader::new(child.stdout.take().unwrap())
            .read_line(&mut line)
            .unwrap();
        let addr = line
            .split("http://")
            .nth(1)
            .and_then(|rest| rest.split('/').next())
            .and_then(|a| a.parse().ok())
            .unwrap_or_else(|| panic!("no address in {line:?}"));
        AnnotatePage { child, addr }
    }
}

impl AnnotatePage {
    /// Sends SIGTERM and returns how long the page took to exit (panics
    /// after 10 s).
    pub fn terminate(&mut self) -> Duration {
        let began = std::time::Instant::now();
        assert_eq!(
            unsafe { libc::kill(self.child.id() as i32, libc::SIGTERM) },
            0
        );
        loop {
            if self.child.try_wait().unwrap().is_some() {
                return began.elapsed();
            }
            assert!(
                began.elapsed() < Duration::from_secs(10),
                "annotate still running 10 s after SIGTERM"
            );
            std::thread::sleep(Duration::from_millis(20));
        }
    }

    /// The process id (for the names it would have used).
    pub fn pid(&self) -> u32 {
        self.child.id()
    }
}

impl Drop for AnnotatePage {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

/// Frames of `size` with a graspable fibre and at least two other objects
/// (3 to 6 fibres, no ring), written as scene_NN.png; their paths.
pub fn frames(dir: &Path, n: usize, size: (u32, u32)) -> Vec<PathBuf> {
    let spec = crate::helpers::few_fibres(size);
    let mut out = Vec::new();
    for seed in 0..200u64 {
        let scene = fibregrasp::synth::render(&spec, seed);
        let r = analyze(&scene.image, &AnalysisParams::default());
        let graspable = r
            .objects
            .iter()
            .filter(|o| o.status == fibregrasp::contract::Status::Graspable)
            .count();
        if graspable >= 1 && r.objects.len() >= 3 {
            let p = dir.join(format!("scene_{:02}.png", out.len()));
            scene.image.save(&p).unwrap();
            out.push(p);
            if out.len() == n {
                return out;
            }
        }
    }
    panic!("no {n} scenes with a graspable fibre among 200 seeds");
}

/// One HTTP/1.1 request: status and body as JSON (or as text in `"text"`).
pub fn request(addr: SocketAddr, method: &str, path: &str, body: &[u8]) -> (u16, Value) {
    request_as(addr, &addr.to_string(), method, path, body)
}

fn request_as(addr: SocketAddr, host: &str, method: &str, path: &str, body: &[u8]) -> (u16, Value) {
    request_full(addr, host, method, path, "", body).0
}

/// A request with extra header lines (`extra`, each ending in `\r\n`):
/// status and body, and the answer's `ETag`.
pub fn request_full(
    addr: SocketAddr,
    host: &str,
    method: &str,
    path: &str,
    extra: &str,
    body: &[u8],
) -> ((u16, Value), Option<String>) {
    let mut s = TcpStream::connect(addr).unwrap();
    s.set_read_timeout(Some(Duration::from_secs(60))).unwrap();
    write!(
        s,
        "{method} {path} HTTP/1.1\r\nHost: {host}\r\nConnection: close\r\n\
         Content-Type: application/json\r\n{extra}Content-Length: {}\r\n\r\n",
        body.len()
    )
    .unwrap();
    s.write_all(body).unwrap();
    read_answer_tagged(s)
}

fn read_answer(s: TcpStream) -> (u16, Value) {
    read_answer_tagged(s).0
}

fn read_answer_tagged(mut s: TcpStream) -> ((u16, Value), Option<String>) {
    let mut raw = Vec::new();
    s.read_to_end(&mut raw).unwrap();
    let split = raw
        .windows(4)
        .position(|w| w == b"\r\n\r\n")
        .expect("no header end");
    let head = String::from_utf8_lossy(&raw[..split]).to_string();
    let status: u16 = head.split(' ').nth(1).unwrap().parse().unwrap();
    let text = String::from_utf8_lossy(&raw[split + 4..]).to_string();
    let v = serde_json::from_str(&text).unwrap_or_else(|_| json!({ "text": text }));
    let etag = head
        .lines()
        .find_map(|l| {
            l.strip_prefix("etag: ")
                .or_else(|| l.strip_prefix("ETag: "))
        })
        .map(str::to_owned);
    ((status, v), etag)
}

fn get(addr: SocketAddr, path: &str) -> (u16, Value) {
    request(addr, "GET", path, b"")
}

/// A save from the version the page would have loaded just before.
fn put(addr: SocketAddr, path: &str, doc: &Value) -> (u16, Value) {
    let version = get(addr, path).1["version"]
        .as_str()
        .unwrap_or("none")
        .to_string();
    put_at(addr, path, doc, &version).0
}

/// A save made from `version` (`If-Match`), with the answer's `ETag`.
pub fn put_at(
    addr: SocketAddr,
    path: &str,
    doc: &Value,
    version: &str,
) -> ((u16, Value), Option<String>) {
    request_full(
        addr,
        &addr.to_string(),
        "PUT",
        path,
        &format!("If-Match: \"{version}\"\r\n"),
        doc.to_string().as_bytes(),
    )
}

/// The error's code and message.
fn error_of(v: &Value) -> (&str, &str) {
    (
        v["error"]["code"].as_str().unwrap_or(""),
        v["error"]["message"].as_str().unwrap_or(""),
    )
}

/// The files of `dir`, by name.
fn names(dir: &Path) -> Vec<String> {
    let mut n: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    n.sort();
    n
}

#[test]
fn the_page_suggests_the_analysis_and_saves_what_the_person_changed() {
    let dir = tempfile::tempdir().unwrap();
    let paths = frames(dir.path(), 2, (960, 800));
    let image_bytes = std::fs::read(&paths[0]).unwrap();
    let page = AnnotatePage::start(dir.path());

    let (code, list) = get(page.addr, "/api/images");
    assert_eq!(code, 200, "{list}");
    let listed: Vec<(&str, u64, u64, bool)> = list["images"]
        .as_array()
        .unwrap()
        .iter()
        .map(|m| {
            let n = |k: &str| m[k].as_u64().unwrap();
            (
                m["name"].as_str().unwrap(),
                n("width"),
                n("height"),
                m["annotated"] == true,
            )
        })
        .collect();
    assert_eq!(
        listed,
        [
            ("scene_00.png", 960, 800, false),
            ("scene_01.png", 960, 800, false)
        ]
    );
    assert_eq!(list["resume"], 0);

    // Without an annotation: the analysis' objects, unconfirmed, and no file written.
    let (code, answer) = get(page.addr, "/api/annotations/scene_00.png");
    assert_eq!(code, 200, "{answer}");
    assert_eq!(answer["source"], "analysis");
    let image = image::open(&paths[0]).unwrap().to_luma8();
    let result = analyze(&image, &AnalysisParams::default());
    let doc = &answer["annotation"];
    let fibres = doc["fibres"].as_array().unwrap();
    assert_eq!(fibres.len(), result.objects.len());
    for (f, o) in fibres.iter().zip(&result.objects) {
        assert_eq!(f["status"], o.status.as_str(), "object {}", o.id);
        assert_eq!(f["confirmed"], false);
        let grasp = o.grasp.as_ref().map(|g| json!(g.points_px));
        assert_eq!(
            f["grasp_px"],
            grasp.unwrap_or(Value::Null),
            "object {}",
            o.id
        );
        let line = f["polyline_px"].as_array().unwrap();
        assert!(line.len() >= 2, "object {}: {line:?}", o.id);
    }
    assert_eq!(doc["complete"], false);
    assert!(
        !annotation::path_for(&paths[0]).exists(),
        "a suggestion was written"
    );

    // The person changes one fibre's status; the lab's own fields are kept.
    let mut changed = doc.clone();
    changed["lab_note"] = json!("batch 7");
    changed["fibres"][0]["status"] = json!("not_object");
    changed["fibres"][0]["grasp_px"] = Value::Null;
    changed["fibres"][0]["confirmed"] = json!(true);
    changed["fibres"][0]["comment"] = json!("a speck");
    let (code, saved) = put(page.addr, "/api/annotations/scene_00.png", &changed);
    assert_eq!(code, 200, "{saved}");
    assert_eq!(saved["progress"]["confirmed"], 1);
    assert_eq!(saved["progress"]["fibres"], fibres.len());
    let on_disk = annotation::read(&annotation::path_for(&paths[0]), Some((960, 800))).unwrap();
    assert_eq!(serde_json::to_value(&on_disk).unwrap(), changed);
    assert_eq!(on_disk.extra["lab_note"], "batch 7");
    assert_eq!(on_disk.fibres[0].extra["comment"], "a speck");

    // Read back as the file; the first image is resumed until complete.
    let (_, again) = get(page.addr, "/api/annotations/scene_00.png");
    assert_eq!(again["source"], "file");
    assert_eq!(again["annotation"], changed);
    assert_eq!(get(page.addr, "/api/images").1["resume"], 0);
    changed["complete"] = json!(true);
    let (code, saved) = put(page.addr, "/api/annotations/scene_00.png", &changed);
    assert_eq!(code, 200, "{saved}");
    assert_eq!(saved["progress"]["complete"], true);
    assert_eq!(get(page.addr, "/api/images").1["resume"], 1);

    // The image itself is served as it is, and never changed; no temporary file is left.
    let (code, _) = get(page.addr, "/api/images/scene_00.png");
    assert_eq!(code, 200);
    assert_eq!(std::fs::read(&paths[0]).unwrap(), image_bytes);
    assert_eq!(
        names(dir.path()),
        ["scene_00.annotation.json", "scene_00.png", "scene_01.png"]
    );
}

#[test]
fn bad_bodies_are_refused_with_the_field_named_and_the_file_left_alone() {
    let dir = tempfile::tempdir().unwrap();
    frames(dir.path(), 1, (640, 480));
    let page = AnnotatePage::start(dir.path());
    let good = json!({
        "schema": "fibregrasp.annotation/1", "image": "scene_00.png",
        "width": 640, "height": 480, "complete": false,
        "fibres": [{"id": 0, "polyline_px": [[10, 10], [100, 40]], "status": "graspable",
                    "grasp_px": [[20, 13], [90, 37]], "group": null}]
    });
    let with = |edit: &dyn Fn(&mut Value)| {
        let mut v = good.clone();
        edit(&mut v);
        v
    };
    let cases: Vec<(Vec<u8>, u16, &str, &str)> = vec![
        (b"{\"schema\": ".to_vec(), 400, "bad_json", "line 1 column"),
        (b"[1, 2]".to_vec(), 400, "bad_json", "invalid type"),
        (
            with(&|v| v["fibres"][0]["status"] = json!("broken"))
                .to_string()
                .into_bytes(),
            400,
            "bad_json",
            "fibres[0].status: unknown status \"broken\"",
        ),
        (
            with(&|v| v["fibres"][0]["polyline_px"] = json!([[10, 10], [700, 40]]))
                .to_string()
                .into_bytes(),
            400,
            "bad_request",
            "fibres[0].polyline_px[1]: [700, 40] is outside the 640×480 image",
        ),
        (
            with(&|v| v["fibres"][0]["polyline_px"] = json!([[10, 10]]))
                .to_string()
                .into_bytes(),
            400,
            "bad_request",
            "fibres[0].polyline_px: 1 vertices",
        ),
        (
            with(&|v| v["fibres"][0]["status"] = json!("too_short"))
                .to_string()
                .into_bytes(),
            400,
            "bad_request",
            "fibres[0].grasp_px: grasp points on a fibre that is too_short",
        ),
        (
            with(&|v| v["width"] = json!(2452)).to_string().into_bytes(),
            400,
            "bad_request",
            "width, height: the annotation is of a 2452×480 image",
        ),
        (
            with(&|v| v["image"] = json!("other.png"))
                .to_string()
                .into_bytes(),
            400,
            "bad_request",
            "image: \"other.png\", but this is the annotation of \"scene_00.png\"",
        ),
        (
            with(&|v| v["schema"] = json!("fibregrasp.annotation/9"))
                .to_string()
                .into_bytes(),
            400,
            "bad_request",
            "schema:",
        ),
    ];
    for (body, status, code, says) in &cases {
        let (got, answer) = request(page.addr, "PUT", "/api/annotations/scene_00.png", body);
        let (c, m) = error_of(&answer);
        assert_eq!(
            (got, c),
            (*status, *code),
            "{}: {answer}",
            String::from_utf8_lossy(body)
        );
        assert!(m.contains(says), "{m:?} does not say {says:?}");
        assert_eq!(answer["ok"], false);
    }
    assert!(
        !annotation::path_for(&dir.path().join("scene_00.png")).exists(),
        "a refused body was written"
    );

    // A body over the limit is refused before it is read.
    let mut s = TcpStream::connect(page.addr).unwrap();
    s.set_read_timeout(Some(Duration::from_secs(30))).unwrap();
    write!(
        s,
        "PUT /api/annotations/scene_00.png HTTP/1.1\r\nHost: {}\r\nConnection: close\r\n\
         Content-Type: application/json\r\nContent-Length: {}\r\n\r\n{{",
        page.addr,
        fibregrasp::annotate::MAX_BODY_BYTES + 1
    )
    .unwrap();
    let (got, answer) = read_answer(s);
    assert_eq!(got, 413, "{answer}");
    assert!(
        error_of(&answer)
            .1
            .contains(&format!("at most {}", fibregrasp::annotate::MAX_BODY_BYTES)),
        "{answer}"
    );

    // And the good one is saved.
    let (got, answer) = put(page.addr, "/api/annotations/scene_00.png", &good);
    assert_eq!(got, 200, "{answer}");
}

#[test]
fn names_outside_the_list_of_images_are_refused() {
    let root = tempfile::tempdir().unwrap();
    let dir = root.path().join("frames");
    std::fs::create_dir(&dir).unwrap();
    frames(&dir, 1, (640, 480));
    std::fs::write(root.path().join("secret.png"), b"not for the page").unwrap();
    std::fs::write(dir.join("notes.txt"), b"not an image").unwrap();
    let page = AnnotatePage::start(&dir);
    for path in [
        "/api/images/..%2Fsecret.png",
        "/api/images/%2E%2E%2Fsecret.png",
        "/api/images/notes.txt",
        "/api/annotations/..%2Fsecret.png",
        "/api/annotations/%2Fetc%2Fpasswd",
        "/api/images/scene_00.annotation.json",
    ] {
        let (code, answer) = get(page.addr, path);
        assert_eq!(code, 404, "{path}: {answer}");
        assert!(
            error_of(&answer)
                .1
                .contains("the page annotates only the images listed"),
            "{path}: {answer}"
        );
    }
    let doc = json!({
        "schema": "fibregrasp.annotation/1", "image": "secret.png",
        "width": 640, "height": 480, "complete": false, "fibres": []
    });
    let (code, answer) = put(page.addr, "/api/annotations/..%2Fsecret.png", &doc);
    assert_eq!(code, 404, "{answer}");
    assert!(!root.path().join("secret.annotation.json").exists());
    assert_eq!(
        std::fs::read(root.path().join("secret.png")).unwrap(),
        b"not for the page"
    );

    // Another host name (DNS rebinding) gets nothing.
    let (code, answer) = request_as(page.addr, "evil.example:80", "GET", "/api/images", b"");
    assert_eq!(code, 421, "{answer}");
}
