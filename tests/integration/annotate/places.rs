//! The page's connection places cannot be held by connections that send
//! nothing: when all are taken, the one idle for longest is closed to make
//! room, and a person's request is answered.

use std::io::Read as _;
use std::net::TcpStream;
use std::time::Duration;

use super::api::{frames, request, AnnotatePage};

#[test]
fn silent_connections_filling_every_place_do_not_lock_the_page_out() {
    let dir = tempfile::tempdir().unwrap();
    frames(dir.path(), 1, (640, 480));
    let conf = tempfile::tempdir().unwrap();
    let config = conf.path().join("fibregrasp.toml");
    // Long timeouts: only eviction can free a place during the test.
    std::fs::write(
        &config,
        "[web]\nmax_connections = 8\nheader_timeout_ms = 60000\nidle_timeout_s = 60\n",
    )
    .unwrap();
    let page = AnnotatePage::start_with(dir.path(), &["--config".as_ref(), config.as_os_str()]);
    // Twice as many silent connections as places, the first eight older.
    let connect = |_| TcpStream::connect(page.addr).unwrap();
    let mut silent: Vec<TcpStream> = (0..8).map(connect).collect();
    std::thread::sleep(Duration::from_millis(100));
    silent.extend((0..8).map(connect));
    for _ in 0..3 {
        let (code, list) = request(page.addr, "GET", "/api/images", b"");
        assert_eq!(code, 200, "{list}");
        assert_eq!(list["images"][0]["name"], "scene_00.png", "{list}");
    }
    // The first silent connection was closed to make room: it reads the
    // end, not an answer.
    let mut first = &silent[0];
    first
        .set_read_timeout(Some(Duration::from_secs(10)))
        .unwrap();
    let mut rest = Vec::new();
    assert_eq!(first.read_to_end(&mut rest).unwrap(), 0, "{rest:?}");
}
