//! The live page's routes over real HTTP on 127.0.0.1, with a replay of
//! generated scenes through the real pipeline: pictures, results, status
//! and their errors, the page itself, and the event stream announcing
//! every analysed frame without drawing.

use std::io::{BufRead, BufReader, Write};
use std::net::TcpStream;
use std::time::Duration;

use serde_json::Value;

use super::{header, http_get};
use crate::helpers::Scenes;

#[test]
fn the_web_endpoints_serve_pictures_results_and_errors() {
    let dir = tempfile::tempdir().unwrap();
    let scenes = Scenes::write(dir.path(), 1, 320, 240);
    let svc = scenes.service(50.0, true);
    svc.wait_until_played(1);

    let (status, headers, body) = http_get(svc.web(), "/snapshot.png?scale=0.5&crop=40,20,200,100");
    assert_eq!(status, 200, "{}", String::from_utf8_lossy(&body));
    assert_eq!(header(&headers, "x-frame-seq"), Some("0"));
    let img = image::load_from_memory_with_format(&body, image::ImageFormat::Png).unwrap();
    assert_eq!((img.width(), img.height()), (100, 50));
    let (_, _, body) = http_get(svc.web(), "/snapshot.png?raw=true");
    let raw = image::load_from_memory(&body).unwrap().to_luma8();
    assert_eq!(raw, scenes.images[0]);

    for (path, names) in [
        ("/snapshot.png?scale=0", "scale"),
        ("/snapshot.png?scale=x", "scale"),
        ("/snapshot.png?crop=1,2,3", "crop"),
        ("/snapshot.png?crop=300,0,100,10", "320x240"),
        ("/snapshot.png?zoom=2", "zoom"),
    ] {
        let (status, headers, body) = http_get(svc.web(), path);
        assert_eq!(status, 400, "{path}");
        assert_eq!(header(&headers, "content-type"), Some("application/json"));
        let v: Value = serde_json::from_slice(&body).unwrap();
        assert_eq!(v["error"]["code"], "bad_request", "{path}: {v}");
        assert!(
            v["error"]["message"].as_str().unwrap().contains(names),
            "{path}: {v}"
        );
    }

    let (status, _, body) = http_get(svc.web(), "/latest.json");
    assert_eq!(status, 200);
    let latest: Value = serde_json::from_slice(&body).unwrap();
    let expected = serde_json::to_value(scenes.analysis(0)).unwrap();
    assert_eq!(latest["frame"]["seq"], 0);
    assert_eq!(
        latest["objects"].as_array().unwrap().len(),
        expected["objects"].as_array().unwrap().len()
    );
    assert_eq!(latest["width"], 320);

    let (status, _, body) = http_get(svc.web(), "/status.json");
    assert_eq!(status, 200);
    let s: Value = serde_json::from_slice(&body).unwrap();
    assert_eq!(s["frames"]["analysed"], 1);
    assert!(s["web"]["pictures_rendered"].as_u64().unwrap() >= 2, "{s}");

    let (status, headers, body) = http_get(svc.web(), "/");
    assert_eq!(status, 200);
    assert!(header(&headers, "content-type")
        .unwrap()
        .starts_with("text/html"));
    assert!(String::from_utf8_lossy(&body).contains("/app.js"));
    let (status, _, _) = http_get(svc.web(), "/app.js");
    assert_eq!(status, 200);
}

#[test]
fn the_event_stream_announces_every_analysed_frame_without_drawing() {
    let dir = tempfile::tempdir().unwrap();
    let scenes = Scenes::write(dir.path(), 2, 240, 200);
    let svc = scenes.service(10.0, false);
    let mut s = TcpStream::connect(svc.web()).unwrap();
    s.set_read_timeout(Some(Duration::from_secs(20))).unwrap();
    write!(s, "GET /events HTTP/1.1\r\nHost: {}\r\n\r\n", svc.web()).unwrap();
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
