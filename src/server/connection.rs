//! One client's connection: newline-delimited lines in, lines out, with a
//! bound on the request line's length, and the connection's place in the
//! server's [`Registry`](super::registry::Registry).

use std::io::{self, IoSlice};
use std::sync::Arc;
use std::time::Duration;

use tokio::io::{AsyncReadExt, AsyncWriteExt, BufWriter};
use tokio::net::tcp::{OwnedReadHalf, OwnedWriteHalf};
use tokio::net::TcpStream;
use tokio_util::bytes::BytesMut;
use tokio_util::codec::{Decoder, LinesCodec, LinesCodecError};

use super::registry::{Eviction, Ticket};
use super::requests::RequestCounts;
use super::response::RenderedLine;
use crate::protocol::error::CmdError;

/// How long a connection being closed gets to take its last line (the
/// reason it is closed) before it is closed without it.
const FAREWELL_TIMEOUT: Duration = Duration::from_millis(200);

/// What came from the client.
#[derive(Debug, PartialEq, Eq)]
pub enum Incoming {
    /// A request line (without its newline).
    Line(String),
    /// A line over the limit; it is discarded up to its newline.
    TooLong,
    /// A line that is not UTF-8 text.
    NotText,
    /// The client closed its side.
    Closed,
    /// The server evicted this connection to make room for a newcomer.
    Evicted(Eviction),
}

/// A client connection.
pub struct Connection {
    /// Request lines from the client.
    lines: Lines,
    /// Responses, buffered so a response line goes out in one write.
    writer: BufWriter<OwnedWriteHalf>,
    /// Its place among the server's clients (none for a refused one): told
    /// of requests, so that the longest idle can be evicted when the server
    /// is full, and told when this one is.
    place: Option<Ticket>,
    /// Where requests are counted, and the command of the request waiting
    /// for its first answer line: counted by that line's code when it goes out.
    requests: Option<(Arc<RequestCounts>, Option<&'static str>)>,
}

/// The reading side of a connection: request lines, framed with a limit.
pub struct Lines {
    /// The client's side of the socket.
    reader: OwnedReadHalf,
    /// Bytes read but not yet framed.
    buffer: BytesMut,
    /// Splits lines; refuses lines over the limit instead of buffering them, so
    /// a client cannot make the server hold unbounded data. Driven by hand
    /// rather than through `FramedRead`, which after a decode error reports a
    /// spurious end of stream and then waits for new bytes even when a whole
    /// request is already buffered.
    codec: LinesCodec,
    /// The client closed its side.
    eof: bool,
}

impl Connection {
    /// Wraps a socket, refusing request lines over `max_line_bytes`.
    pub fn new(socket: TcpStream, max_line_bytes: usize) -> Connection {
        let _ = socket.set_nodelay(true);
        let (reader, writer) = socket.into_split();
        Connection {
            lines: Lines {
                reader,
                buffer: BytesMut::with_capacity(4096),
                codec: LinesCodec::new_with_max_length(max_line_bytes),
                eof: false,
            },
            writer: BufWriter::new(writer),
            place: None,
            requests: None,
        }
    }

    /// The same, counting its requests in `requests`.
    pub fn counting(mut self, requests: Arc<RequestCounts>) -> Connection {
        self.requests = Some((requests, None));
        self
    }

    /// A request of `cmd` is being answered: it is counted by the code of
    /// the next line written.
    pub fn answering(&mut self, cmd: &'static str) {
        if let Some((_, pending)) = &mut self.requests {
            *pending = Some(cmd);
        }
    }

    /// The same, holding `place` among the server's clients.
    pub fn with_place(mut self, place: Ticket) -> Connection {
        self.place = Some(place);
        self
    }

    /// Its place among the server's clients.
    pub fn place(&self) -> Option<&Ticket> {
        self.place.as_ref()
    }

    /// Reads the next request line (a sign of use for the registry), or
    /// learns that the connection is evicted. Cancel-safe: nothing is lost
    /// if the future is dropped before it completes.
    pub async fn read(&mut self) -> io::Result<Incoming> {
        let Some(place) = &self.place else {
            return self.lines.read().await;
        };
        let incoming = tokio::select! {
            // A connection already closed reads as closed, not evicted.
            biased;
            r = self.lines.read() => r?,
            why = place.evicted() => return Ok(Incoming::Evicted(why)),
        };
        place.touch();
        Ok(incoming)
    }

    /// Marks the connection as answering a request (`true`), so it is not
    /// evicted meanwhile, or done with it (`false`).
    pub fn set_busy(&self, busy: bool) {
        if let Some(p) = &self.place {
            p.set_busy(busy);
        }
    }

    /// Tells the client why it is closed (`e`), if it takes the line within
    /// a moment, and ends the connection (see [`Lines::close`]).
    pub async fn farewell(&mut self, e: &CmdError) {
        let _ = tokio::time::timeout(FAREWELL_TIMEOUT, self.write_line(&e.to_line())).await;
        self.lines.close();
    }

    /// The halves, for a command that reads and writes at once (a
    /// subscription): the lines, the socket's writing half, to be written
    /// only with its non-blocking calls (nothing is buffered in between
    /// after a completed `write_*`), and the place.
    pub fn split(&mut self) -> (&mut Lines, &OwnedWriteHalf, Option<&Ticket>) {
        (&mut self.lines, self.writer.get_ref(), self.place.as_ref())
    }
}

impl Lines {
    /// Reads the next request line. Cancel-safe: nothing is lost if the future
    /// is dropped before it completes.
    pub async fn read(&mut self) -> io::Result<Incoming> {
        loop {
            let decoded = if self.eof {
                self.codec.decode_eof(&mut self.buffer)
            } else {
                self.codec.decode(&mut self.buffer)
            };
            match decoded {
                Ok(Some(line)) => return Ok(Incoming::Line(line)),
                Err(LinesCodecError::MaxLineLengthExceeded) => return Ok(Incoming::TooLong),
                Err(LinesCodecError::Io(e)) if e.kind() == io::ErrorKind::InvalidData => {
                    return Ok(Incoming::NotText)
                }
                Err(LinesCodecError::Io(e)) => return Err(e),
                Ok(None) if self.eof => return Ok(Incoming::Closed),
                Ok(None) => {}
            }
            self.buffer.reserve(4096);
            if self.reader.read_buf(&mut self.buffer).await? == 0 {
                self.eof = true;
            }
        }
    }

