//! The connection limits of the TCP server, against a hostile or buggy
//! local program over real TCP on 127.0.0.1: the defaults, a full server
//! evicting its longest idle client and the idle timeout, accepts failing
//! for want of descriptors, a thousand silent connections, hundreds of
//! subscribers that never read, and a tight connect–request–close loop.

use std::io::BufRead;
use std::net::{SocketAddr, TcpStream};
use std::path::Path;
use std::sync::atomic::Ordering;
use std::time::{Duration, Instant};

use fibregrasp::config::ServerConfig;
use serde_json::json;

use crate::helpers::{code, scenes, wait_until, Client, Serve, Service, Setup};

/// A looping replay of two small scenes at 20 fps with `server`.
fn service(dir: &Path, server: ServerConfig) -> Service {
    Service::replay(
        scenes(dir, 2, (320, 256)),
        20.0,
        false,
        Setup::server(server),
    )
}

/// Connects, asks `status`, and returns how long the answer took.
fn status_takes(addr: SocketAddr) -> Duration {
    let t = Instant::now();
    let r = Client::connect(addr).ask(json!({"cmd": "status"}));
    assert_eq!(r["ok"], true, "{r}");
    t.elapsed()
}

#[test]
fn the_server_listens_on_loopback_by_default() {
    let cfg = ServerConfig::default();
    assert!(cfg.listen_addr().ip().is_loopback(), "{}", cfg.listen);
    assert!(cfg.token.is_none());
    assert!(!cfg.allow_set_params);
    assert!(cfg.max_clients <= 1024 && cfg.max_line_bytes <= 1 << 20 && cfg.idle_timeout_s > 0);
}

#[test]
fn connection_limit_and_idle_timeout() {
    let dir = tempfile::tempdir().unwrap();
    let files = scenes(dir.path(), 1, (320, 256));
    let svc = Service::replay(
        files,
        20.0,
        false,
        Setup::server(ServerConfig {
            max_clients: 2,
            idle_timeout_s: 1,
            ..Default::default()
        }),
    );
    let mut a = svc.client();
    let mut b = svc.client();
    assert_eq!(a.ask(json!({"cmd": "status"}))["ok"], true);
    assert_eq!(b.ask(json!({"cmd": "status"}))["ok"], true);
    // A full server makes room: the longest idle connection is evicted.
    let mut third = svc.client();
    assert_eq!(third.ask(json!({"cmd": "status"}))["ok"], true);
    assert_eq!(code(&a.read()), "evicted");
    assert!(a.closed());
    // Silent for over a second: told, and closed; which frees a place.
    std::thread::sleep(Duration::from_millis(1300));
    assert_eq!(code(&b.read()), "idle_timeout");
    assert!(b.closed());
    std::thread::sleep(Duration::from_millis(100));
    assert_eq!(svc.client().ask(json!({"cmd": "status"}))["ok"], true);
}

#[test]
fn accept_errors_never_end_the_service_and_clients_are_served_once_descriptors_free() {
    let mut serve = Serve::builder()
        .args(["--sim"])
        .env("RUST_LOG", "warn")
        .start();
    let addr = serve.addr;
    status_takes(addr);
    // The limits were sized at start-up; now all descriptors but 12 are
    // gone, as if taken by something else (the child only).
    crate::helpers::leave_spare_descriptors(serve.child.id(), 12);
    // Fill every descriptor: connections the kernel completes but the
    // server cannot accept.
    let held: Vec<Client> = (0..60).map(|_| Client::connect(addr)).collect();
    let mut waiting = Client::connect(addr);
    waiting
        .reader
        .get_ref()
        .set_read_timeout(Some(Duration::from_millis(1500)))
        .unwrap();
    waiting.send_raw(b"{\"cmd\":\"status\"}\n");
    let mut probe = String::new();
    assert!(
        waiting.reader.read_line(&mut probe).is_err(),
        "answered with no descriptor free: {probe:?}"
    );
    wait_until(
        Duration::from_secs(10),
        "`accept failed` in the log",
        || serve.log().contains("accept failed"),
    );
    // Free them: the waiting client is answered within about the longest
    // back-off (1 s), and the service never stopped.
    let freed = Instant::now();
    drop(held);
    waiting
        .reader
        .get_ref()
        .set_read_timeout(Some(Duration::from_secs(20)))
        .unwrap();
    let r = waiting.read();
    let took = freed.elapsed();
    assert_eq!(r["ok"], true, "{r}");
    eprintln!("answered {took:?} after the descriptors came free");
    assert!(
        took < Duration::from_secs(5),
        "answered only after {took:?}"
    );
    assert!(serve.running(), "the service exited");
    status_takes(addr);
    let text = serve.log();
    assert!(!text.contains("accept loop failed"), "{text}");
    // Rate-limited: not a line per retry.
    let warnings = text.matches("accept failed").count();
    assert!(warnings <= 3, "{warnings} warnings:\n{text}");
}

