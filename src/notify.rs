//! The systemd notification protocol (`sd_notify`): datagrams such as
//! `READY=1` or `WATCHDOG=1` sent to the socket named by `NOTIFY_SOCKET`.
//!
//! Written out (about forty lines) rather than pulled in as a crate: the
//! protocol is one datagram per message to a path or an abstract socket.
//! Without `NOTIFY_SOCKET` (not run by systemd) every call does nothing.

use std::io;
use std::os::linux::net::SocketAddrExt;
use std::os::unix::net::{SocketAddr, UnixDatagram};
use std::time::Duration;

/// A connection to the service manager, or nothing when there is none.
#[derive(Debug)]
pub struct Notifier {
    /// Our unbound socket and the manager's address.
    target: Option<(UnixDatagram, SocketAddr)>,
}

impl Notifier {
    /// From `NOTIFY_SOCKET`.
    pub fn from_env() -> io::Result<Notifier> {
        Self::from_socket_name(std::env::var_os("NOTIFY_SOCKET").as_deref())
    }

    /// From a socket name as systemd passes it: a path, or `@name` for an
    /// abstract socket. `None` or empty: notifications are off.
    pub fn from_socket_name(name: Option<&std::ffi::OsStr>) -> io::Result<Notifier> {
        use std::os::unix::ffi::OsStrExt;
        let Some(name) = name.filter(|n| !n.is_empty()) else {
            return Ok(Notifier { target: None });
        };
        let bytes = name.as_bytes();
        let addr = if let Some(abstract_name) = bytes.strip_prefix(b"@") {
            SocketAddr::from_abstract_name(abstract_name)?
        } else {
            SocketAddr::from_pathname(std::path::Path::new(name))?
        };
        Ok(Notifier {
            target: Some((UnixDatagram::unbound()?, addr)),
        })
    }

    /// Whether a service manager listens.
    pub fn is_enabled(&self) -> bool {
        self.target.is_some()
    }

    /// Sends newline-separated `KEY=VALUE` assignments (e.g. `"READY=1\nSTATUS=up"`).
    pub fn notify(&self, state: &str) -> io::Result<()> {
        match &self.target {
            Some((socket, addr)) => socket.send_to_addr(state.as_bytes(), addr).map(|_| ()),
            None => Ok(()),
        }
    }

    /// The watchdog interval systemd expects pings within (`WATCHDOG_USEC`), if
    /// it is meant for this process (`WATCHDOG_PID`, when set).
    pub fn watchdog_interval() -> Option<Duration> {
        if let Ok(pid) = std::env::var("WATCHDOG_PID") {
            if pid.trim() != std::process::id().to_string() {
                return None;
            }
        }
        let usec: u64 = std::env::var("WATCHDOG_USEC").ok()?.trim().parse().ok()?;
        (usec > 0).then(|| Duration::from_micros(usec))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn messages_reach_a_path_socket() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("notify.sock");
        let manager = UnixDatagram::bind(&path).unwrap();
        let n = Notifier::from_socket_name(Some(path.as_os_str())).unwrap();
        assert!(n.is_enabled());
        n.notify("READY=1\nSTATUS=listening").unwrap();
        let mut buf = [0u8; 256];
        let len = manager.recv(&mut buf).unwrap();
        assert_eq!(&buf[..len], b"READY=1\nSTATUS=listening");
    }

    #[test]
    fn messages_reach_an_abstract_socket() {
        let name = format!("fibregrasp-test-{}", std::process::id());
        let addr = SocketAddr::from_abstract_name(name.as_bytes()).unwrap();
        let manager = UnixDatagram::bind_addr(&addr).unwrap();
        let n = Notifier::from_socket_name(Some(format!("@{name}").as_ref())).unwrap();
        n.notify("WATCHDOG=1").unwrap();
        let mut buf = [0u8; 64];
        let len = manager.recv(&mut buf).unwrap();
        assert_eq!(&buf[..len], b"WATCHDOG=1");
    }

    #[test]
    fn without_a_socket_nothing_is_sent_and_nothing_fails() {
        let n = Notifier::from_socket_name(None).unwrap();
        assert!(!n.is_enabled());
        n.notify("READY=1").unwrap();
    }
}
