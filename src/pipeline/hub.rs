//! The hub: what the pipeline shares with its readers — the latest result,
//! the subscribers' fan-out, the counters, the source's state and the
//! parameters in use. The analysis worker writes; the server reads.

use std::sync::atomic::{AtomicU64, AtomicUsize, Ordering};
use std::sync::{Arc, Mutex, RwLock};
use std::time::{Duration, Instant, SystemTime, UNIX_EPOCH};

use image::GrayImage;
use serde::Serialize;
use tokio::sync::{broadcast, watch};

use super::counters::{FrameCounts, Percentiles, TimingWindow};
use crate::contract::{AnalysisResult, Status};
use crate::params::{AnalysisParams, ParamError};
use crate::source::SourceState;

/// Milliseconds since the Unix epoch (what `frame.captured_unix_ms` holds).
pub fn unix_ms(t: SystemTime) -> f64 {
    t.duration_since(UNIX_EPOCH)
        .map(|d| d.as_secs_f64() * 1e3)
        .unwrap_or(0.0)
}

/// Where a result came from, added to the contract document as `frame`.
#[derive(Debug, Clone, Serialize)]
pub struct FrameInfo {
    /// The source's frame number.
    pub seq: u64,
    /// When the frame was captured (ms since the Unix epoch).
    pub captured_unix_ms: f64,
    /// When its result was published (ms since the Unix epoch).
    pub published_unix_ms: f64,
    /// Wall time of the analysis (ms).
    pub analysis_ms: f64,
    /// Capture to published (ms): the frame's wait in the channel plus the analysis.
    pub latency_ms: f64,
}

/// One published result, serialised once and shared by every reader.
#[derive(Debug)]
pub struct Published {
    /// The source's frame number.
    pub seq: u64,
    /// When the frame was captured.
    pub captured: SystemTime,
    /// Where it came from.
    pub frame: FrameInfo,
    /// The analysis result (calibrated), for readers that want the structure.
    pub result: Arc<AnalysisResult>,
    /// The document's fields, without the enclosing braces: every response
    /// splices `ok`, `age_ms` and `fresh` around it without re-serialising.
    body: String,
    /// The same with only the graspable objects (`"graspable_only": true`).
    body_graspable: String,
}

#[derive(Serialize)]
struct Doc<'a> {
    #[serde(flatten)]
    result: &'a AnalysisResult,
    frame: &'a FrameInfo,
}

fn fields_of<T: Serialize>(v: &T) -> String {
    let mut s = serde_json::to_string(v).expect("results serialise");
    // An object: drop `{` and `}`.
    s.pop();
    s.remove(0);
    s
}

impl Published {
    /// Serialises a result for serving.
    pub fn new(result: AnalysisResult, frame: FrameInfo) -> Self {
        let body = fields_of(&Doc {
            result: &result,
            frame: &frame,
        });
        let body_graspable = if result.objects.iter().all(|o| o.status == Status::Graspable) {
            body.clone()
        } else {
            let mut only = result.clone();
            only.objects.retain(|o| o.status == Status::Graspable);
            fields_of(&Doc {
                result: &only,
                frame: &frame,
            })
        };
        Published {
            seq: frame.seq,
            captured: SystemTime::UNIX_EPOCH
                + Duration::from_secs_f64(frame.captured_unix_ms / 1e3),
            frame,
            result: Arc::new(result),
            body,
            body_graspable,
        }
    }

    /// Age of the frame (ms) at `now`.
    pub fn age_ms(&self, now: SystemTime) -> f64 {
        now.duration_since(self.captured)
            .map(|d| d.as_secs_f64() * 1e3)
            .unwrap_or(0.0)
    }
}

/// One response line for a result, in the pieces [`Hub::render_parts`] makes.
#[derive(Debug)]
pub struct RenderedLine<'a> {
    /// The document's fields, serialised once per frame and shared.
    body: &'a str,
    /// `age_ms`, `fresh`, `source_state`, the extra fields, `}` and the newline.
    tail: String,
}

impl RenderedLine<'_> {
    /// The line's opening, the same for every result.
    const HEAD: &'static str = "{\"ok\":true,";

    /// The pieces in order; together one line, newline included.
    pub fn parts(&self) -> [&str; 3] {
        [Self::HEAD, self.body, &self.tail]
    }

    /// The line's length in bytes, newline included.
    pub fn len(&self) -> usize {
        Self::HEAD.len() + self.body.len() + self.tail.len()
    }

    /// Never true: a line has at least its braces.
    pub fn is_empty(&self) -> bool {
        false
    }
}

