//! `[source.sim]`: the simulated camera, its scene and its stage.

use serde::{Deserialize, Serialize};

use crate::source::{check_fps, FPS};
use crate::validate::{check, within, ParamError, Range, Ranges};

/// `[source.sim]`: the simulated camera.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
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
#[derive(
    Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize, schemars::JsonSchema,
)]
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

/// `drift_um_per_s`.
const DRIFT_UM_PER_S: Range = Range::Within(0.0, 10_000.0);
/// `turn_every_s` and `churn_every_s`: up to a day; 0 is never.
const EVERY_S: Range = Range::Within(0.0, 86_400.0);
/// `turn_deg`.
const TURN_DEG: Range = Range::Within(0.0, 180.0);

impl SimConfig {
    /// The keys' ranges, as [`validate`](Self::validate) checks them.
    pub const RANGES: Ranges = &[
        ("fps", FPS),
        ("drift_um_per_s", DRIFT_UM_PER_S),
        ("turn_every_s", EVERY_S),
        ("turn_deg", TURN_DEG),
        ("churn_every_s", EVERY_S),
    ];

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
        within(
            "drift_um_per_s",
            self.drift_um_per_s,
            DRIFT_UM_PER_S,
            " µm/s",
        )?;
        for (key, v) in [
            ("turn_every_s", self.turn_every_s),
            ("churn_every_s", self.churn_every_s),
        ] {
            within(key, v, EVERY_S, " s (0: never)")?;
        }
        within("turn_deg", self.turn_deg, TURN_DEG, " degrees")?;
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
