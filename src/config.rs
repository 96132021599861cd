//! The configuration file: raw TOML parsed, then validated into settings.
//!
//! One file configures everything (`config/fibregrasp.toml` documents every
//! key). Each section is its own struct; unknown keys and out-of-range values
//! are errors that name the key, e.g. `analysis.e_max_um`.

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use crate::attempt::AttemptParams;
use crate::imageio::ImageLimits;
use crate::params::AnalysisParams;
use crate::source::check_fps;
use crate::source::gige_config::GigeConfig;
use crate::source::watchdog::check_watchdog_ms;
use crate::track::TrackingParams;
use crate::validate::{
    check, finite_within, key_of_toml_error, key_position, socket_addr, toml_place, ParamError,
};

/// A configuration that cannot be used, naming the key (or the file).
#[derive(Debug, thiserror::Error)]
pub enum ConfigError {
    /// The file cannot be read.
    #[error("{path}: {source}")]
    Read {
        /// The file.
        path: String,
        /// Why.
        source: std::io::Error,
    },
    /// Malformed TOML, an unknown key or a value of the wrong type.
    #[error("{path}: `{key}`: {message}")]
    Parse {
        /// The file.
        path: String,
        /// The offending key, as far as it can be told.
        key: String,
        /// The parser's message.
        message: String,
    },
    /// A value out of range.
    #[error("{path}: `{key}`: {message}")]
    Invalid {
        /// The file.
        path: String,
        /// The full key, e.g. `analysis.e_max_um`.
        key: String,
        /// What is wrong.
        message: String,
    },
}

/// The whole configuration file.
#[derive(Debug, Clone, Default, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Config {
    /// `[analysis]`: the paper's parameters.
    pub analysis: AnalysisParams,
    /// `[image]`: limits on and conversion of input images.
    pub image: ImageLimits,
    /// `[source]`: where the service's frames come from.
    pub source: SourceConfig,
    /// `[pipeline]`: the frame channel between acquisition and analysis.
    pub pipeline: PipelineConfig,
    /// `[server]`: the TCP/JSON endpoint and its limits.
    pub server: ServerConfig,
    /// `[calibration]`: pixel → stage coordinates for the bench.
    pub calibration: CalibrationConfig,
    /// `[log]`: how the service logs.
    pub log: LogConfig,
    /// `[web]`: the live view's web page.
    pub web: WebConfig,
    /// `[tracking]`: how fibres keep their ids across frames.
    pub tracking: TrackingParams,
    /// `[metrics]`: `/metrics` on a listener of its own.
    pub metrics: MetricsConfig,
    /// `[attempts]`: how grasp attempts are judged and logged.
    pub attempts: AttemptParams,
}

impl Config {
    /// Parses and validates configuration text; `origin` names it in errors.
    pub fn from_toml_str(text: &str, origin: &str) -> Result<Self, ConfigError> {
        let cfg: Config = toml::from_str(text).map_err(|e| match toml_place(text, &e) {
            // `file:line:column`, as compilers say it, and the full key.
            Some(place) => ConfigError::Parse {
                path: format!("{origin}:{}:{}", place.line, place.column),
                key: place.key.unwrap_or_else(|| key_of_toml_error(&e)),
                message: e.message().trim_end().replace('\n', "; "),
            },
            None => ConfigError::Parse {
                path: origin.to_string(),
                key: key_of_toml_error(&e),
                message: e.message().to_string(),
            },
        })?;
        cfg.validate(origin).map_err(|e| match e {
            ConfigError::Invalid { path, key, message } => ConfigError::Invalid {
                path: match key_position(text, &key) {
                    Some((line, column)) => format!("{path}:{line}:{column}"),
                    None => path,
                },
                key,
                message,
            },
            other => other,
        })?;
        Ok(cfg)
    }

    /// Reads, parses and validates a configuration file.
    pub fn load(path: &Path) -> Result<Self, ConfigError> {
        let origin = path.display().to_string();
        let text = std::fs::read_to_string(path).map_err(|source| ConfigError::Read {
            path: origin.clone(),
            source,
        })?;
        Self::from_toml_str(&text, &origin)
    }

