//! A source's watchdog (`watchdog_ms`, the same key with the same meaning in
//! `[source.replay]` and `[source.gige]`): no good frame for that long, and
//! the source says so in `status` (a replay is `stalled`, the camera is
//! reconnected). Checked and read here, once for both.

use std::time::Duration;

use crate::validate::{check, ParamError, Range};

/// `watchdog_ms`: 0 is off, else at least 0.2 s and at most 10 minutes.
pub const WATCHDOG_MS: Range = Range::ZeroOrWithin(200.0, 600_000.0);

/// Checks a `watchdog_ms` key: 0 (off) or within 200..=600000 ms.
///
/// ```
/// use fibregrasp::source::watchdog::check_watchdog_ms;
/// assert!(check_watchdog_ms(0).is_ok() && check_watchdog_ms(3000).is_ok());
/// let e = check_watchdog_ms(50).unwrap_err();
/// assert_eq!(e.key, "watchdog_ms");
/// assert_eq!(e.message, "50 is outside 200..=600000 ms (or 0 for off)");
/// ```
pub fn check_watchdog_ms(watchdog_ms: u32) -> Result<(), ParamError> {
    check(
        WATCHDOG_MS.contains(watchdog_ms.into()),
        "watchdog_ms",
        || {
            format!(
                "{watchdog_ms} is outside {} ms (or 0 for off)",
                WATCHDOG_MS.span()
            )
        },
    )
}

/// The watchdog a `watchdog_ms` key sets, `None` when it is 0 (off).
///
/// ```
/// use std::time::Duration;
/// use fibregrasp::source::watchdog::watchdog;
/// assert_eq!(watchdog(0), None);
/// assert_eq!(watchdog(3000), Some(Duration::from_secs(3)));
/// ```
pub fn watchdog(watchdog_ms: u32) -> Option<Duration> {
    (watchdog_ms > 0).then(|| Duration::from_millis(u64::from(watchdog_ms)))
}
