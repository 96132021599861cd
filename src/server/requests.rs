//! Requests counted by command and by the code of their answer, for
//! `/metrics`: how the bench uses the service and what it is refused.
//!
//! A request is counted once, when its first answer line goes out (a
//! subscription when it is acknowledged, not when it ends). Lines that are
//! no request of a known shape (not JSON, too long, no `cmd`, a wrong
//! token) count under [`NOT_A_COMMAND`].

use std::collections::BTreeMap;
use std::sync::Mutex;

use crate::protocol::error::ErrorCode;

/// The `cmd` label of a line that was no request of a known command.
pub const NOT_A_COMMAND: &str = "invalid";

/// The `code` label of a request answered well.
pub const OK: &str = "ok";

/// Requests by command and answer code.
#[derive(Debug, Default)]
pub struct RequestCounts {
    /// (command, `ok` or the error code) → requests.
    by: Mutex<BTreeMap<(&'static str, &'static str), u64>>,
}

impl RequestCounts {
    /// Counts one request of `cmd`, answered well (`None`) or with `error`.
    pub fn record(&self, cmd: &'static str, error: Option<ErrorCode>) {
        let code = error.map_or(OK, ErrorCode::as_str);
        *self.by.lock().unwrap().entry((cmd, code)).or_default() += 1;
    }

    /// Every (command, code, requests) counted so far, in order.
    pub fn snapshot(&self) -> Vec<(&'static str, &'static str, u64)> {
        let by = self.by.lock().unwrap();
        by.iter().map(|(&(c, k), &n)| (c, k, n)).collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn requests_count_by_command_and_code() {
        let r = RequestCounts::default();
        r.record("latest", None);
        r.record("latest", Some(ErrorCode::NoResult));
        r.record("latest", None);
        r.record(NOT_A_COMMAND, Some(ErrorCode::BadJson));
        assert_eq!(
            r.snapshot(),
            vec![
                ("invalid", "bad_json", 1),
                ("latest", "no_result", 1),
                ("latest", "ok", 2)
            ]
        );
    }
}
