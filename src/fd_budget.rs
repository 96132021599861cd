//! The descriptor budget: how many connections the service may hold at once
//! so that it never runs out of file descriptors.
//!
//! Every client of the TCP server and every connection to the web page
//! holds one descriptor. When the process' limit (`RLIMIT_NOFILE`) is
//! reached, nothing can be opened any more: the replay cannot read its next
//! file, the camera cannot reconnect, the server cannot accept the client
//! that would have been told "too many clients". So at start-up `serve`
//! raises its soft limit to the hard one ([`raise_limit`]), and the
//! connection limits are sized to fit under it with a [`RESERVE`] left for
//! everything else ([`plan`]).

/// Descriptors kept out of the connection limits, for what the service
/// opens besides connections: the standard streams and the log (3), the two
/// listening sockets, the runtime's epoll and wake-up descriptors (a few per
/// thread), the systemd notification socket, the replay's file being read
/// and its directory, the camera's control and stream sockets and the
/// netlink socket Aravis lists interfaces with, and the connections that
/// are accepted only to be told the server is full. 64 leaves room for all
/// of them with a margin.
pub const RESERVE: u64 = 64;

/// The highest soft limit asked for when the hard limit is unlimited (some
/// systems allow that; Linux caps it at `fs.nr_open` anyway).
const HIGHEST: u64 = 1 << 20;

/// The descriptor limit and how the connections share it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Budget {
    /// The process' soft `RLIMIT_NOFILE` the plan was made for.
    pub limit: u64,
    /// Descriptors kept for everything but connections ([`RESERVE`]).
    pub reserve: u64,
    /// TCP clients served at once (`server.max_clients`, lowered if need be).
    pub tcp: usize,
    /// Web page connections at once (lowered if need be).
    pub web: usize,
}

/// Shares `limit` descriptors, less `reserve`, between the TCP server and
/// the web page: what is wanted when it fits, else each lowered in
/// proportion to what it wanted (at least one each when wanted at all), so
/// neither can take the descriptors the other (or the camera, or the
/// replay) needs. Returns `(tcp, web)`; `wanted_web` is 0 when the page is
/// off.
///
/// ```
/// use fibregrasp::fd_budget::plan;
/// assert_eq!(plan(65_536, 256, 64, 64), (256, 64)); // fits
/// assert_eq!(plan(1024, 1000, 1000, 64), (480, 480)); // shared
/// ```
pub fn plan(limit: u64, wanted_tcp: usize, wanted_web: usize, reserve: u64) -> (usize, usize) {
    let available = limit.saturating_sub(reserve);
    let wanted = wanted_tcp as u64 + wanted_web as u64;
    if wanted <= available {
        return (wanted_tcp, wanted_web);
    }
    let share = |want: usize| -> usize {
        let part = (available as u128 * want as u128 / wanted as u128) as usize;
        if want > 0 {
            part.max(1)
        } else {
            0
        }
    };
    (share(wanted_tcp), share(wanted_web))
}

impl Budget {
    /// The plan for `limit` (see [`plan`]) with the standard [`RESERVE`].
    pub fn new(limit: u64, wanted_tcp: usize, wanted_web: usize) -> Budget {
        let (tcp, web) = plan(limit, wanted_tcp, wanted_web, RESERVE);
        Budget {
            limit,
            reserve: RESERVE,
            tcp,
            web,
        }
    }
}

/// A limit as `u64`: `rlim_t` is 64 bits on Linux but not everywhere.
#[allow(clippy::unnecessary_cast)]
fn wide(v: libc::rlim_t) -> u64 {
    v as u64
}

/// Raises the soft `RLIMIT_NOFILE` to the hard limit and returns the soft
/// limit in force afterwards (unchanged if it could not be raised).
pub fn raise_limit() -> std::io::Result<u64> {
    let mut lim = libc::rlimit {
        rlim_cur: 0,
        rlim_max: 0,
    };
    // SAFETY: `lim` is a valid, writable rlimit.
    if unsafe { libc::getrlimit(libc::RLIMIT_NOFILE, &mut lim) } != 0 {
        return Err(std::io::Error::last_os_error());
    }
    let hard = if lim.rlim_max == libc::RLIM_INFINITY {
        HIGHEST
    } else {
        wide(lim.rlim_max)
    };
    if wide(lim.rlim_cur) < hard {
        let raised = libc::rlimit {
            rlim_cur: hard as libc::rlim_t,
            rlim_max: lim.rlim_max,
        };
        // SAFETY: `raised` is a valid rlimit; raising the soft limit up to the
        // hard one needs no privilege.
        if unsafe { libc::setrlimit(libc::RLIMIT_NOFILE, &raised) } != 0 {
            let e = std::io::Error::last_os_error();
            tracing::warn!(error = %e, soft = wide(lim.rlim_cur), hard,
                "cannot raise the descriptor limit to the hard limit");
            return Ok(wide(lim.rlim_cur));
        }
        return Ok(hard);
    }
    Ok(wide(lim.rlim_cur))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn what_fits_is_kept() {
        assert_eq!(plan(1024, 256, 0, 64), (256, 0));
        assert_eq!(plan(1024, 256, 704, 64), (256, 704));
        assert_eq!(plan(65_536, 100_000 - 34_528, 0, 64), (65_472, 0));
    }

    #[test]
    fn too_much_is_shared_in_proportion_and_never_exceeds_the_limit() {
        // systemd's default soft limit, both wanting more than it holds.
        let (tcp, web) = plan(1024, 1500, 500, 64);
        assert_eq!((tcp, web), (720, 240));
        assert!(tcp as u64 + web as u64 + 64 <= 1024);
        // Only the server.
        assert_eq!(plan(200, 256, 0, 64), (136, 0));
        for limit in [70, 100, 1024, 4096, 65_536] {
            for (t, w) in [(1, 1), (256, 16), (100_000, 1000), (3, 100_000)] {
                let (tcp, web) = plan(limit, t, w, 64);
                assert!(tcp >= 1 && web >= 1, "{limit} {t} {w}");
                assert!(tcp <= t && web <= w, "{limit} {t} {w}");
                if limit > 64 + 2 {
                    assert!(tcp as u64 + web as u64 <= limit - 64, "{limit} {t} {w}");
                }
            }
        }
    }

    #[test]
    fn a_limit_below_the_reserve_still_serves_one_of_each() {
        assert_eq!(plan(10, 256, 16, 64), (1, 1));
        assert_eq!(plan(0, 256, 0, 64), (1, 0));
    }

    #[test]
    fn the_budget_uses_the_standard_reserve() {
        let b = Budget::new(1024, 2000, 0);
        assert_eq!((b.limit, b.reserve, b.tcp, b.web), (1024, RESERVE, 960, 0));
    }

    #[test]
    fn the_raised_limit_is_the_hard_limit() {
        // Raising the soft limit of the test process is harmless.
        let raised = raise_limit().unwrap();
        let mut lim = libc::rlimit {
            rlim_cur: 0,
            rlim_max: 0,
        };
        assert_eq!(unsafe { libc::getrlimit(libc::RLIMIT_NOFILE, &mut lim) }, 0);
        assert_eq!(raised, wide(lim.rlim_cur));
    }
}
