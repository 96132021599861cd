//! The `snapshot` command over real TCP on 127.0.0.1, with a replay of
//! generated scenes through the real pipeline: the frame with its overlay,
//! scale, crop and highlight; bad options named; and viewers of one frame
//! (over TCP and `GET /snapshot.png`) sharing one picture.

use std::net::SocketAddr;

use base64::Engine as _;
use serde_json::{json, Value};

use crate::helpers::{Client, Scenes};
use crate::page::{header, http_get};

/// One request line, one response line, on a connection of its own.
fn ask(addr: SocketAddr, request: Value) -> Value {
    Client::connect(addr).ask(request)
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

// ----- tests -----

#[test]
fn snapshot_is_a_png_of_the_frame_with_its_overlay_scale_and_crop() {
    let dir = tempfile::tempdir().unwrap();
    let scenes = Scenes::write(dir.path(), 1, 400, 300);
    let svc = scenes.service(50.0, true);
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
    let svc = scenes.service(50.0, true);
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
    let svc = scenes.service(50.0, true);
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
    let (status, headers, body) = http_get(svc.web(), "/snapshot.png?scale=0.5");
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
