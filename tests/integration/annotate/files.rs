//! The files of the directory as someone else on the same computer could
//! leave them: links planted where the page writes, FIFOs under an image's
//! or an annotation's name, two images of one stem; and two tabs saving one
//! image (versions: a stale save is refused with the current document).

use std::net::SocketAddr;
use std::os::unix::fs::symlink;
use std::path::Path;
use std::time::{Duration, Instant};

use serde_json::{json, Value};

use super::api::{frames, put_at, request, request_full, AnnotatePage};

fn get(addr: SocketAddr, path: &str) -> (u16, Value) {
    request(addr, "GET", path, b"")
}

fn mkfifo(path: &Path) {
    let c = std::ffi::CString::new(path.as_os_str().as_encoded_bytes()).unwrap();
    assert_eq!(unsafe { libc::mkfifo(c.as_ptr(), 0o600) }, 0, "{path:?}");
}

/// A valid annotation of `image` (640×480) with `n` short fibres.
fn doc(image: &str, n: u32) -> Value {
    let fibres: Vec<Value> = (0..n)
        .map(|i| {
            let y = 20.0 + 30.0 * f64::from(i);
            json!({"id": i, "polyline_px": [[10.0, y], [200.0, y]], "status": "too_short",
                   "grasp_px": null, "group": null})
        })
        .collect();
    json!({"schema": "fibregrasp.annotation/1", "image": image, "width": 640, "height": 480,
           "complete": false, "fibres": fibres})
}