    /// Reads and drops whatever the client sent that is waiting, without
    /// waiting for more.
    pub fn discard_unread(&mut self) {
        let mut sink = [0u8; 4096];
        while matches!(self.reader.try_read(&mut sink), Ok(n) if n > 0) {}
    }

    /// Ends the connection from the server's side: drops what is waiting
    /// (so that the close sends what is queued rather than a reset), and
    /// every later read is [`Incoming::Closed`].
    pub fn close(&mut self) {
        self.discard_unread();
        self.buffer.clear();
        self.eof = true;
    }
}

impl Connection {
    /// Writes one response line and flushes it.
    pub async fn write_line(&mut self, line: &str) -> io::Result<()> {
        self.write_parts(&[line, "\n"]).await
    }

    /// Writes `parts` one after the other and flushes them: one vectored
    /// write (and so one segment burst on the socket) for a line made of
    /// pieces, rather than a copy into one string or a write per piece.
    pub async fn write_parts(&mut self, parts: &[&str]) -> io::Result<()> {
        if let Some((counts, pending)) = &mut self.requests {
            if let Some(cmd) = pending.take() {
                let first = parts.iter().find(|p| !p.is_empty()).copied().unwrap_or("");
                counts.record(cmd, CmdError::code_of_line(first));
            }
        }
        // What is left to write: the first piece from `offset`, then the rest.
        let mut rest: Vec<&[u8]> = parts
            .iter()
            .filter(|p| !p.is_empty())
            .map(|p| p.as_bytes())
            .collect();
        let mut first = 0;
        while first < rest.len() {
            let bufs: Vec<IoSlice<'_>> = rest[first..].iter().map(|b| IoSlice::new(b)).collect();
            let mut n = self.writer.write_vectored(&bufs).await?;
            if n == 0 {
                return Err(io::ErrorKind::WriteZero.into());
            }
            // Skip what went out: whole pieces, then part of one.
            while first < rest.len() && n >= rest[first].len() {
                n -= rest[first].len();
                first += 1;
            }
            if n > 0 {
                rest[first] = &rest[first][n..];
            }
        }
        self.writer.flush().await
    }

    /// Writes a result's response line (see [`RenderedLine`]).
    pub async fn write_rendered(&mut self, line: &RenderedLine) -> io::Result<()> {
        self.write_parts(&line.parts()).await
    }
}

/// How long a connection may be silent before the system probes its peer,
/// the interval between probes, and the probes unanswered before the
/// system drops the connection: a peer that vanished (cable, crash, no
/// FIN) frees its place after about 60 + 6 × 10 = 120 s.
pub const KEEPALIVE: (Duration, Duration, u32) =
    (Duration::from_secs(60), Duration::from_secs(10), 6);

/// Turns on TCP keepalive (see [`KEEPALIVE`]) on an accepted socket.
pub fn set_keepalive(socket: &TcpStream) -> io::Result<()> {
    use std::os::fd::AsRawFd;
    let fd = socket.as_raw_fd();
    let set = |level, name, value: libc::c_int| -> io::Result<()> {
        // SAFETY: setsockopt on a socket this process owns, with a pointer
        // to a local int and its size.
        let rc = unsafe {
            libc::setsockopt(
                fd,
                level,
                name,
                (&value as *const libc::c_int).cast(),
                std::mem::size_of::<libc::c_int>() as libc::socklen_t,
            )
        };
        if rc == 0 {
            Ok(())
        } else {
            Err(io::Error::last_os_error())
        }
    };
    set(libc::SOL_SOCKET, libc::SO_KEEPALIVE, 1)?;
    #[cfg(any(target_os = "linux", target_os = "android"))]
    {
        let (idle, interval, count) = KEEPALIVE;
        set(libc::IPPROTO_TCP, libc::TCP_KEEPIDLE, idle.as_secs() as _)?;
        set(
            libc::IPPROTO_TCP,
            libc::TCP_KEEPINTVL,
            interval.as_secs() as _,
        )?;
        set(libc::IPPROTO_TCP, libc::TCP_KEEPCNT, count as _)?;
    }
    Ok(())
}

/// Bytes written to the socket that its peer has not yet acknowledged
/// (sent or not): zero means everything written is at least in the peer's
/// kernel. `None` where the system cannot say.
pub fn unacknowledged_bytes(w: &OwnedWriteHalf) -> Option<usize> {
    #[cfg(any(target_os = "linux", target_os = "android"))]
    {
        use std::os::fd::AsRawFd;
        let fd = w.as_ref().as_raw_fd();
        let mut n: libc::c_int = 0;
        // SAFETY: TIOCOUTQ (SIOCOUTQ) on a TCP socket this process owns
        // writes one int.
        let rc = unsafe { libc::ioctl(fd, libc::TIOCOUTQ, &mut n as *mut libc::c_int) };
        (rc == 0).then_some(n.max(0) as usize)
    }
    #[cfg(not(any(target_os = "linux", target_os = "android")))]
    {
        let _ = w;
        None
    }
}