    /// Checks every section, naming the first bad key in full.
    pub fn validate(&self, origin: &str) -> Result<(), ConfigError> {
        let sections = [
            ("analysis", self.analysis.validate()),
            ("image", self.image.validate()),
            ("source", self.source.validate()),
            ("pipeline", self.pipeline.validate()),
            ("server", self.server.validate()),
            ("calibration", self.calibration.validate()),
            ("log", self.log.validate()),
            ("web", self.web.validate()),
            ("tracking", self.tracking.validate()),
            ("metrics", self.metrics.validate()),
            ("attempts", self.attempts.validate()),
        ];
        for (section, checked) in sections {
            checked.map_err(|e| {
                let e = e.under(section);
                ConfigError::Invalid {
                    path: origin.to_string(),
                    key: e.key,
                    message: e.message,
                }
            })?;
        }
        Ok(())
    }
}

// ---------------------------------------------------------------------------
// The service's sections: [source], [pipeline], [server], [calibration], [log].
// ---------------------------------------------------------------------------

/// Which camera feeds the service.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum SourceKind {
    /// Synthetic scenes made on the fly: the built-in demo, no camera, no files.
    Sim,
    /// Image files played back at a frame rate: the fake camera of the tests.
    Replay,
    /// The GigE Vision camera (Aravis), configured in `[source.gige]`.
    Gige,
}

/// `[source]`.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SourceConfig {
    /// Which source runs; the others' sections are ignored. No default: a
    /// service serves nothing until a source is chosen on purpose, so that
    /// a freshly installed one never serves simulated fibres to a bench
    /// that expects its camera (see [`SourceConfig::chosen`]).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub kind: Option<SourceKind>,
    /// `[source.replay]`.
    pub replay: ReplayConfig,
    /// `[source.sim]`.
    pub sim: SimConfig,
    /// `[source.gige]`: the GigE Vision camera (its keys are documented in
    /// `source::gige_config`).
    pub gige: GigeConfig,
}

impl SourceConfig {
    /// What `source.kind` says when it is not set: the key, and the three
    /// choices.
    pub const NOT_CHOSEN: &'static str = "not set: the service serves nothing until a source \
         is chosen on purpose; set `kind` under [source] to \"gige\" (the camera at \
         [source.gige] address), \"replay\" (image files in [source.replay]) or \"sim\" \
         (simulated fibres, to try the service; never for the bench), or give \
         `serve` --sim or --replay PATH";

    /// The source chosen, or the error naming `source.kind` and the choices.
    ///
    /// ```
    /// use fibregrasp::config::{SourceConfig, SourceKind};
    /// let mut s = SourceConfig::default();
    /// let e = s.chosen().unwrap_err();
    /// assert_eq!(e.key, "kind");
    /// assert!(e.message.contains("\"gige\"") && e.message.contains("\"sim\""), "{e}");
    /// s.kind = Some(SourceKind::Gige);
    /// assert_eq!(s.chosen().unwrap(), SourceKind::Gige);
    /// ```
    pub fn chosen(&self) -> Result<SourceKind, ParamError> {
        self.kind
            .ok_or_else(|| ParamError::new("kind", Self::NOT_CHOSEN))
    }

    /// Checks the section of the selected source (and the others' ranges).
    pub fn validate(&self) -> Result<(), ParamError> {
        self.replay.validate().map_err(|e| e.under("replay"))?;
        if self.kind == Some(SourceKind::Replay) {
            check(
                self.replay.dir.is_some() || !self.replay.files.is_empty(),
                "replay.dir",
                || "a replay source needs `dir` or `files`".into(),
            )?;
        }
        self.sim.validate().map_err(|e| e.under("sim"))?;
        // The camera's table needs an address only when it is used; a table
        // written but not selected is still checked.
        if self.kind == Some(SourceKind::Gige) || self.gige != GigeConfig::default() {
            self.gige.validate().map_err(|e| e.under("gige"))?;
        }
        Ok(())
    }
}

/// `[source.replay]`: image files played back as a camera.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ReplayConfig {
    /// A directory whose image files are played in name order (`files` wins when both are set).
    pub dir: Option<PathBuf>,
    /// An explicit list of files, played in this order.
    pub files: Vec<PathBuf>,
    /// Frames per second (the bench camera runs at about 9).
    pub fps: f64,
    /// Play the files once and stop, instead of looping forever.
    pub once: bool,
    /// No good frame for this long (ms; files deleted, unreadable, broken)
    /// and `status` says `stalled` with the reason, results are not fresh;
    /// at least two frame intervals are allowed. 0 turns it off. The same
    /// name and meaning as `[source.gige] watchdog_ms`.
    pub watchdog_ms: u32,
}

