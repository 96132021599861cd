//! The hub: the service's shared state, in a room of its own (as
//! mini-redis keeps its in `db.rs`). The latest result, the subscribers'
//! fan-out, the frame counters, the source's state, the parameters in use,
//! the tracker and (for the simulated camera) its stage and grasps, all
//! made by the service's builder before the hub and handed to it. The
//! pipeline's threads write; the server and the web page read. It knows no
//! wire format: the server makes its answers from what is here
//! (`server::response`). The grasp attempts are kept by the
//! [`attempt_book`](crate::attempt_book), under the tracker's lock.
//!
//! - [`published`]: one analysed frame as it is shared;
//! - [`counters`]: the frame counters and timing percentiles;
//! - [`histograms`]: analysis time and latency in buckets, for `/metrics`;
//! - [`rate`]: the measured frame rate;
//! - [`Hub::service_status`]: the hub's part of the `status` document, in
//!   the protocol's types ([`crate::protocol::status`]);
//! - [`tracking`]: the tracker and the attempt book under its lock, shared
//!   by the worker and the server;
//! - [`population`]: every tracked fibre seen, once, for `population` and
//!   the page's histograms.

use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::{Arc, Mutex, RwLock};
use std::time::{Duration, Instant, SystemTime};

use image::GrayImage;
use tokio::sync::{broadcast, watch};

use crate::analysis::params::AnalysisParams;
use crate::contract::Status;
use crate::pairs::Pairs;
use crate::protocol::status::{FramesStatus, LatestSummary, ServiceStatus, SourceStatus};
use crate::source::sim::{SimCells, SimGrasp, SimPlace, SimStage};
use crate::source::SourceState;
use crate::validate::ParamError;

pub mod counters;
pub mod histograms;
pub mod population;
pub mod published;
pub mod rate;
pub mod tracking;

pub use counters::{FrameCounts, Percentiles, TimingWindow};
pub use histograms::Histograms;
pub use population::{PopulationBook, PopulationView, Since};
pub use published::{unix_ms, FrameInfo, Published};
pub use rate::{FrameRate, FRAME_RATE_WINDOW};
pub use tracking::Tracking;

/// How fresh a result is, as every answer that carries one reports it.
#[derive(Debug, Clone, PartialEq, serde::Serialize, schemars::JsonSchema)]
pub struct Freshness {
    /// Age of the frame (ms).
    pub age_ms: f64,
    /// Whether it may be called fresh: the source is running and the frame
    /// is younger than `stale_after`.
    pub fresh: bool,
    /// The source's state, by its wire name (`running`, `stopped`, ...).
    pub source_state: String,
}

/// A state's wire name: the `state` it serialises with.
fn state_name(state: &SourceState) -> String {
    serde_json::to_value(state)
        .ok()
        .and_then(|v| v["state"].as_str().map(str::to_string))
        .unwrap_or_default()
}

/// The state shared between the pipeline's threads and the server, in the
/// groups the pipeline writes together and the server reads together.
pub struct Hub {
    /// The analysed frames: the latest (with its pixels) and the
    /// subscribers' fan-out, written together by `publish`.
    results: Results,
    /// What happened to the frames and how long they took: the figures of
    /// `status` and `/metrics`.
    meters: Meters,
    /// What the source is and what it is doing: every result's freshness
    /// depends on it.
    source: SourceCell,
    /// The parameters the next frame is analysed with, and whether a
    /// client may change them (`set_params`).
    params: ParamsCell,
    /// The pipeline threads' last signs of life, for the watchdog and the
    /// uptime.
    liveness: Liveness,
    /// The tracker, when the service tracks fibres: the worker tracks every
    /// result with it, the server announces stage moves to it and asks it
    /// for tracks and grasp attempts.
    tracking: Option<Arc<Tracking>>,
    /// The simulated camera's cells, when the source is its drifting scene:
    /// `sim_jog` moves its stage and `sim_grasp` asks for a grasp through
    /// them (neutral cells, not the camera).
    sim: Option<SimCells>,
    /// The fibre pairs: their parameters, plans kept for their checks, and
    /// the pair attempts' log.
    pairs: Arc<Pairs>,
    /// Every tracked single fibre seen clear, once (bounded): fed by
    /// `publish`, read by `population` and the page.
    population: Mutex<PopulationBook>,
}

