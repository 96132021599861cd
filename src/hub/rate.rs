//! The measured frame rate: frames received over the last few seconds, so
//! `status` shows what a source really delivers beside what it was
//! configured for (a camera starved of bandwidth, a simulation slower than
//! its schedule).

use std::collections::VecDeque;
use std::time::{Duration, Instant};

/// How far back the measured rate looks.
pub const FRAME_RATE_WINDOW: Duration = Duration::from_secs(5);

/// Arrival times of recent frames.
#[derive(Debug, Clone)]
pub struct FrameRate {
    /// Arrivals within the window, oldest first.
    arrivals: VecDeque<Instant>,
    /// The first arrival ever: before a whole window has passed, the rate is
    /// over the time since then.
    first: Option<Instant>,
    /// The window.
    window: Duration,
}

/// Most arrivals kept: at 1000 fps (the highest configurable rate) a window
/// of 5 s; beyond, the oldest are forgotten and the rate is over fewer.
const MAX_ARRIVALS: usize = 5000;

impl FrameRate {
    /// No frames yet, a window of `window`.
    pub fn new(window: Duration) -> Self {
        FrameRate {
            arrivals: VecDeque::new(),
            first: None,
            window: window.max(Duration::from_millis(1)),
        }
    }

    /// A frame arrived at `at`.
    pub fn record(&mut self, at: Instant) {
        self.first.get_or_insert(at);
        if self.arrivals.len() == MAX_ARRIVALS {
            self.arrivals.pop_front();
        }
        self.arrivals.push_back(at);
        self.forget(at);
    }

    fn forget(&mut self, now: Instant) {
        while let Some(&t) = self.arrivals.front() {
            if now.saturating_duration_since(t) > self.window {
                self.arrivals.pop_front();
            } else {
                break;
            }
        }
    }

    /// Frames per second at `now`: the frames of the last window over the
    /// window, which falls to 0 when frames stop. While the first window
    /// fills, the intervals between the frames so far; `None` before two
    /// frames came.
    ///
    /// ```
    /// use std::time::{Duration, Instant};
    /// use fibregrasp::hub::FrameRate;
    /// let mut r = FrameRate::new(Duration::from_secs(5));
    /// let t0 = Instant::now();
    /// for i in 0..100 {
    ///     r.record(t0 + Duration::from_millis(100 * i)); // 10 fps for 10 s
    /// }
    /// let now = t0 + Duration::from_millis(9_950);
    /// assert!((r.per_second(now).unwrap() - 10.0).abs() < 0.3);
    /// // Frames stopped: the rate falls to zero within a window.
    /// assert_eq!(r.per_second(now + Duration::from_secs(6)), Some(0.0));
    /// ```
    pub fn per_second(&self, now: Instant) -> Option<f64> {
        let first = self.first?;
        if now.saturating_duration_since(first) >= self.window {
            let from = now.checked_sub(self.window)?;
            let n = self
                .arrivals
                .iter()
                .filter(|&&t| t > from && t <= now)
                .count();
            return Some(n as f64 / self.window.as_secs_f64());
        }
        let (a, b) = (self.arrivals.front()?, self.arrivals.back()?);
        let span = b.saturating_duration_since(*a).as_secs_f64();
        (self.arrivals.len() >= 2 && span > 0.0).then(|| (self.arrivals.len() - 1) as f64 / span)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_rate_needs_two_frames_and_then_is_their_interval() {
        let mut r = FrameRate::new(FRAME_RATE_WINDOW);
        let t0 = Instant::now();
        assert_eq!(r.per_second(t0), None);
        r.record(t0);
        assert_eq!(r.per_second(t0), None);
        r.record(t0 + Duration::from_millis(250));
        let fps = r.per_second(t0 + Duration::from_millis(300)).unwrap();
        assert!((fps - 4.0).abs() < 1e-9, "{fps}");
    }

    #[test]
    fn status_reports_the_measured_rate_beside_the_counters() {
        let hub = crate::hub::fixtures::hub();
        assert!(hub.status()["frames"]["fps_measured"].is_null());
        for _ in 0..3 {
            hub.count(|c| {
                c.received += 1;
                c.skipped += 1;
            });
        }
        // Analysed frames are not received again.
        hub.count(|c| c.analysed += 0);
        let fps = hub.status()["frames"]["fps_measured"].as_f64();
        assert!(fps.is_some_and(|f| f > 0.0), "{fps:?}");
        assert_eq!(hub.meters.frame_rate.lock().unwrap().arrivals.len(), 3);
    }

    #[test]
    fn a_slower_source_measures_slower() {
        let mut r = FrameRate::new(FRAME_RATE_WINDOW);
        let t0 = Instant::now();
        // 9 fps for 5 s, then 3 fps for 10 s: the window sees only the 3.
        let mut t = t0;
        for _ in 0..45 {
            r.record(t);
            t += Duration::from_secs_f64(1.0 / 9.0);
        }
        for _ in 0..30 {
            r.record(t);
            t += Duration::from_secs_f64(1.0 / 3.0);
        }
        let fps = r.per_second(t).unwrap();
        assert!((fps - 3.0).abs() < 0.25, "{fps}");
        assert!(r.arrivals.len() <= 16, "old arrivals forgotten");
    }
}