impl Default for ReplayConfig {
    fn default() -> Self {
        ReplayConfig {
            dir: None,
            files: Vec::new(),
            fps: 9.0,
            once: false,
            watchdog_ms: crate::source::replay::DEFAULT_WATCHDOG.as_millis() as u32,
        }
    }
}

impl ReplayConfig {
    /// Checks the values, naming the first bad key.
    pub fn validate(&self) -> Result<(), ParamError> {
        check_fps(self.fps)?;
        check_watchdog_ms(self.watchdog_ms)
    }

    /// The watchdog, `None` when off.
    pub fn watchdog(&self) -> Option<std::time::Duration> {
        crate::source::watchdog::watchdog(self.watchdog_ms)
    }
}

/// `[source.sim]`: the simulated camera.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SimConfig {
    /// What the frames show: one scene drifting like the bench's (the
    /// default, for trying tracking) or an unrelated scene per frame.
    pub mode: SimMode,
    /// Seed of the scene (`drift`: of the layout, its changes and the noise;
    /// `scenes`: of the first scene, scene `n` uses `seed + n`), so a run is
    /// reproducible.
    pub seed: u64,
    /// Frames per second.
    pub fps: f64,
    /// `drift`: the fastest the scene drifts (µm/s). It wanders slowly about
    /// where it started, as fibres do in the bench's water, and stays within
    /// about half a millimetre of it. 0: still.
    pub drift_um_per_s: f64,
    /// `drift`: mean time between two turns of the rotary table (s), which
    /// turn the whole scene at once about the well's centre; 0: never.
    pub turn_every_s: f64,
    /// `drift`: the largest turn of the table (degrees); a turn is between a
    /// third of this and this, either way.
    pub turn_deg: f64,
    /// `drift`: mean time between two fibres arriving or leaving (s): a
    /// fibre leaves the scene or a new one arrives at the rim, keeping the
    /// count within the spec's `fibres_min..=fibres_max`; 0: never.
    pub churn_every_s: f64,
    /// `drift`: the true map of the simulated stage, the linear part of
    /// pixel → stage µm (rows `[a, b]`, `[d, e]`, as `[calibration]
    /// px_to_stage_um` without its offset). When `sim_jog` moves the stage
    /// by `d` µm, the scene moves by `A⁻¹·d` px, so `fibregrasp calibrate`
    /// can be tried against a known answer. Unset: `spec.um_per_px` with
    /// the stage's +Y up the image, `[[s, 0], [0, -s]]`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub stage_px_to_um: Option<[[f64; 2]; 2]>,
    /// What the scenes look like (the scene generator's spec).
    pub spec: crate::synth::SceneSpec,
}

/// What the simulated camera shows (`[source.sim] mode`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum SimMode {
    /// One persistent scene that drifts, now and then turns, and whose
    /// fibres come and go: track ids and `stable_frames` behave as on the bench.
    #[default]
    Drift,
    /// A new, unrelated scene per frame (the generator's `render`): no track
    /// survives two frames; for exercising the analysis on many scenes.
    Scenes,
}

impl Default for SimConfig {
    fn default() -> Self {
        SimConfig {
            mode: SimMode::Drift,
            seed: 1,
            fps: 9.0,
            drift_um_per_s: 30.0,
            turn_every_s: 45.0,
            turn_deg: 20.0,
            churn_every_s: 15.0,
            stage_px_to_um: None,
            spec: crate::synth::SceneSpec::default(),
        }
    }
}

impl SimConfig {
    /// The simulated stage's true linear map (see
    /// [`stage_px_to_um`](Self::stage_px_to_um)).
    ///
    /// ```
    /// use fibregrasp::config::SimConfig;
    /// assert_eq!(SimConfig::default().stage_map(), [[11.0, 0.0], [0.0, -11.0]]);
    /// ```
    pub fn stage_map(&self) -> [[f64; 2]; 2] {
        let s = self.spec.um_per_px;
        self.stage_px_to_um.unwrap_or([[s, 0.0], [0.0, -s]])
    }