/// The analysed frames as they are shared.
struct Results {
    /// The latest result; a watch channel, so `latest` with `min_seq` can
    /// wait for a newer one.
    latest: watch::Sender<Option<Arc<Published>>>,
    /// Fan-out to subscribers. Each receiver has its own place in a bounded
    /// ring: one that falls behind loses the oldest results (and learns how
    /// many), and publishing never waits for anyone.
    fan_out: broadcast::Sender<Arc<Published>>,
    /// Results queued per subscriber (the ring's size).
    subscriber_queue: usize,
    /// The pixels of the latest analysed frame, for pictures of it.
    latest_image: Mutex<Option<(u64, Arc<GrayImage>)>>,
    /// A result older than this is not fresh.
    stale_after: Duration,
}

/// The frame counters and timings.
struct Meters {
    /// Frame counters, changed together.
    counts: Mutex<FrameCounts>,
    /// When recent frames were received, for the measured frame rate.
    frame_rate: Mutex<FrameRate>,
    /// Recent analysis times.
    analysis_ms: Mutex<TimingWindow>,
    /// Recent capture → published latencies.
    latency_ms: Mutex<TimingWindow>,
    /// Every analysis time and capture → published latency since the
    /// start, in buckets (the windows above forget).
    histograms: Histograms,
}

/// The source as the hub knows it.
struct SourceCell {
    /// What the source is doing, its wire name, and its own counters.
    state: Mutex<(SourceState, String, serde_json::Value)>,
    /// Times the source went from another state to `reconnecting`.
    reconnects: AtomicU64,
    /// The source's kind (`sim`, `replay`, `gige`) and description.
    name: (String, String),
}

/// The analysis parameters in use.
struct ParamsCell {
    /// Parameters for the next frame; replaced whole by `set_params`.
    current: RwLock<Arc<AnalysisParams>>,
    /// Whether `set_params` is allowed.
    changeable: bool,
}

/// Signs of life of the pipeline's threads.
struct Liveness {
    /// When the service started: the clock of the signs below.
    started: Instant,
    /// Last sign of life of the analysis worker (ms since `started`);
    /// `u64::MAX` once it ended on purpose.
    worker_ms: AtomicU64,
    /// Last sign of life of the acquisition thread (ms since `started`).
    acquisition_ms: AtomicU64,
}

impl Liveness {
    /// Records a sign of life in `slot`, now.
    fn beat(&self, slot: &AtomicU64) {
        slot.store(self.started.elapsed().as_millis() as u64, Ordering::Relaxed);
    }
}

/// How the hub is set up.
#[derive(Debug, Clone)]
pub struct HubSettings {
    /// Source kind, e.g. `"replay"`.
    pub source_kind: String,
    /// The source's description.
    pub source_description: String,
    /// The initial analysis parameters (validated).
    pub params: AnalysisParams,
    /// Whether `set_params` is allowed.
    pub allow_set_params: bool,
    /// Results queued per subscriber.
    pub subscriber_queue: usize,
    /// Results older than this are not fresh.
    pub stale_after: Duration,
    /// Samples for the percentiles.
    pub timing_window: usize,
}

/// The parts the service builder makes before the hub and hands to it,
/// each when the service has one.
#[derive(Clone, Default)]
pub struct HubParts {
    /// The tracker the worker runs and the server asks.
    pub tracking: Option<Arc<Tracking>>,
    /// The simulated camera's stage and grasp cells, shared with the camera.
    pub sim: Option<SimCells>,
    /// The fibre pairs' plans and their log (`pairs`, `pair_check`).
    pub pairs: Arc<Pairs>,
}

