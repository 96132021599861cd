//! The configuration file: raw TOML parsed, then validated into settings.
//!
//! One file configures everything (`config/fibregrasp.toml` documents every
//! key). Each section is its own struct; unknown keys and out-of-range values
//! are errors that name the key, e.g. `analysis.e_max_um`.

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use crate::imageio::ImageLimits;
use crate::params::AnalysisParams;
use crate::source::gige_config::GigeConfig;
use crate::track::TrackingParams;
use crate::validate::{check, finite_within, key_of_toml_error, socket_addr, ParamError};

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
}

impl Config {
    /// Parses and validates configuration text; `origin` names it in errors.
    pub fn from_toml_str(text: &str, origin: &str) -> Result<Self, ConfigError> {
        let cfg: Config = toml::from_str(text).map_err(|e| ConfigError::Parse {
            path: origin.to_string(),
            key: key_of_toml_error(&e),
            message: e.message().to_string(),
        })?;
        cfg.validate(origin)?;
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

/// Checks an `fps` key: frames per second of a source.
fn check_fps(fps: f64) -> Result<(), ParamError> {
    check(fps.is_finite() && fps > 0.0 && fps <= 1000.0, "fps", || {
        format!("must be within (0, 1000] frames per second, got {fps}")
    })
}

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
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SourceConfig {
    /// Which source runs; the others' sections are ignored.
    pub kind: SourceKind,
    /// `[source.replay]`.
    pub replay: ReplayConfig,
    /// `[source.sim]`.
    pub sim: SimConfig,
    /// `[source.gige]`: the GigE Vision camera (its keys are documented in
    /// `source::gige_config`).
    pub gige: GigeConfig,
}

impl Default for SourceConfig {
    fn default() -> Self {
        SourceConfig {
            kind: SourceKind::Sim,
            replay: ReplayConfig::default(),
            sim: SimConfig::default(),
            gige: GigeConfig::default(),
        }
    }
}

impl SourceConfig {
    /// Checks the section of the selected source (and the others' ranges).
    pub fn validate(&self) -> Result<(), ParamError> {
        self.replay.validate().map_err(|e| e.under("replay"))?;
        if self.kind == SourceKind::Replay {
            check(
                self.replay.dir.is_some() || !self.replay.files.is_empty(),
                "replay.dir",
                || "a replay source needs `dir` or `files`".into(),
            )?;
        }
        self.sim.validate().map_err(|e| e.under("sim"))?;
        // The camera's table needs an address only when it is used; a table
        // written but not selected is still checked.
        if self.kind == SourceKind::Gige || self.gige != GigeConfig::default() {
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
}

impl Default for ReplayConfig {
    fn default() -> Self {
        ReplayConfig {
            dir: None,
            files: Vec::new(),
            fps: 9.0,
            once: false,
        }
    }
}

impl ReplayConfig {
    /// Checks the values, naming the first bad key.
    pub fn validate(&self) -> Result<(), ParamError> {
        check_fps(self.fps)
    }
}

/// `[source.sim]`: the simulated camera.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SimConfig {
    /// Seed of the first scene; scene `n` uses `seed + n`, so a run is reproducible.
    pub seed: u64,
    /// Frames per second.
    pub fps: f64,
    /// What the scenes look like (the scene generator's spec).
    pub spec: crate::synth::SceneSpec,
}

impl Default for SimConfig {
    fn default() -> Self {
        SimConfig {
            seed: 1,
            fps: 9.0,
            spec: crate::synth::SceneSpec::default(),
        }
    }
}

impl SimConfig {
    /// Checks the values, naming the first bad key.
    pub fn validate(&self) -> Result<(), ParamError> {
        check_fps(self.fps)?;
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
}

impl Default for PipelineConfig {
    fn default() -> Self {
        PipelineConfig {
            channel_capacity: 2,
            stale_after_ms: 2000,
            timing_window: 1000,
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
        )
    }
}

/// `[server]`: the TCP endpoint speaking newline-delimited JSON.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ServerConfig {
    /// Address and port to listen on; loopback unless deliberately opened.
    pub listen: String,
    /// Clients served at once; more are told so and closed.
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
            max_clients: 256,
            max_line_bytes: 64 * 1024,
            idle_timeout_s: 300,
            latest_wait_timeout_ms: 5000,
            subscriber_queue: 16,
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
    /// Pages watching at once (each holds an event stream); more are refused.
    pub max_viewers: usize,
}

impl Default for WebConfig {
    fn default() -> Self {
        WebConfig {
            enabled: false,
            listen: WebConfig::LISTEN.into(),
            max_render_rate: 10.0,
            max_viewers: 16,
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
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn empty_file_is_the_defaults() {
        assert_eq!(Config::from_toml_str("", "t").unwrap(), Config::default());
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
            ("[source.sim.spec]\nwidth = 1\n", "source.sim.spec.width"),
            (
                "[pipeline]\nchannel_capacity = 0\n",
                "pipeline.channel_capacity",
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
        ] {
            let e = Config::from_toml_str(text, "t").unwrap_err();
            assert!(e.to_string().contains(key), "{text:?}: {e}");
        }
        let ok = Config::from_toml_str(
            "[source]\nkind = \"replay\"\n[source.replay]\ndir = \"frames\"\nonce = true\n",
            "t",
        )
        .unwrap();
        assert_eq!(ok.source.kind, SourceKind::Replay);
        assert!(ok.source.replay.once);
    }
}

#[cfg(test)]
mod example_file {
    #[test]
    fn the_documented_example_is_valid_and_is_the_defaults() {
        let text = include_str!("../config/fibregrasp.toml");
        let cfg = super::Config::from_toml_str(text, "config/fibregrasp.toml").unwrap();
        assert_eq!(cfg.analysis, crate::params::AnalysisParams::default());
        assert_eq!(cfg.tracking, crate::track::TrackingParams::default());
        assert_eq!(cfg, super::Config::default());
    }

    #[test]
    fn the_demo_config_is_valid() {
        let text = include_str!("../config/demo.toml");
        super::Config::from_toml_str(text, "config/demo.toml").unwrap();
    }
}