    /// Checks the values, naming the first bad key.
    ///
    /// ```
    /// use fibregrasp::config::SimConfig;
    /// assert!(SimConfig::default().validate().is_ok());
    /// let bad = SimConfig { turn_deg: 400.0, ..SimConfig::default() };
    /// assert_eq!(bad.validate().unwrap_err().key, "turn_deg");
    /// ```
    pub fn validate(&self) -> Result<(), ParamError> {
        check_fps(self.fps)?;
        check(
            finite_within(self.drift_um_per_s, 0.0..=10_000.0),
            "drift_um_per_s",
            || format!("must be within 0..=10000 µm/s, got {}", self.drift_um_per_s),
        )?;
        for (key, v) in [
            ("turn_every_s", self.turn_every_s),
            ("churn_every_s", self.churn_every_s),
        ] {
            check(finite_within(v, 0.0..=86_400.0), key, || {
                format!("must be within 0..=86400 s (0: never), got {v}")
            })?;
        }
        check(
            finite_within(self.turn_deg, 0.0..=180.0),
            "turn_deg",
            || format!("must be within 0..=180 degrees, got {}", self.turn_deg),
        )?;
        if let Some(m) = &self.stage_px_to_um {
            let det = m[0][0] * m[1][1] - m[0][1] * m[1][0];
            check(
                m.iter().flatten().all(|v| v.is_finite()) && (0.01..=1.0e6).contains(&det.abs()),
                "stage_px_to_um",
                || {
                    format!(
                        "must be finite with a scale |det|^(1/2) within 0.1..=1000 µm/px, \
                         got {m:?}"
                    )
                },
            )?;
        }
        self.spec.validate().map_err(|e| e.under("spec"))
    }
}

/// `[pipeline]`: between the camera and the analysis.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct PipelineConfig {
    /// Frames waiting for the analysis; when full the oldest is dropped, so the
    /// analysis always works on the newest frame. Small keeps results fresh.
    pub channel_capacity: usize,
    /// A result older than this (ms) is reported `fresh: false` even while the
    /// source claims to run, so a stalled camera is never mistaken for a still scene.
    pub stale_after_ms: u64,
    /// Analysis times kept for the p50 / p99 of `status`.
    pub timing_window: usize,
    /// Threads the analysis of one frame may use (its blobs inspected in
    /// parallel; the same result on any number): 2 halves the time a frame
    /// waits for its result where a second core is free.
    pub analysis_threads: usize,
}

impl Default for PipelineConfig {
    fn default() -> Self {
        PipelineConfig {
            channel_capacity: 2,
            stale_after_ms: 2000,
            timing_window: 1000,
            analysis_threads: 2,
        }
    }
}

impl PipelineConfig {
    /// Checks the values, naming the first bad key.
    pub fn validate(&self) -> Result<(), ParamError> {
        check(
            (1..=64).contains(&self.channel_capacity),
            "channel_capacity",
            || {
                format!(
                    "must be within 1..=64 frames, got {}",
                    self.channel_capacity
                )
            },
        )?;
        check(self.stale_after_ms >= 1, "stale_after_ms", || {
            "must be at least 1 ms".into()
        })?;
        check(
            (1..=1_000_000).contains(&self.timing_window),
            "timing_window",
            || format!("must be within 1..=1000000, got {}", self.timing_window),
        )?;
        check(
            (1..=64).contains(&self.analysis_threads),
            "analysis_threads",
            || {
                format!(
                    "must be within 1..=64 threads, got {}",
                    self.analysis_threads
                )
            },
        )
    }
}

/// `[server]`: the TCP endpoint speaking newline-delimited JSON.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ServerConfig {
    /// Address and port to listen on; loopback unless deliberately opened.
    pub listen: String,
    /// Connections held at once. When all are taken a newcomer is still
    /// served: the subscription furthest behind, or else the connection idle
    /// for longest, is told `evicted` and closed to make room; only when
    /// every connection is in the middle of a request is the newcomer told
    /// `too_many_clients`. Each costs one file descriptor and its buffers (8 KiB to write, 4 KiB to read).
    pub max_clients: usize,
    /// Longest request line (bytes); longer ones get an error and are discarded.
    pub max_line_bytes: usize,
    /// A client that sends nothing for this long (s) is closed; 0 never closes.
    /// Subscribed clients are exempt: they only listen.
    pub idle_timeout_s: u64,
    /// How long `latest` with `min_seq` waits for a newer frame (ms).
    pub latest_wait_timeout_ms: u64,
    /// Results queued per subscriber; a subscriber that falls further behind
    /// skips frames (and is told how many) instead of slowing anyone.
    pub subscriber_queue: usize,
    /// A subscription that cannot take a result for this long (ms) — its
    /// socket still holds the previous line unacknowledged — is told
    /// `lagging` and closed, so it neither holds a place nor later reads
    /// old results. Best at or below `pipeline.stale_after_ms`.
    pub subscriber_lag_ms: u64,
    /// Whether `set_params` may change the analysis parameters live.
    pub allow_set_params: bool,
    /// A shared secret: when set, every request must carry it as
    /// `"token": "..."` (answered `unauthorized` otherwise), so that on an
    /// opened port only the bench's own software can ask or change anything.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub token: Option<String>,
}

