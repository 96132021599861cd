//! The acquisition thread, the bounded frame channel and the analysis
//! worker, publishing into the [`Hub`].
//!
//! ```text
//! FrameSource ──(acquisition thread)──► bounded channel ──(analysis worker)──► Hub ──► server
//!                 try_send; when full,    capacity 2           analyze,           latest slot,
//!                 drop the OLDEST frame                        calibrate, track   subscribers
//! ```
//!
//! Both threads are plain OS threads: the analysis never runs on the tokio
//! runtime, and a slow reader of the hub never slows either thread.

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use image::GrayImage;

use crate::analysis::params::AnalysisParams;
use crate::analysis::Analyzer;
use crate::calibration::Calibration;
use crate::contract::AnalysisResult;
use crate::hub::Hub;
use crate::source::FrameSource;

mod acquisition;
mod stage;
pub mod tracking;
mod worker;

pub use stage::ResultStage;
pub use tracking::TrackingStage;

/// A stand-in for the analysis the worker runs (tests that inject faults or
/// slowness).
pub type AnalyzeFn = fn(&GrayImage, &AnalysisParams) -> AnalysisResult;

/// How the pipeline is set up.
pub struct PipelineSettings {
    /// Frames the channel holds before the oldest is dropped.
    pub channel_capacity: usize,
    /// Pixel → stage calibration applied to every result.
    pub calibration: Calibration,
    /// A stand-in for the analysis; `None`: the analysis itself, its blobs
    /// inspected on `analysis_threads` threads.
    pub analyze: Option<AnalyzeFn>,
    /// Threads the analysis of one frame may use (`[pipeline]
    /// analysis_threads`): 1 analyses on the worker's own thread.
    pub analysis_threads: usize,
    /// Steps after the analysis, in order.
    pub stages: Vec<Box<dyn ResultStage>>,
}

impl Default for PipelineSettings {
    fn default() -> Self {
        PipelineSettings {
            channel_capacity: 2,
            calibration: Calibration::default(),
            analyze: None,
            analysis_threads: 1,
            stages: Vec::new(),
        }
    }
}

/// The running pipeline. Dropping it asks both threads to stop.
pub struct Pipeline {
    /// Shared with the server.
    hub: Arc<Hub>,
    /// Set to stop both threads.
    stop: Arc<AtomicBool>,
    /// The acquisition thread, until joined.
    acquisition: Option<JoinHandle<()>>,
    /// The analysis worker, until joined.
    worker: Option<JoinHandle<()>>,
    /// Set by each thread when it returns (acquisition, worker): a thread
    /// that is finished without it panicked.
    returned: [Arc<AtomicBool>; 2],
}

impl Pipeline {
    /// Starts the acquisition thread and the analysis worker.
    pub fn start(
        source: Box<dyn FrameSource>,
        hub: Arc<Hub>,
        settings: PipelineSettings,
    ) -> std::io::Result<Pipeline> {
        let (tx, rx) = crossbeam_channel::bounded(settings.channel_capacity.max(1));
        let stop = Arc::new(AtomicBool::new(false));
        let returned = [(); 2].map(|()| Arc::new(AtomicBool::new(false)));
        let worker = {
            let (hub, stop) = (hub.clone(), stop.clone());
            let returned = returned[1].clone();
            let rx = rx.clone();
            let PipelineSettings {
                calibration,
                analyze,
                analysis_threads,
                stages,
                ..
            } = settings;
            let analyze: worker::Analysis = match analyze {
                Some(f) => Box::new(move |image: &GrayImage, params: &AnalysisParams| {
                    (f(image, params), None)
                }),
                None => {
                    let analyzer = Analyzer::new(analysis_threads)?;
                    Box::new(move |image: &GrayImage, params: &AnalysisParams| {
                        let a = analyzer.analyze_with_foreground(image, params);
                        (a.result, Some(a.foreground))
                    })
                }
            };
            std::thread::Builder::new()
                .name("analysis".into())
                .spawn(move || {
                    worker::run(rx, hub, analyze, calibration, stages, stop);
                    returned.store(true, Ordering::Release);
                })?
        };
        let acquisition = {
            let (hub, stop) = (hub.clone(), stop.clone());
            let returned = returned[0].clone();
            std::thread::Builder::new()
                .name("acquisition".into())
                .spawn(move || {
                    acquisition::run(source, tx, rx, hub, stop);
                    returned.store(true, Ordering::Release);
                })?
        };
        Ok(Pipeline {
            hub,
            stop,
            acquisition: Some(acquisition),
            worker: Some(worker),
            returned,
        })
    }

