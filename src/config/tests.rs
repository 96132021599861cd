//! The configuration's checks: every key's range, the errors' keys and
//! places, and the sections that depend on each other.

use super::*;

#[test]
fn every_config_error_names_the_full_key_and_its_line_and_column() {
    for (text, place, key) in [
        (
            "[analysis]\nthreshold = \"seventy\"\n",
            "f.toml:2:13",
            "analysis.threshold",
        ),
        (
            "[analysis]\nd_min_um = \"500\"\n",
            "f.toml:2:12",
            "analysis.d_min_um",
        ),
        ("[analysis\nthreshold = 3\n", "f.toml:1:10", "[analysis"),
        ("[source]\nkind = \"camera\"\n", "f.toml:2:8", "source.kind"),
        (
            "[server]\nmax_clientz = 1\n",
            "f.toml:2:1",
            "server.max_clientz",
        ),
        (
            "\n[server]\n  max_clients = 0\n",
            "f.toml:3:3",
            "server.max_clients",
        ),
        (
            "[source.replay]\nfps = 0.0\n[source]\nkind = \"replay\"\n",
            "f.toml:2:1",
            "source.replay.fps",
        ),
        (
            "[web]\n\n[metrics]\nlisten = \"9464\"\n",
            "f.toml:4:1",
            "metrics.listen",
        ),
    ] {
        let e = Config::from_toml_str(text, "f.toml").unwrap_err();
        let (path, k) = match &e {
            ConfigError::Parse { path, key, .. } | ConfigError::Invalid { path, key, .. } => {
                (path.as_str(), key.as_str())
            }
            other => panic!("{other}"),
        };
        assert_eq!((path, k), (place, key), "{text:?}: {e}");
    }
}

#[test]
fn empty_file_is_the_defaults() {
    let cfg = Config::from_toml_str("", "t").unwrap();
    assert_eq!(cfg.into_raw(), RawConfig::default());
}

#[test]
fn bad_values_name_the_full_key() {
    let e = Config::from_toml_str("[analysis]\nd_min_um = -1\n", "t").unwrap_err();
    assert!(e.to_string().contains("analysis.d_min_um"), "{e}");
    let e = Config::from_toml_str("[analysis]\nbogus = 1\n", "t").unwrap_err();
    assert!(e.to_string().contains("bogus"), "{e}");
    let e = Config::from_toml_str("[tracking]\nmotion_min_inliers = 1\n", "t").unwrap_err();
    assert!(e.to_string().contains("tracking.motion_min_inliers"), "{e}");
    let e = Config::from_toml_str("[nosuch]\n", "t").unwrap_err();
    assert!(e.to_string().contains("nosuch"), "{e}");
}

#[test]
fn service_sections_name_the_full_key() {
    for (text, key) in [
        ("[source]\nkind = \"replay\"\n", "source.replay.dir"),
        ("[source.replay]\nfps = 0\n", "source.replay.fps"),
        (
            "[source.replay]\nwatchdog_ms = 50\n",
            "source.replay.watchdog_ms",
        ),
        ("[source.sim.spec]\nwidth = 1\n", "source.sim.spec.width"),
        (
            "[source.sim]\nmode = \"still\"\n",
            "expected `drift` or `scenes`",
        ),
        (
            "[source.sim]\ndrift_um_per_s = -1\n",
            "source.sim.drift_um_per_s",
        ),
        (
            "[source.sim]\nturn_every_s = nan\n",
            "source.sim.turn_every_s",
        ),
        (
            "[source.sim]\nchurn_every_s = -5\n",
            "source.sim.churn_every_s",
        ),
        (
            "[source.sim]\nstage_px_to_um = [[11.0, 0.0], [22.0, 0.0]]\n",
            "source.sim.stage_px_to_um",
        ),
        (
            "[pipeline]\nchannel_capacity = 0\n",
            "pipeline.channel_capacity",
        ),
        (
            "[pipeline]\nanalysis_threads = 0\n",
            "pipeline.analysis_threads",
        ),
        ("[server]\nlisten = \"nowhere\"\n", "server.listen"),
        ("[server]\nmax_line_bytes = 1\n", "server.max_line_bytes"),
        (
            "[calibration]\npx_to_stage_um = [[1.0, 2.0, 0.0], [2.0, 4.0, 0.0]]\n",
            "calibration.px_to_stage_um",
        ),
        ("[log]\nlevel = \"=!=\"\n", "log.level"),
        ("[web]\nlisten = \"8080\"\n", "web.listen"),
        ("[web]\nmax_render_rate = 0\n", "web.max_render_rate"),
        ("[web]\nmax_viewers = 0\n", "web.max_viewers"),
        ("[web]\nmax_connections = 1\n", "web.max_connections"),
        ("[web]\nheader_timeout_ms = 0\n", "web.header_timeout_ms"),
        ("[web]\nidle_timeout_s = 0\n", "web.idle_timeout_s"),
        ("[web]\nallowed_hosts = [\"a b:1\"]\n", "web.allowed_hosts"),
    ] {
        let e = Config::from_toml_str(text, "t").unwrap_err();
        assert!(e.to_string().contains(key), "{text:?}: {e}");
    }
    let ok = Config::from_toml_str(
        "[source]\nkind = \"replay\"\n[source.replay]\ndir = \"frames\"\nonce = true\n",
        "t",
    )
    .unwrap();
    assert_eq!(ok.source.kind, Some(SourceKind::Replay));
    assert!(ok.source.replay.once);
}

#[test]
fn metrics_listen_is_off_by_default_and_a_bare_port_is_on_loopback() {
    assert_eq!(RawConfig::default().metrics.listen_addr(), None);
    let cfg = Config::from_toml_str("[metrics]\nlisten = \":9464\"\n", "f.toml").unwrap();
    assert_eq!(
        cfg.metrics.listen_addr(),
        Some("127.0.0.1:9464".parse().unwrap())
    );
    let cfg = Config::from_toml_str("[metrics]\nlisten = \"0.0.0.0:9100\"\n", "f.toml").unwrap();
    assert_eq!(
        cfg.metrics.listen_addr(),
        Some("0.0.0.0:9100".parse().unwrap())
    );
    let e = Config::from_toml_str("[metrics]\nlisten = \"localhost\"\n", "f.toml").unwrap_err();
    assert!(e.to_string().contains("metrics.listen"), "{e}");
    assert!(e.to_string().contains(":9464"), "{e}");
}