#[test]
fn a_thousand_silent_connections_do_not_keep_a_new_client_out() {
    crate::helpers::raise_open_file_limit(4096);
    let dir = tempfile::tempdir().unwrap();
    let svc = service(
        dir.path(),
        ServerConfig {
            max_clients: 256,
            ..Default::default()
        },
    );
    let silent: Vec<TcpStream> = (0..1000)
        .map(|_| TcpStream::connect(svc.addr).unwrap())
        .collect();
    // Every one accepted: 744 of them evicted to make room for later ones.
    wait_until(Duration::from_secs(30), "1,000 accepted", || {
        svc.clients.evicted.load(Ordering::Relaxed) >= 744
    });
    let took = status_takes(svc.addr);
    eprintln!("status answered in {took:?} with 1,000 silent connections held");
    assert!(took < Duration::from_secs(3), "status took {took:?}");
    assert_eq!(svc.clients.refused.load(Ordering::Relaxed), 0);
    // The first ones (the longest idle) were told why.
    let mut first = Client::from_stream(silent[0].try_clone().unwrap());
    let e = first.read();
    assert_eq!(code(&e), "evicted");
    assert!(
        e["error"]["message"].as_str().unwrap().contains("256"),
        "{e}"
    );
    assert!(first.closed());
    // And the newest are still served.
    let mut last = Client::from_stream(silent[999].try_clone().unwrap());
    assert_eq!(last.ask(json!({"cmd": "status"}))["ok"], true);
    assert!(svc.clients.connected.load(Ordering::Relaxed) <= 256);
}

#[test]
fn subscribers_that_never_read_do_not_keep_a_new_client_out() {
    crate::helpers::raise_open_file_limit(4096);
    let dir = tempfile::tempdir().unwrap();
    let svc = service(
        dir.path(),
        ServerConfig {
            max_clients: 256,
            ..Default::default()
        },
    );
    svc.wait_for_results(1);
    let subscribers: Vec<Client> = (0..300)
        .map(|_| {
            let mut c = Client::connect(svc.addr);
            c.send_raw(b"{\"cmd\":\"subscribe\"}\n");
            c
        })
        .collect();
    wait_until(Duration::from_secs(30), "300 subscriptions", || {
        let c = &svc.clients;
        c.subscribers.load(Ordering::Relaxed) as u64 + c.evicted.load(Ordering::Relaxed) >= 300
    });
    for _ in 0..5 {
        let took = status_takes(svc.addr);
        eprintln!("status answered in {took:?} with 300 non-reading subscribers");
        assert!(took < Duration::from_secs(3), "status took {took:?}");
        std::thread::sleep(Duration::from_millis(300));
    }
    assert_eq!(svc.clients.refused.load(Ordering::Relaxed), 0);
    // Those that never read are, in the end, closed as lagging (or evicted).
    wait_until(Duration::from_secs(30), "the subscribers closed", || {
        svc.clients.subscribers.load(Ordering::Relaxed) == 0
    });
    assert!(svc.clients.lagging.load(Ordering::Relaxed) > 0);
    drop(subscribers);
}

#[test]
fn a_connect_status_close_loop_is_never_refused() {
    let dir = tempfile::tempdir().unwrap();
    let svc = service(
        dir.path(),
        ServerConfig {
            max_clients: 16,
            ..Default::default()
        },
    );
    let start = Instant::now();
    let n = 3000;
    for i in 0..n {
        let r = Client::connect(svc.addr).ask(json!({"cmd": "status"}));
        assert_eq!(r["ok"], true, "iteration {i}: {r}");
    }
    let rate = n as f64 / start.elapsed().as_secs_f64();
    eprintln!(
        "{n} connect-status-close in {:?} ({rate:.0}/s)",
        start.elapsed()
    );
    assert_eq!(svc.clients.refused.load(Ordering::Relaxed), 0);
}