impl Hub {
    /// A hub with no result yet, holding `parts`.
    pub fn new(s: HubSettings, parts: HubParts) -> Self {
        let subscriber_queue = s.subscriber_queue.max(1);
        let (latest, _) = watch::channel(None);
        let (fan_out, _) = broadcast::channel(subscriber_queue);
        Hub {
            results: Results {
                latest,
                fan_out,
                subscriber_queue,
                latest_image: Mutex::new(None),
                stale_after: s.stale_after,
            },
            meters: Meters {
                counts: Mutex::new(FrameCounts::default()),
                frame_rate: Mutex::new(FrameRate::new(FRAME_RATE_WINDOW)),
                analysis_ms: Mutex::new(TimingWindow::new(s.timing_window)),
                latency_ms: Mutex::new(TimingWindow::new(s.timing_window)),
                histograms: Histograms::default(),
            },
            source: SourceCell {
                state: Mutex::new((
                    SourceState::Starting,
                    state_name(&SourceState::Starting),
                    serde_json::Value::Null,
                )),
                reconnects: AtomicU64::new(0),
                name: (s.source_kind, s.source_description),
            },
            params: ParamsCell {
                current: RwLock::new(Arc::new(s.params)),
                changeable: s.allow_set_params,
            },
            liveness: Liveness {
                started: Instant::now(),
                worker_ms: AtomicU64::new(0),
                acquisition_ms: AtomicU64::new(0),
            },
            tracking: parts.tracking,
            sim: parts.sim,
            pairs: parts.pairs,
            population: Mutex::new(PopulationBook::default()),
        }
    }

    // ----- written by the pipeline -----

    /// Changes the counters atomically (one lock for all, so snapshots add up).
    /// A frame counted as received is also timed for the measured rate.
    pub fn count(&self, f: impl FnOnce(&mut FrameCounts)) {
        let received = {
            let mut counts = self.meters.counts.lock().unwrap();
            let before = counts.received;
            f(&mut counts);
            counts.received.saturating_sub(before)
        };
        if received > 0 {
            self.frames_received(received);
        }
    }

    /// Times `n` frames just received, for [`fps_measured`](Hub::fps_measured).
    fn frames_received(&self, n: u64) {
        let now = Instant::now();
        let mut rate = self.meters.frame_rate.lock().unwrap();
        for _ in 0..n {
            rate.record(now);
        }
    }

    /// Publishes a result: the latest slot, then every subscriber.
    pub fn publish(&self, p: Published, image: Option<Arc<GrayImage>>) {
        let m = &self.meters;
        m.analysis_ms.lock().unwrap().push(p.frame.analysis_ms);
        m.latency_ms.lock().unwrap().push(p.frame.latency_ms);
        m.histograms
            .observe(p.frame.analysis_ms, p.frame.latency_ms);
        if let Some(img) = image {
            *self.results.latest_image.lock().unwrap() = Some((p.seq, img));
        }
        self.population
            .lock()
            .unwrap()
            .observe(p.seq, p.frame.captured_unix_ms, &p.result);
        let p = Arc::new(p);
        self.results.latest.send_replace(Some(p.clone()));
        // No subscribers is not an error.
        let _ = self.results.fan_out.send(p);
    }

    /// Records what the source is doing.
    /// Called on every poll: the state's wire name is worked out only when
    /// the state changes.
    pub fn set_source_state(&self, state: SourceState, stats: serde_json::Value) {
        let mut source = self.source.state.lock().unwrap();
        if source.0 != state {
            if matches!(state, SourceState::Reconnecting(_))
                && !matches!(source.0, SourceState::Reconnecting(_))
            {
                self.source.reconnects.fetch_add(1, Ordering::Relaxed);
            }
            source.1 = state_name(&state);
            source.0 = state;
        }
        source.2 = stats;
    }

    /// The analysis worker is alive.
    pub fn worker_alive(&self) {
        self.liveness.beat(&self.liveness.worker_ms);
    }

    /// A pipeline thread ended on purpose (the source finished, or a stop):
    /// its silence is not a hang, so the watchdog stops asking for it.
    pub fn thread_done(&self, worker: bool) {
        let slot = if worker {
            &self.liveness.worker_ms
        } else {
            &self.liveness.acquisition_ms
        };
        slot.store(u64::MAX, Ordering::Relaxed);
    }

    /// The acquisition thread is alive.
    pub fn acquisition_alive(&self) {
        self.liveness.beat(&self.liveness.acquisition_ms);
    }

    // ----- read by the server -----

    /// The simulated grasps, if the source plays them.
    pub fn sim_grasp(&self) -> Option<&SimGrasp> {
        self.sim.as_ref().map(|c| &c.grasp)
    }

