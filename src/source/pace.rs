//! Frame pacing for the sources that make their own frames (replay, sim):
//! frames are due on a schedule, so the time spent making a frame does not
//! slow the rate.

use std::time::{Duration, Instant};

use crate::validate::{within, ParamError, Range};

/// Checks an `fps` key, the frame rate of a source that makes its own
/// frames: within (0, 1000] frames per second.
///
/// ```
/// use fibregrasp::source::check_fps;
/// assert!(check_fps(9.0).is_ok());
/// let e = check_fps(0.0).unwrap_err();
/// assert_eq!(e.key, "fps");
/// assert_eq!(e.message, "must be within (0, 1000] frames per second, got 0");
/// ```
pub fn check_fps(fps: f64) -> Result<(), ParamError> {
    within("fps", fps, FPS, " frames per second")
}

/// The frame rates a replay or the simulated camera may run at (`fps` of
/// `[source.replay]` and `[source.sim]`, and `serve --fps`).
pub const FPS: Range = Range::AboveUpTo(0.0, 1000.0);

/// When each frame is due.
#[derive(Debug, Clone)]
pub(crate) struct Pacer {
    /// Time between two frames.
    interval: Duration,
    /// When the next frame is due.
    due: Instant,
}

/// The longest a source sleeps in one poll: `FrameSource::next` must return
/// within about a second.
const MAX_SLEEP: Duration = Duration::from_secs(1);

impl Pacer {
    /// A schedule of one frame per `interval`, the first due at once.
    pub(crate) fn new(interval: Duration) -> Self {
        Pacer {
            interval,
            due: Instant::now(),
        }
    }

    /// Time between two frames.
    pub(crate) fn interval(&self) -> Duration {
        self.interval
    }

    /// Sleeps until the next frame is due and schedules the one after; returns
    /// `false` instead when it is more than a second away (after sleeping a
    /// second), so that the caller reports `Waiting` and stays responsive.
    /// Falling more than a frame behind (a slow disk, a busy machine) restarts
    /// the schedule rather than bursting frames to catch up.
    pub(crate) fn wait(&mut self) -> bool {
        let now = Instant::now();
        if self.due > now {
            let wait = self.due - now;
            if wait > MAX_SLEEP {
                std::thread::sleep(MAX_SLEEP);
                return false;
            }
            std::thread::sleep(wait);
        }
        let now = Instant::now();
        self.due = if now > self.due + self.interval {
            now + self.interval
        } else {
            self.due + self.interval
        };
        true
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn frames_are_due_one_interval_apart() {
        let mut p = Pacer::new(Duration::from_millis(20));
        let start = Instant::now();
        for _ in 0..6 {
            assert!(p.wait());
        }
        // Five intervals at least: the first frame is due at once.
        assert!(start.elapsed() >= Duration::from_millis(100));
    }

    #[test]
    fn a_long_interval_returns_within_about_a_second() {
        let mut p = Pacer::new(Duration::from_secs(5));
        assert!(p.wait(), "the first frame is due at once");
        let start = Instant::now();
        assert!(!p.wait(), "the second is 5 s away");
        assert!(start.elapsed() >= MAX_SLEEP);
    }

    #[test]
    fn falling_behind_restarts_the_schedule_instead_of_bursting() {
        let mut p = Pacer::new(Duration::from_millis(10));
        assert!(p.wait());
        std::thread::sleep(Duration::from_millis(50));
        // Late: due at once, but the next is a whole interval later, not in
        // the past (which would let four frames through without waiting).
        assert!(p.wait());
        assert!(p.due > Instant::now());
    }
}