    /// The hub the pipeline publishes into.
    pub fn hub(&self) -> &Arc<Hub> {
        &self.hub
    }

    /// Asks both threads to stop: acquisition stops polling, the worker finishes
    /// the frame in hand and drops the queued ones.
    pub fn request_stop(&self) {
        self.stop.store(true, Ordering::Release);
    }

    /// Whether both threads have ended (e.g. a replay that ran once, once drained).
    pub fn is_finished(&self) -> bool {
        self.acquisition.as_ref().is_none_or(|h| h.is_finished())
            && self.worker.as_ref().is_none_or(|h| h.is_finished())
    }

    /// Which thread ended without returning (it panicked), if one did: the
    /// pipeline cannot go on without it. Threads that returned (a stop, a
    /// source that finished) are not such an end.
    pub fn unexpected_end(&self) -> Option<String> {
        let names = ["the acquisition thread", "the analysis worker"];
        let handles = [&self.acquisition, &self.worker];
        (0..2).find_map(|i| {
            let ended = handles[i].as_ref().is_some_and(|h| h.is_finished());
            (ended && !self.returned[i].load(Ordering::Acquire))
                .then(|| format!("{} ended unexpectedly (it panicked)", names[i]))
        })
    }

    /// Stops and waits up to `timeout` for both threads; `false` if one is
    /// still busy then (it is left to end with the process).
    pub fn stop(mut self, timeout: Duration) -> bool {
        self.request_stop();
        let deadline = Instant::now() + timeout;
        while !self.is_finished() {
            if Instant::now() >= deadline {
                return false;
            }
            std::thread::sleep(Duration::from_millis(5));
        }
        for h in [self.acquisition.take(), self.worker.take()]
            .into_iter()
            .flatten()
        {
            if h.join().is_err() {
                tracing::error!("a pipeline thread panicked");
            }
        }
        true
    }
}