    /// The tracker, if the service tracks.
    pub fn tracking(&self) -> Option<&Arc<Tracking>> {
        self.tracking.as_ref()
    }

    /// The simulated put-downs, if the source plays them.
    pub fn sim_place(&self) -> Option<&SimPlace> {
        self.sim.as_ref().map(|c| &c.place)
    }

    /// The fibres seen clear since `since`, each once (see [`population`]).
    pub fn population(&self, since: Since) -> PopulationView {
        self.population.lock().unwrap().view(since)
    }

    /// The fibre pairs' room.
    pub fn pairs(&self) -> &Arc<Pairs> {
        &self.pairs
    }

    /// The simulated stage, if the source has one.
    pub fn sim_stage(&self) -> Option<&SimStage> {
        self.sim.as_ref().map(|c| &c.stage)
    }

    /// The latest result, if any frame was analysed yet.
    pub fn latest(&self) -> Option<Arc<Published>> {
        self.results.latest.borrow().clone()
    }

    /// The latest analysed frame's pixels and number.
    pub fn latest_image(&self) -> Option<(u64, Arc<GrayImage>)> {
        self.results.latest_image.lock().unwrap().clone()
    }

    /// Waits up to `timeout` for a result of a frame after `min_seq` (any
    /// result when `None`); `None` if none came.
    pub async fn wait_newer(
        &self,
        min_seq: Option<u64>,
        timeout: Duration,
    ) -> Option<Arc<Published>> {
        let newer = |v: &Option<Arc<Published>>| match (v, min_seq) {
            (Some(p), Some(min)) => p.seq > min,
            (Some(_), None) => true,
            (None, _) => false,
        };
        let mut rx = self.results.latest.subscribe();
        let found = match tokio::time::timeout(timeout, rx.wait_for(newer)).await {
            Ok(Ok(v)) => v.clone(),
            _ => None,
        };
        found
    }

    /// A receiver of every result published from now on.
    pub fn subscribe(&self) -> broadcast::Receiver<Arc<Published>> {
        self.results.fan_out.subscribe()
    }

    /// The counters, consistent with each other.
    pub fn counts(&self) -> FrameCounts {
        *self.meters.counts.lock().unwrap()
    }

    /// The source's state.
    pub fn source_state(&self) -> SourceState {
        self.source.state.lock().unwrap().0.clone()
    }

    /// How fresh `p` is at `now`: the one place freshness is decided.
    pub fn freshness(&self, p: &Published, now: SystemTime) -> Freshness {
        let (running, source_state) = {
            let source = self.source.state.lock().unwrap();
            (source.0 == SourceState::Running, source.1.clone())
        };
        let age_ms = p.age_ms(now);
        Freshness {
            age_ms,
            fresh: running && age_ms <= self.results.stale_after.as_secs_f64() * 1e3,
            source_state,
        }
    }

    /// Whether a result can be called fresh (see [`freshness`](Hub::freshness)).
    pub fn is_fresh(&self, p: &Published, now: SystemTime) -> bool {
        self.freshness(p, now).fresh
    }

    /// Frames per second the source delivered over the last
    /// [`FRAME_RATE_WINDOW`] (usable or not); `None` before two frames came.
    pub fn fps_measured(&self) -> Option<f64> {
        self.meters
            .frame_rate
            .lock()
            .unwrap()
            .per_second(Instant::now())
    }

    /// Analysis-time percentiles.
    pub fn analysis_percentiles(&self) -> Percentiles {
        self.meters.analysis_ms.lock().unwrap().percentiles()
    }

    /// Every analysis time and latency since the start, in buckets.
    pub fn histograms(&self) -> &Histograms {
        &self.meters.histograms
    }

    /// Times the source lost its frames and began to reconnect.
    pub fn reconnects(&self) -> u64 {
        self.source.reconnects.load(Ordering::Relaxed)
    }

    /// Capture → published percentiles.
    pub fn latency_percentiles(&self) -> Percentiles {
        self.meters.latency_ms.lock().unwrap().percentiles()
    }