/// `fibregrasp ARGS` within `limit`, or a panic (the process is killed).
fn run_within(args: &[&std::ffi::OsStr], limit: Duration) -> std::process::Output {
    let mut child = crate::fibregrasp()
        .args(args)
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let began = Instant::now();
    while child.try_wait().unwrap().is_none() {
        if began.elapsed() > limit {
            let _ = child.kill();
            panic!("{args:?} still running after {limit:?}");
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    child.wait_with_output().unwrap()
}

#[test]
fn fifos_are_listed_as_refused_never_read_and_sigterm_ends_the_page_within_2_s() {
    let dir = tempfile::tempdir().unwrap();
    frames(dir.path(), 2, (640, 480));
    mkfifo(&dir.path().join("fifo.png"));
    mkfifo(&dir.path().join("scene_00.annotation.json"));
    let mut page = AnnotatePage::start(dir.path());
    let began = Instant::now();
    let (code, list) = get(page.addr, "/api/images");
    assert!(
        began.elapsed() < Duration::from_secs(5),
        "{:?}",
        began.elapsed()
    );
    assert_eq!(code, 200, "{list}");
    assert_eq!(
        list["refused"],
        json!([{"name": "fifo.png", "reason": "not a regular file (a FIFO)"}])
    );
    let images = list["images"].as_array().unwrap();
    assert_eq!(images.len(), 2);
    assert!(
        images[0]["error"]
            .as_str()
            .unwrap()
            .ends_with("scene_00.annotation.json: not a regular file (a FIFO)"),
        "{list}"
    );
    let (code, answer) = get(page.addr, "/api/annotations/scene_00.png");
    assert_eq!(code, 422, "{answer}");
    // A save over it is refused too (its version cannot be read); nothing blocks.
    let ((code, answer), _) = put_at(
        page.addr,
        "/api/annotations/scene_00.png",
        &doc("scene_00.png", 1),
        "none",
    );
    assert_eq!(code, 422, "{answer}");
    // eval names the FIFO instead of waiting on it.
    let out = run_within(
        &[
            "eval".as_ref(),
            "--no-rotation".as_ref(),
            "--annotations".as_ref(),
            dir.path().as_os_str(),
        ],
        Duration::from_secs(60),
    );
    let err = crate::stderr(&out);
    assert_eq!(out.status.code(), Some(1), "{err}");
    assert!(err.contains("not a regular file (a FIFO)"), "{err}");
    // A read of the other image's annotation under way, then SIGTERM.
    let addr = page.addr;
    let _reader = std::thread::spawn(move || get(addr, "/api/annotations/scene_01.png"));
    std::thread::sleep(Duration::from_millis(100));
    let took = page.terminate();
    assert!(
        took < Duration::from_secs(2),
        "annotate took {took:?} to end on SIGTERM"
    );
}

#[test]
fn a_save_never_writes_through_a_link_and_replaces_a_linked_annotation_by_a_file() {
    let dir = tempfile::tempdir().unwrap();
    let outside = tempfile::tempdir().unwrap();
    frames(dir.path(), 1, (640, 480));
    // The annotation is a link to a file elsewhere (a valid annotation).
    let target = outside.path().join("theirs.json");
    let theirs = doc("scene_00.png", 1).to_string();
    std::fs::write(&target, &theirs).unwrap();
    let path = dir.path().join("scene_00.annotation.json");
    symlink(&target, &path).unwrap();
    let mut page = AnnotatePage::start(dir.path());
    // Links at the temporary names the page used to write through.
    let secret = outside.path().join("secret");
    std::fs::write(&secret, b"keep").unwrap();
    for name in [
        format!(".scene_00.png.annotation.json.{}.tmp", page.pid()),
        format!(".scene_00.annotation.json.{}.tmp", page.pid()),
    ] {
        symlink(&secret, dir.path().join(name)).unwrap();
    }
    let (code, answer) = get(page.addr, "/api/annotations/scene_00.png");
    assert_eq!(
        (code, answer["source"].as_str()),
        (200, Some("file")),
        "{answer}"
    );
    let version = answer["version"].as_str().unwrap().to_string();
    for n in 2..6 {
        let ((code, saved), _) = put_at(
            page.addr,
            "/api/annotations/scene_00.png",
            &doc("scene_00.png", n),
            &if n == 2 {
                version.clone()
            } else {
                get(page.addr, "/api/annotations/scene_00.png").1["version"]
                    .as_str()
                    .unwrap()
                    .to_string()
            },
        );
        assert_eq!(code, 200, "{saved}");
    }
    page.terminate();
    assert_eq!(std::fs::read(&secret).unwrap(), b"keep");
    assert_eq!(std::fs::read_to_string(&target).unwrap(), theirs);
    assert!(std::fs::symlink_metadata(&path)
        .unwrap()
        .file_type()
        .is_file());
    let saved: Value = serde_json::from_str(&std::fs::read_to_string(&path).unwrap()).unwrap();
    assert_eq!(saved, doc("scene_00.png", 5));
    // Nothing else written: the image, the annotation, the two links planted.
    assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 4);
}

#[test]
fn x_png_and_x_tif_are_both_refused_naming_each_other_and_nothing_is_lost() {
    let dir = tempfile::tempdir().unwrap();
    let made = frames(dir.path(), 2, (640, 480));
    let png = dir.path().join("x.png");
    std::fs::rename(&made[0], &png).unwrap();
    image::open(&png)
        .unwrap()
        .to_luma8()
        .save(dir.path().join("x.tif"))
        .unwrap();
    // x.png's annotation, under the one name the two images would share.
    let shared = dir.path().join("x.annotation.json");
    let kept = doc("x.png", 2).to_string();
    std::fs::write(&shared, &kept).unwrap();
    let page = AnnotatePage::start(dir.path());
    let (code, list) = get(page.addr, "/api/images");
    assert_eq!(code, 200, "{list}");
    let refused = list["refused"].as_array().unwrap();
    let names: Vec<&str> = refused
        .iter()
        .map(|r| r["name"].as_str().unwrap())
        .collect();
    assert_eq!(names, ["x.png", "x.tif"], "{list}");
    for (r, other) in refused.iter().zip(["x.tif", "x.png"]) {
        let why = r["reason"].as_str().unwrap();
        assert!(
            why.contains(other) && why.contains("x.annotation.json"),
            "{}: {why}",
            r["name"]
        );
    }
    let shown: Vec<&str> = list["images"]
        .as_array()
        .unwrap()
        .iter()
        .map(|i| i["name"].as_str().unwrap())
        .collect();
    assert_eq!(shown, ["scene_01.png"], "{list}");
    // Neither is opened nor saved.
    for name in ["x.png", "x.tif"] {
        let (code, a) = get(page.addr, &format!("/api/annotations/{name}"));
        assert_eq!(code, 404, "{name}: {a}");
        let ((code, a), _) = put_at(
            page.addr,
            &format!("/api/annotations/{name}"),
            &doc(name, 3),
            "*",
        );
        assert_eq!(code, 404, "{name}: {a}");
    }
    assert_eq!(std::fs::read_to_string(&shared).unwrap(), kept);
    // eval and tune stop, naming both images.
    for command in [
        &["eval", "--no-rotation"][..],
        &["tune", "--keys", "threshold"],
    ] {
        let out = crate::run(
            command
                .iter()
                .chain(&["--annotations"])
                .map(std::ffi::OsStr::new)
                .chain([dir.path().as_os_str()]),
        );
        let err = crate::stderr(&out);
        assert!(!out.status.success(), "{command:?}: {err}");
        assert!(
            err.contains(&png.display().to_string())
                && err.contains(&dir.path().join("x.tif").display().to_string()),
            "{command:?}: {err}"
        );
    }
    assert_eq!(std::fs::read_to_string(&shared).unwrap(), kept);
}

#[test]
fn a_save_from_an_older_version_is_refused_with_the_current_document() {
    let dir = tempfile::tempdir().unwrap();
    frames(dir.path(), 1, (640, 480));
    let page = AnnotatePage::start(dir.path());
    let at = "/api/annotations/scene_00.png";
    // Two tabs load the image: no file yet.
    let ((code, first), tag) = request_full(page.addr, &page.addr.to_string(), "GET", at, "", b"");
    assert_eq!(code, 200);
    assert_eq!(first["version"], "none");
    assert_eq!(tag.as_deref(), Some("\"none\""));
    // A save that does not say its version is refused.
    let (code, answer) = request(
        page.addr,
        "PUT",
        at,
        doc("scene_00.png", 1).to_string().as_bytes(),
    );
    assert_eq!(code, 428, "{answer}");
    assert!(
        answer["error"]["message"]
            .as_str()
            .unwrap()
            .contains("If-Match"),
        "{answer}"
    );
    // Tab A adds a fibre and saves.
    let ((code, saved), tag) = put_at(page.addr, at, &doc("scene_00.png", 1), "none");
    assert_eq!(code, 200, "{saved}");
    let v1 = saved["version"].as_str().unwrap().to_string();
    assert_eq!(tag, Some(format!("\"{v1}\"")));
    // Tab B, still at "none", adds another and saves: refused, with A's document.
    let ((code, stale), tag) = put_at(page.addr, at, &doc("scene_00.png", 2), "none");
    assert_eq!(code, 409, "{stale}");
    assert_eq!(stale["error"]["code"], "conflict");
    assert_eq!(stale["version"], v1.as_str());
    assert_eq!(tag, Some(format!("\"{v1}\"")));
    assert_eq!(stale["annotation"], doc("scene_00.png", 1));
    let (_, now) = get(page.addr, at);
    assert_eq!(
        now["annotation"],
        doc("scene_00.png", 1),
        "A's fibre was lost"
    );
    // B merges and saves from the version it was given.
    let ((code, saved), _) = put_at(page.addr, at, &doc("scene_00.png", 2), &v1);
    assert_eq!(code, 200, "{saved}");
    assert_ne!(saved["version"], v1.as_str());
    assert_eq!(get(page.addr, at).1["version"], saved["version"]);
}
