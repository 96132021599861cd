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

/// A configuration file in a directory of its own, removed when dropped.
fn file(text: &str) -> (tempfile::TempDir, std::path::PathBuf) {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("f.toml");
    std::fs::write(&path, text).unwrap();
    (dir, path)
}

#[test]
fn a_loaded_file_names_its_bad_key_by_line_and_a_flag_by_the_command_line() {
    let (_dir, path) = file("[server]\n\n  max_clients = 0\n");
    let origin = path.display().to_string();
    let e = load(Some(&path)).unwrap_err();
    assert_eq!(
        e.to_string(),
        format!("{origin}:3:3: `server.max_clients`: must be within 1..=100000, got 0")
    );
    // A flag's bad value is the command line's; the file's still by line.
    let e = load_with(Some(&path), |flags| {
        flags.set("server.max_clients").server.max_clients = 7;
        flags.set("server.listen").server.listen = "nowhere".into();
        Ok(())
    })
    .unwrap_err();
    assert!(
        e.to_string().starts_with("command line: `server.listen`: "),
        "{e}"
    );
    // A flag that mends the file's value is taken: one validation, after it.
    let cfg = load_with(Some(&path), |flags| {
        flags.set("server.max_clients").server.max_clients = 7;
        Ok(())
    })
    .unwrap();
    assert_eq!(cfg.server.max_clients, 7);
    let e = load(Some(&path.with_extension("missing"))).unwrap_err();
    assert!(matches!(e, ConfigError::Read { .. }), "{e}");
}

#[test]
fn a_source_must_be_chosen_and_the_error_names_where_it_was_not() {
    let (_dir, path) = file("[server]\nlisten = \"127.0.0.1:0\"\n");
    let e = load(Some(&path)).unwrap().source_kind().unwrap_err();
    let want = format!("{}: `source.kind`: not set", path.display());
    assert!(e.to_string().starts_with(&want), "{e}");
    let e = load(None).unwrap().source_kind().unwrap_err();
    assert!(
        e.to_string()
            .starts_with("command line (no --config): `source.kind`: not set"),
        "{e}"
    );
    let e = RawConfig::default().validate().unwrap().source_kind();
    let e = e.unwrap_err().to_string();
    assert!(e.starts_with("configuration: `source.kind`"), "{e}");
    let cfg = load_with(None, |flags| {
        flags.set("source.kind").source.kind = Some(SourceKind::Sim);
        Ok(())
    })
    .unwrap();
    assert_eq!(cfg.source_kind().unwrap(), SourceKind::Sim);
}
