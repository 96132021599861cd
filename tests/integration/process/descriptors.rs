//! `fibregrasp serve` under a low descriptor limit of its own: the
//! connection limit is lowered to fit (and the log says so), more clients
//! than the descriptors could hold are served by evicting the longest idle,
//! and the replay keeps opening its files.

use std::net::TcpStream;
use std::time::Duration;

use serde_json::json;

use super::{analysed, frames, serve, skipped};
use crate::helpers::{wait_until_every, Client};

#[test]
fn under_a_low_descriptor_limit_max_clients_is_lowered_and_the_replay_keeps_its_files() {
    let dir = tempfile::tempdir().unwrap();
    frames(dir.path(), 3);
    let config = format!(
        "[source]\nkind = \"replay\"\n[source.replay]\ndir = {:?}\nfps = 20.0\n[server]\nmax_clients = 256\n",
        dir.path().join("frames")
    );
    // 200 descriptors, soft and hard: 256 clients would exhaust them.
    let mut serve = serve().config(config).nofile(200).start();
    let log = serve.log();
    assert!(
        log.contains("server.max_clients lowered from 256 to 136")
            && log.contains("descriptor limit (RLIMIT_NOFILE) is 200"),
        "{log}"
    );
    let first = serve.wait_status(Duration::from_secs(20), "a first result", |s| {
        analysed(s) >= 1
    });
    // Every place taken by an idle client.
    let idle: Vec<TcpStream> = (0..136)
        .map(|_| TcpStream::connect(serve.addr).unwrap())
        .collect();
    let connected = |s: &serde_json::Value| s["clients"]["connected"].as_u64().unwrap_or(0);
    let evicted = |s: &serde_json::Value| s["clients"]["evicted"].as_u64().unwrap_or(0);
    // Every idle client accepted: each is still connected or was evicted to
    // make room for a status question (this one, or one whose close the
    // service had not yet seen), which is itself connected while it asks.
    wait_until_every(
        Duration::from_secs(20),
        Duration::from_millis(50),
        "every place taken",
        || {
            let s = serve.client().ask(json!({"cmd": "status"}));
            match connected(&s) + evicted(&s) >= 137 {
                true => Ok(()),
                false => Err(s),
            }
        },
    );
    // Then more than the descriptors could hold were they all kept: each
    // newcomer is served, the longest idle making room (one after the
    // other: an evicted connection holds its descriptor until its line is
    // written), and the service never holds more than its limit.
    let mut served: Vec<Client> = Vec::new();
    for _ in 0..114 {
        let mut c = serve.client();
        let answer = c.ask(json!({"cmd": "status"}));
        assert_eq!(answer["ok"], true, "{answer}");
        assert!(connected(&answer) <= 137, "{answer}");
        served.push(c);
    }
    let after = serve.client().ask(json!({"cmd": "status"}));
    assert!(
        after["clients"]["evicted"].as_u64().unwrap() >= 100,
        "{after}"
    );
    assert_eq!(after["clients"]["refused"], 0, "{after}");
    // Meanwhile the replay opens its files as ever: frames keep coming, none
    // skipped for want of a descriptor.
    let before = serve.client().ask(json!({"cmd": "status"}));
    wait_until_every(
        Duration::from_secs(20),
        Duration::from_millis(50),
        "ten more frames analysed",
        || {
            let s = serve.client().ask(json!({"cmd": "status"}));
            assert_eq!(skipped(&s), 0, "{s}");
            match analysed(&s) >= analysed(&before) + 10 {
                true => Ok(()),
                false => Err(s),
            }
        },
    );
    assert!(
        !serve.log().contains("Too many open files"),
        "{}",
        serve.log()
    );
    assert!(analysed(&first) >= 1);
    drop((idle, served));
    serve.signal(libc::SIGTERM);
    let status = serve.wait_exit(Duration::from_secs(10));
    assert_eq!(status.code(), Some(0), "{status:?}");
}
