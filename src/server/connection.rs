//! One client's connection: newline-delimited lines in, lines out, with a
//! bound on the request line's length.

use std::io::{self, IoSlice};

use tokio::io::{AsyncReadExt, AsyncWriteExt, BufWriter};
use tokio::net::tcp::{OwnedReadHalf, OwnedWriteHalf};
use tokio::net::TcpStream;
use tokio_util::bytes::BytesMut;
use tokio_util::codec::{Decoder, LinesCodec, LinesCodecError};

use super::response::RenderedLine;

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
}

/// A client connection.
pub struct Connection {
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
    /// Responses, buffered so a response line goes out in one write.
    writer: BufWriter<OwnedWriteHalf>,
}

impl Connection {
    /// Wraps a socket, refusing request lines over `max_line_bytes`.
    pub fn new(socket: TcpStream, max_line_bytes: usize) -> Connection {
        let _ = socket.set_nodelay(true);
        let (reader, writer) = socket.into_split();
        Connection {
            reader,
            buffer: BytesMut::with_capacity(4096),
            codec: LinesCodec::new_with_max_length(max_line_bytes),
            eof: false,
            writer: BufWriter::new(writer),
        }
    }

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

    /// Writes one response line and flushes it.
    pub async fn write_line(&mut self, line: &str) -> io::Result<()> {
        self.write_parts(&[line, "\n"]).await
    }

    /// Writes `parts` one after the other and flushes them: one vectored
    /// write (and so one segment burst on the socket) for a line made of
    /// pieces, rather than a copy into one string or a write per piece.
    pub async fn write_parts(&mut self, parts: &[&str]) -> io::Result<()> {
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