impl Default for ServerConfig {
    fn default() -> Self {
        ServerConfig {
            listen: ServerConfig::LISTEN.into(),
            max_clients: 1024,
            max_line_bytes: 64 * 1024,
            idle_timeout_s: 300,
            latest_wait_timeout_ms: 5000,
            subscriber_queue: 16,
            subscriber_lag_ms: 2000,
            allow_set_params: false,
            token: None,
        }
    }
}

impl ServerConfig {
    /// The default `listen`, also shown as the form a bad one should take.
    const LISTEN: &'static str = "127.0.0.1:7878";

    /// The listen address, parsed. Call [`validate`](Self::validate) first.
    pub fn listen_addr(&self) -> std::net::SocketAddr {
        socket_addr("listen", &self.listen, Self::LISTEN).expect("validated listen address")
    }

    /// Checks the values, naming the first bad key.
    pub fn validate(&self) -> Result<(), ParamError> {
        socket_addr("listen", &self.listen, Self::LISTEN)?;
        check(
            (1..=100_000).contains(&self.max_clients),
            "max_clients",
            || format!("must be within 1..=100000, got {}", self.max_clients),
        )?;
        check(
            (256..=16 * 1024 * 1024).contains(&self.max_line_bytes),
            "max_line_bytes",
            || format!("must be within 256..=16777216, got {}", self.max_line_bytes),
        )?;
        check(
            (1..=3_600_000).contains(&self.latest_wait_timeout_ms),
            "latest_wait_timeout_ms",
            || {
                format!(
                    "must be within 1..=3600000 ms, got {}",
                    self.latest_wait_timeout_ms
                )
            },
        )?;
        check(
            (1..=4096).contains(&self.subscriber_queue),
            "subscriber_queue",
            || format!("must be within 1..=4096, got {}", self.subscriber_queue),
        )?;
        check(
            (1..=3_600_000).contains(&self.subscriber_lag_ms),
            "subscriber_lag_ms",
            || {
                format!(
                    "must be within 1..=3600000 ms, got {}",
                    self.subscriber_lag_ms
                )
            },
        )?;
        let token = self.token.as_deref().unwrap_or("x");
        check(
            (1..=1024).contains(&token.len()) && !token.chars().any(char::is_control),
            "token",
            || "must be 1 to 1024 bytes without control characters".into(),
        )
    }
}

/// `[calibration]`: from image pixels to the bench's stage.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct CalibrationConfig {
    /// Affine map pixel → stage µm, rows `[a, b, c]` and `[d, e, f]`:
    /// `X = a·x + b·y + c`, `Y = d·x + e·y + f`. When set, grasps carry `points_stage_um`.
    pub px_to_stage_um: Option<[[f64; 3]; 2]>,
    /// Direction of the grippers' closing axis in stage coordinates (degrees from
    /// +X towards +Y). When set, graspable fibres carry `table_rotation_deg`.
    pub gripper_axis_deg: Option<f64>,
}

impl CalibrationConfig {
    /// Checks the values, naming the first bad key.
    pub fn validate(&self) -> Result<(), ParamError> {
        if let Some(m) = &self.px_to_stage_um {
            check(
                m.iter().flatten().all(|v| v.is_finite()),
                "px_to_stage_um",
                || "every coefficient must be a finite number".into(),
            )?;
            let det = m[0][0] * m[1][1] - m[0][1] * m[1][0];
            check(det.abs() > 1e-12, "px_to_stage_um", || {
                "the 2x2 part is singular: it would map the image onto a line".into()
            })?;
        }
        if let Some(a) = self.gripper_axis_deg {
            check(a.is_finite(), "gripper_axis_deg", || {
                format!("must be a finite angle, got {a}")
            })?;
        }
        Ok(())
    }
}

/// How logs are written.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum LogFormat {
    /// Human-readable lines.
    Text,
    /// One JSON object per line, for log collectors.
    Json,
}

/// `[log]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct LogConfig {
    /// A `tracing` filter (`info`, `fibregrasp=debug,warn`, ...); `RUST_LOG` overrides it.
    pub level: String,
    /// `text` or `json`.
    pub format: LogFormat,
}