    /// How long since the slower of the two pipeline threads last showed life.
    pub fn progress_age(&self) -> Duration {
        let l = &self.liveness;
        let now = l.started.elapsed().as_millis() as u64;
        let oldest = l
            .worker_ms
            .load(Ordering::Relaxed)
            .min(l.acquisition_ms.load(Ordering::Relaxed));
        Duration::from_millis(now.saturating_sub(oldest))
    }

    /// The source's kind as the configuration names it (`sim`, `replay`,
    /// `gige`): every result line carries it, so that a client can refuse
    /// simulated or replayed frames where it expects the camera.
    pub fn source_kind(&self) -> &str {
        &self.source.name.0
    }

    /// Time since the service started.
    pub fn uptime(&self) -> Duration {
        self.liveness.started.elapsed()
    }

    /// The state part of the `status` document (without `ok`, and without
    /// the server's own figures, which the server adds).
    pub fn service_status(&self) -> ServiceStatus {
        let now = SystemTime::now();
        let (state, _, stats) = self.source.state.lock().unwrap().clone();
        let latest = self.latest().map(|p| LatestSummary {
            seq: p.seq,
            age_ms: p.age_ms(now),
            fresh: self.is_fresh(&p, now),
            objects: p.result.objects.len(),
            graspable: p
                .result
                .objects
                .iter()
                .filter(|o| o.status == Status::Graspable)
                .count(),
        });
        ServiceStatus {
            version: env!("CARGO_PKG_VERSION").to_string(),
            uptime_s: self.uptime().as_secs_f64(),
            source: SourceStatus {
                state,
                kind: self.source.name.0.clone(),
                description: self.source.name.1.clone(),
                stats,
                reconnects: self.reconnects(),
            },
            frames: FramesStatus {
                counts: self.counts(),
                fps_measured: self.fps_measured(),
            },
            analysis_ms: self.analysis_percentiles(),
            latency_ms: self.latency_percentiles(),
            latest,
            set_params_allowed: self.params.changeable,
            attempts: self.tracking().map(|t| t.attempts_status()),
        }
    }

    /// [`service_status`](Hub::service_status) as JSON, for readers that
    /// pick fields.
    pub fn status(&self) -> serde_json::Value {
        serde_json::to_value(self.service_status()).unwrap_or_default()
    }

    /// The parameters the next frame will be analysed with.
    pub fn params(&self) -> Arc<AnalysisParams> {
        self.params.current.read().unwrap().clone()
    }

    /// Results queued per subscriber before it skips.
    pub fn subscriber_queue(&self) -> usize {
        self.results.subscriber_queue
    }

    /// Whether `set_params` is allowed.
    pub fn set_params_allowed(&self) -> bool {
        self.params.changeable
    }

    /// Applies a partial change (`{"threshold": 70}`) to the parameters in use,
    /// validated as a whole; the next frame uses them. Returns the new parameters.
    pub fn update_params(
        &self,
        change: &serde_json::Map<String, serde_json::Value>,
    ) -> Result<Arc<AnalysisParams>, ParamError> {
        let mut guard = self.params.current.write().unwrap();
        let new = Arc::new(guard.with_changes(change)?);
        *guard = new.clone();
        Ok(new)
    }
}

/// Hubs and results for the unit tests of the hub's readers and writers.
#[cfg(test)]
pub(crate) mod fixtures {
    use super::*;

    /// A hub with small queues and windows, no result yet.
    pub fn hub() -> Arc<Hub> {
        Arc::new(Hub::new(
            HubSettings {
                source_kind: "test".into(),
                source_description: "test".into(),
                params: AnalysisParams::default(),
                allow_set_params: false,
                subscriber_queue: 4,
                stale_after: Duration::from_secs(2),
                timing_window: 100,
            },
            HubParts::default(),
        ))
    }

    /// The analysis of a blank `w`x`h` frame as frame `seq`, captured in 1970.
    pub fn published(seq: u64, w: u32, h: u32) -> Published {
        let img = GrayImage::new(w, h);
        let result = crate::analysis::analyze(&img, &AnalysisParams::default());
        Published::new(
            result,
            FrameInfo {
                seq,
                captured_unix_ms: 1000.0,
                published_unix_ms: 1001.0,
                analysis_ms: 1.0,
                latency_ms: 1.0,
            },
        )
    }
}