/// Clients of the server, counted here so that `status` can report them.
#[derive(Debug, Default)]
pub struct ClientCounts {
    /// Connections open now.
    pub connected: AtomicUsize,
    /// Of those, subscribed.
    pub subscribers: AtomicUsize,
    /// Connections refused because `max_clients` were connected.
    pub refused: AtomicU64,
    /// Results subscribers missed because they read too slowly, all together.
    pub skipped: AtomicU64,
}

/// The state shared between the pipeline's threads and the server.
pub struct Hub {
    /// The latest result; a watch channel, so `latest` with `min_seq` can wait for a newer one.
    latest: watch::Sender<Option<Arc<Published>>>,
    /// Fan-out to subscribers. Each receiver has its own place in a bounded
    /// ring: one that falls behind loses the oldest results (and learns how
    /// many), and publishing never waits for anyone.
    results: broadcast::Sender<Arc<Published>>,
    /// The pixels of the latest analysed frame, for pictures of it.
    latest_image: Mutex<Option<(u64, Arc<GrayImage>)>>,
    /// Frame counters, changed together.
    counts: Mutex<FrameCounts>,
    /// Recent analysis times.
    analysis_ms: Mutex<TimingWindow>,
    /// Recent capture → published latencies.
    latency_ms: Mutex<TimingWindow>,
    /// What the source is doing, and its own counters.
    source: Mutex<(SourceState, serde_json::Value)>,
    /// The source's kind (`sim`, `replay`, `gige`) and description.
    source_name: (String, String),
    /// Parameters for the next frame; replaced whole by `set_params`.
    params: RwLock<Arc<AnalysisParams>>,
    /// Whether `set_params` is allowed.
    allow_set_params: bool,
    /// Results queued per subscriber.
    subscriber_queue: usize,
    /// A result older than this is not fresh.
    stale_after: Duration,
    /// When the service started.
    started: Instant,
    /// Last sign of life of the analysis worker (ms since `started`), for the watchdog.
    worker_alive_ms: AtomicU64,
    /// Last sign of life of the acquisition thread (ms since `started`).
    acquisition_alive_ms: AtomicU64,
    /// The server's clients.
    pub clients: ClientCounts,
    /// The tracker, when the service tracks fibres: the server announces
    /// stage moves to it and asks it for tracks.
    tracking: std::sync::OnceLock<Arc<super::tracking::Tracking>>,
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

impl Hub {
    /// A hub with no result yet.
    pub fn new(s: HubSettings) -> Self {
        let (latest, _) = watch::channel(None);
        let (results, _) = broadcast::channel(s.subscriber_queue.max(1));
        Hub {
            latest,
            results,
            latest_image: Mutex::new(None),
            counts: Mutex::new(FrameCounts::default()),
            analysis_ms: Mutex::new(TimingWindow::new(s.timing_window)),
            latency_ms: Mutex::new(TimingWindow::new(s.timing_window)),
            source: Mutex::new((SourceState::Starting, serde_json::Value::Null)),
            source_name: (s.source_kind, s.source_description),
            params: RwLock::new(Arc::new(s.params)),
            allow_set_params: s.allow_set_params,
            subscriber_queue: s.subscriber_queue.max(1),
            stale_after: s.stale_after,
            started: Instant::now(),
            worker_alive_ms: AtomicU64::new(0),
            acquisition_alive_ms: AtomicU64::new(0),
            clients: ClientCounts::default(),
            tracking: std::sync::OnceLock::new(),
        }
    }

    // ----- written by the pipeline -----

    /// Changes the counters atomically (one lock for all, so snapshots add up).
    pub fn count(&self, f: impl FnOnce(&mut FrameCounts)) {
        f(&mut self.counts.lock().unwrap());
    }

    /// Publishes a result: the latest slot, then every subscriber.
    pub fn publish(&self, p: Published, image: Option<Arc<GrayImage>>) {
        self.analysis_ms.lock().unwrap().push(p.frame.analysis_ms);
        self.latency_ms.lock().unwrap().push(p.frame.latency_ms);
        if let Some(img) = image {
            *self.latest_image.lock().unwrap() = Some((p.seq, img));
        }
        let p = Arc::new(p);
        self.latest.send_replace(Some(p.clone()));
        // No subscribers is not an error.
        let _ = self.results.send(p);
    }