impl Default for LogConfig {
    fn default() -> Self {
        LogConfig {
            level: "info".into(),
            format: LogFormat::Text,
        }
    }
}

impl LogConfig {
    /// Checks the values, naming the first bad key.
    pub fn validate(&self) -> Result<(), ParamError> {
        tracing_subscriber::EnvFilter::try_new(&self.level)
            .map(|_| ())
            .map_err(|e| ParamError::new("level", format!("{:?}: {e}", self.level)))
    }
}

/// `[web]`: the live view, a web page served by the service itself.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct WebConfig {
    /// Whether to serve the page at all: off unless wanted, so a bench PC
    /// opens no port it was not asked to.
    pub enabled: bool,
    /// Address and port of the page; loopback unless deliberately opened.
    pub listen: String,
    /// Pictures drawn per second at most, for the page and `snapshot`
    /// together, however many watch: drawing never competes with the analysis
    /// for more than this.
    pub max_render_rate: f64,
    /// Pages watching at once (each holds an event stream); when all places
    /// are taken, the stream that took no event for longest gives its place
    /// if it has been stalled for a while, else the newcomer is refused.
    pub max_viewers: usize,
    /// Connections to the page at once; more are answered 503 and closed.
    /// Well below the process' descriptor limit, which the TCP server, the
    /// replay and the camera need too.
    pub max_connections: usize,
    /// A request's head must arrive within this (ms) of the connection's
    /// opening or of the previous answer, else the connection is closed: a
    /// client that opens connections and sends nothing holds no place for long.
    pub header_timeout_ms: u64,
    /// A connection on which no byte moves either way for this long (s) is
    /// closed: an answer the client stopped reading holds no place for ever.
    /// An event stream carries the status every second, so a page that
    /// reads is never idle.
    pub idle_timeout_s: u64,
    /// Names (`host` or `host:port`) the page may be opened under besides its
    /// own address (and `localhost` when on loopback): a request with any
    /// other `Host` is refused, so that a web site cannot reach the page
    /// through a name of its own (DNS rebinding).
    pub allowed_hosts: Vec<String>,
}

impl Default for WebConfig {
    fn default() -> Self {
        WebConfig {
            enabled: false,
            listen: WebConfig::LISTEN.into(),
            max_render_rate: 10.0,
            max_viewers: 16,
            max_connections: 128,
            header_timeout_ms: 10_000,
            idle_timeout_s: 60,
            allowed_hosts: Vec::new(),
        }
    }
}

impl WebConfig {
    /// The default `listen`, also shown as the form a bad one should take.
    const LISTEN: &'static str = "127.0.0.1:8080";

    /// The listen address, parsed. Call [`validate`](Self::validate) first.
    pub fn listen_addr(&self) -> std::net::SocketAddr {
        socket_addr("listen", &self.listen, Self::LISTEN).expect("validated listen address")
    }

    /// Checks the values, naming the first bad key.
    pub fn validate(&self) -> Result<(), ParamError> {
        socket_addr("listen", &self.listen, Self::LISTEN)?;
        check(
            finite_within(self.max_render_rate, 0.1..=100.0),
            "max_render_rate",
            || {
                format!(
                    "must be within 0.1..=100 pictures/s, got {}",
                    self.max_render_rate
                )
            },
        )?;
        check(
            (1..=1000).contains(&self.max_viewers),
            "max_viewers",
            || format!("must be within 1..=1000, got {}", self.max_viewers),
        )?;
        check(
            (2..=100_000).contains(&self.max_connections),
            "max_connections",
            || format!("must be within 2..=100000, got {}", self.max_connections),
        )?;
        check(
            (100..=600_000).contains(&self.header_timeout_ms),
            "header_timeout_ms",
            || {
                format!(
                    "must be within 100..=600000 ms, got {}",
                    self.header_timeout_ms
                )
            },
        )?;
        check(
            (1..=86_400).contains(&self.idle_timeout_s),
            "idle_timeout_s",
            || format!("must be within 1..=86400 s, got {}", self.idle_timeout_s),
        )?;
        for host in &self.allowed_hosts {
            check(
                crate::http::guard::HostName::parse(host).is_some(),
                "allowed_hosts",
                || format!("{host:?} is not a host name or host:port, e.g. \"bench-pc.lab:8080\""),
            )?;
        }
        Ok(())
    }
}

mod metrics;
pub use metrics::MetricsConfig;

pub mod reference;

#[cfg(test)]
mod tests;

#[cfg(test)]
mod example_file;