impl Drop for Pipeline {
    fn drop(&mut self) {
        self.request_stop();
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::hub::fixtures::hub;
    use crate::source::{Frame, Next, SourceState};
    use std::time::SystemTime;

    /// Frames as fast as asked, numbered, with the number in the first pixel.
    struct Counting {
        next: u64,
        limit: u64,
    }

    impl FrameSource for Counting {
        fn describe(&self) -> String {
            "counting".into()
        }
        fn next(&mut self) -> Next {
            if self.next == self.limit {
                return Next::Finished;
            }
            let seq = self.next;
            self.next += 1;
            if seq % 10 == 9 {
                return Next::Skipped(crate::source::SourceError::BadFrame("every tenth".into()));
            }
            let mut image = GrayImage::new(4, 4);
            image.put_pixel(0, 0, image::Luma([(seq % 256) as u8]));
            Next::Frame(Frame {
                seq,
                captured: SystemTime::now(),
                image,
            })
        }
        fn state(&self) -> SourceState {
            SourceState::Running
        }
    }

    fn slow(img: &GrayImage, p: &AnalysisParams) -> AnalysisResult {
        std::thread::sleep(Duration::from_millis(2));
        crate::analysis::analyze(img, p)
    }

    fn panics_on_seven(img: &GrayImage, p: &AnalysisParams) -> AnalysisResult {
        if img.get_pixel(0, 0)[0] == 7 {
            panic!("frame seven");
        }
        crate::analysis::analyze(img, p)
    }

    fn wait_finished(p: &Pipeline) {
        let deadline = Instant::now() + Duration::from_secs(10);
        while !p.is_finished() {
            assert!(Instant::now() < deadline, "pipeline did not finish");
            std::thread::sleep(Duration::from_millis(5));
        }
    }

    #[test]
    fn a_slow_analysis_drops_the_oldest_frames_and_the_counters_add_up() {
        let hub = hub();
        let p = Pipeline::start(
            Box::new(Counting {
                next: 0,
                limit: 500,
            }),
            hub.clone(),
            PipelineSettings {
                analyze: Some(slow),
                ..Default::default()
            },
        )
        .unwrap();
        wait_finished(&p);
        let c = hub.counts();
        assert!(c.add_up(), "{c:?}");
        assert_eq!(c.received, 500);
        assert_eq!(c.skipped, 50);
        assert_eq!(c.in_flight, 0);
        assert!(
            c.dropped > 0,
            "the source is faster than the analysis: {c:?}"
        );
        assert!(c.analysed > 0);
        // The newest frame wins: the last frame delivered (seq 498) is analysed.
        assert_eq!(hub.latest().unwrap().seq, 498);
        assert!(p.stop(Duration::from_secs(1)));
    }

    fn hangs(img: &GrayImage, p: &AnalysisParams) -> AnalysisResult {
        std::thread::sleep(Duration::from_millis(1500));
        crate::analysis::analyze(img, p)
    }

    #[test]
    fn the_watchdog_sees_a_hung_analysis_but_not_a_finished_source() {
        let hub = hub();
        let p = Pipeline::start(
            Box::new(Counting { next: 0, limit: 1 }),
            hub.clone(),
            PipelineSettings {
                analyze: Some(hangs),
                ..Default::default()
            },
        )
        .unwrap();
        std::thread::sleep(Duration::from_millis(1000));
        // The worker is stuck in the analysis: no sign of life for most of a second.
        assert!(
            hub.progress_age() > Duration::from_millis(600),
            "{:?}",
            hub.progress_age()
        );
        wait_finished(&p);
        // Both threads ended on purpose: nothing is hung.
        std::thread::sleep(Duration::from_millis(300));
        assert_eq!(hub.progress_age(), Duration::ZERO);
    }

    /// A source whose poll panics, as a bug in a camera driver would.
    struct Panicking;

    impl FrameSource for Panicking {
        fn describe(&self) -> String {
            "panicking".into()
        }
        fn next(&mut self) -> Next {
            panic!("the source broke");
        }
        fn state(&self) -> SourceState {
            SourceState::Running
        }
    }

    #[test]
    fn a_thread_that_panicked_is_an_unexpected_end_and_a_finished_source_is_not() {
        let p = Pipeline::start(Box::new(Panicking), hub(), PipelineSettings::default()).unwrap();
        // The worker returns once the acquisition's channel closes; the
        // acquisition thread itself never returned.
        wait_finished(&p);
        let why = p.unexpected_end().expect("an unexpected end");
        assert!(why.contains("acquisition thread"), "{why}");

        let p = Pipeline::start(
            Box::new(Counting { next: 0, limit: 3 }),
            hub(),
            PipelineSettings::default(),
        )
        .unwrap();
        wait_finished(&p);
        assert_eq!(p.unexpected_end(), None);
        assert!(p.stop(Duration::from_secs(1)));
    }

    #[test]
    fn a_panicking_frame_is_counted_and_the_worker_goes_on() {
        let hub = hub();
        let p = Pipeline::start(
            Box::new(Counting { next: 0, limit: 20 }),
            hub.clone(),
            PipelineSettings {
                analyze: Some(panics_on_seven),
                channel_capacity: 64,
                ..Default::default()
            },
        )
        .unwrap();
        wait_finished(&p);
        let c = hub.counts();
        assert!(c.add_up(), "{c:?}");
        assert_eq!((c.failed, c.skipped, c.dropped), (1, 2, 0), "{c:?}");
        assert_eq!(c.analysed, 17);
        assert_eq!(hub.latest().unwrap().seq, 18);
    }
}