    /// Records what the source is doing.
    pub fn set_source_state(&self, state: SourceState, stats: serde_json::Value) {
        *self.source.lock().unwrap() = (state, stats);
    }

    /// The analysis worker is alive.
    pub fn worker_alive(&self) {
        self.worker_alive_ms
            .store(self.started.elapsed().as_millis() as u64, Ordering::Relaxed);
    }

    /// A pipeline thread ended on purpose (the source finished, or a stop):
    /// its silence is not a hang, so the watchdog stops asking for it.
    pub fn thread_done(&self, worker: bool) {
        let slot = if worker {
            &self.worker_alive_ms
        } else {
            &self.acquisition_alive_ms
        };
        slot.store(u64::MAX, Ordering::Relaxed);
    }

    /// The acquisition thread is alive.
    pub fn acquisition_alive(&self) {
        self.acquisition_alive_ms
            .store(self.started.elapsed().as_millis() as u64, Ordering::Relaxed);
    }

    /// Attaches the tracker the worker runs (once; later calls are ignored).
    pub fn attach_tracking(&self, tracking: Arc<super::tracking::Tracking>) {
        let _ = self.tracking.set(tracking);
    }

    // ----- read by the server -----

    /// The tracker, if one is attached.
    pub fn tracking(&self) -> Option<&Arc<super::tracking::Tracking>> {
        self.tracking.get()
    }

    /// The latest result, if any frame was analysed yet.
    pub fn latest(&self) -> Option<Arc<Published>> {
        self.latest.borrow().clone()
    }

    /// The latest analysed frame's pixels and number.
    pub fn latest_image(&self) -> Option<(u64, Arc<GrayImage>)> {
        self.latest_image.lock().unwrap().clone()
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
        let mut rx = self.latest.subscribe();
        let found = match tokio::time::timeout(timeout, rx.wait_for(newer)).await {
            Ok(Ok(v)) => v.clone(),
            _ => None,
        };
        found
    }

    /// A receiver of every result published from now on.
    pub fn subscribe(&self) -> broadcast::Receiver<Arc<Published>> {
        self.results.subscribe()
    }

    /// The counters, consistent with each other.
    pub fn counts(&self) -> FrameCounts {
        *self.counts.lock().unwrap()
    }

    /// The source's state.
    pub fn source_state(&self) -> SourceState {
        self.source.lock().unwrap().0.clone()
    }

    /// Whether a result can be called fresh: the source is running and the
    /// frame is younger than `stale_after`.
    pub fn is_fresh(&self, p: &Published, now: SystemTime) -> bool {
        self.source_state() == SourceState::Running
            && p.age_ms(now) <= self.stale_after.as_secs_f64() * 1e3
    }

    /// A response line for `p`: `{"ok":true, <result>, "frame":..., "age_ms":..,
    /// "fresh":.., "source_state":.. <extra>}`, without the newline. `extra` is
    /// spliced in as further fields (e.g. `"skipped":3`), without a leading comma.
    pub fn render(&self, p: &Published, graspable_only: bool, extra: &str) -> String {
        let r = self.render_parts(p, graspable_only, extra);
        let mut line = String::with_capacity(r.len());
        for part in r.parts() {
            line.push_str(part);
        }
        line.pop(); // the newline
        line
    }

    /// The response line for `p` as [`render`](Hub::render) makes it, newline
    /// included, in pieces that borrow the result serialised once per frame:
    /// only the few bytes that change per request (`age_ms`, `fresh`, ...) are
    /// formatted, and the server writes the pieces with one vectored write
    /// instead of copying a 70 kB document for every `latest`.
    pub fn render_parts<'a>(
        &self,
        p: &'a Published,
        graspable_only: bool,
        extra: &str,
    ) -> RenderedLine<'a> {
        use std::fmt::Write as _;
        let now = SystemTime::now();
        let body = if graspable_only {
            &p.body_graspable
        } else {
            &p.body
        };
        let state = self.source_state();
        let age_ms = p.age_ms(now);
        let fresh = state == SourceState::Running && age_ms <= self.stale_after.as_secs_f64() * 1e3;
        let state_name = match state {
            SourceState::Starting => "starting",
            SourceState::Running => "running",
            SourceState::Reconnecting(_) => "reconnecting",
            SourceState::Stopped => "stopped",
            SourceState::Error(_) => "error",
        };
        let mut tail = String::with_capacity(72 + extra.len());
        let _ = write!(
            tail,
            ",\"age_ms\":{age_ms:.1},\"fresh\":{fresh},\"source_state\":\"{state_name}\""
        );
        if !extra.is_empty() {
            tail.push(',');
            tail.push_str(extra);
        }
        tail.push_str("}\n");
        RenderedLine { body, tail }
    }

    /// Analysis-time percentiles.
    pub fn analysis_percentiles(&self) -> Percentiles {
        self.analysis_ms.lock().unwrap().percentiles()
    }

    /// Capture → published percentiles.
    pub fn latency_percentiles(&self) -> Percentiles {
        self.latency_ms.lock().unwrap().percentiles()
    }

    /// How long since the slower of the two pipeline threads last showed life.
    pub fn progress_age(&self) -> Duration {
        let now = self.started.elapsed().as_millis() as u64;
        let oldest = self
            .worker_alive_ms
            .load(Ordering::Relaxed)
            .min(self.acquisition_alive_ms.load(Ordering::Relaxed));
        Duration::from_millis(now.saturating_sub(oldest))
    }

    /// Time since the service started.
    pub fn uptime(&self) -> Duration {
        self.started.elapsed()
    }

    /// The `status` document (without `ok`).
    pub fn status(&self) -> serde_json::Value {
        let now = SystemTime::now();
        let (state, stats) = self.source.lock().unwrap().clone();
        let mut source = serde_json::to_value(&state).unwrap_or_default();
        source["kind"] = self.source_name.0.clone().into();
        source["description"] = self.source_name.1.clone().into();
        source["stats"] = stats;
        let latest = self.latest().map(|p| {
            serde_json::json!({
                "seq": p.seq,
                "age_ms": p.age_ms(now),
                "fresh": self.is_fresh(&p, now),
                "objects": p.result.objects.len(),
                "graspable": p.result.objects.iter().filter(|o| o.status == Status::Graspable).count(),
            })
        });
        serde_json::json!({
            "version": env!("CARGO_PKG_VERSION"),
            "uptime_s": self.uptime().as_secs_f64(),
            "source": source,
            "frames": self.counts(),
            "analysis_ms": self.analysis_percentiles(),
            "latency_ms": self.latency_percentiles(),
            "latest": latest,
            "clients": {
                "connected": self.clients.connected.load(Ordering::Relaxed),
                "subscribers": self.clients.subscribers.load(Ordering::Relaxed),
                "refused": self.clients.refused.load(Ordering::Relaxed),
                "subscriber_skipped": self.clients.skipped.load(Ordering::Relaxed),
            },
            "set_params_allowed": self.allow_set_params,
        })
    }

    /// The parameters the next frame will be analysed with.
    pub fn params(&self) -> Arc<AnalysisParams> {
        self.params.read().unwrap().clone()
    }

    /// Results queued per subscriber before it skips.
    pub fn subscriber_queue(&self) -> usize {
        self.subscriber_queue
    }

    /// Whether `set_params` is allowed.
    pub fn set_params_allowed(&self) -> bool {
        self.allow_set_params
    }

    /// Applies a partial change (`{"threshold": 70}`) to the parameters in use,
    /// validated as a whole; the next frame uses them. Returns the new parameters.
    pub fn update_params(
        &self,
        change: &serde_json::Map<String, serde_json::Value>,
    ) -> Result<Arc<AnalysisParams>, ParamError> {
        let mut guard = self.params.write().unwrap();
        let mut doc = serde_json::to_value(&**guard).expect("parameters serialise");
        for (k, v) in change {
            doc[k] = v.clone();
        }
        let new: AnalysisParams = serde_json::from_value(doc).map_err(|e| {
            let msg = e.to_string();
            let key = msg
                .split('`')
                .nth(1)
                .map(str::to_string)
                .or_else(|| change.keys().next().cloned())
                .unwrap_or_default();
            ParamError::new(key, msg)
        })?;
        new.validate()?;
        let new = Arc::new(new);
        *guard = new.clone();
        Ok(new)
    }
}
