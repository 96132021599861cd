//! A client of the TCP protocol, blocking (std::net): what `fibregrasp
//! query`, `calibrate`, the benches and the tests speak through. It connects
//! to an address (by default the one of [`ADDR_ENV`], else
//! [`DEFAULT_ADDR`]), adds the server's token (of [`TOKEN_ENV`]) to every
//! request that has none, and reads answers one line at a time, each at most
//! [`MAX_ANSWER_BYTES`] long — a server that never ends a line cannot make
//! the client grow without bound.
//!
//! ```no_run
//! use fibregrasp::protocol::client::Client;
//!
//! let mut client = Client::connect(&Client::addr_from_env())?
//!     .with_token(Client::token_from_env());
//! let status = client.ask(&serde_json::json!({"cmd": "status"}))?;
//! match status.refusal() {
//!     None => println!("{} frames", status.doc["frames"]["received"]),
//!     Some(r) => eprintln!("refused: {} ({})", r.message, r.code),
//! }
//! for answer in client.subscribe(&serde_json::json!({"cmd": "subscribe"}))? {
//!     println!("{}", answer?.doc["frame"]["seq"]);
//! }
//! # Ok::<(), fibregrasp::protocol::client::ClientError>(())
//! ```

use std::io::{BufRead, BufReader, Read, Write};
use std::net::{SocketAddr, TcpStream};
use std::time::Duration;

use serde_json::Value;

use super::error::ErrorCode;

/// The environment variable naming the service's address (`HOST:PORT`).
pub const ADDR_ENV: &str = "FIBREGRASP_ADDR";

/// The environment variable holding the server's token (`[server] token`):
/// better than a command-line flag, which `ps` shows.
pub const TOKEN_ENV: &str = "FIBREGRASP_TOKEN";

/// The address of a service started with the default configuration.
pub const DEFAULT_ADDR: &str = "127.0.0.1:7878";

/// The longest answer line read by default (bytes, newline included): a
/// result line is about 100 kB, a snapshot of a large frame a few MB of
/// base64.
pub const MAX_ANSWER_BYTES: usize = 256 << 20;

/// What can go wrong between a client and the service (an error *answer*
/// is no such failure: it is an [`Answer`] with a [`refusal`](Answer::refusal)).
#[derive(Debug, thiserror::Error)]
pub enum ClientError {
    /// Nothing accepted the connection.
    #[error("cannot connect to {addr}")]
    Connect {
        /// The address tried.
        addr: String,
        /// Why not.
        source: std::io::Error,
    },
    /// Sending or reading failed (a read timeout included).
    #[error(transparent)]
    Io(#[from] std::io::Error),
    /// The service closed the connection where an answer was due.
    #[error("the service closed the connection without answering")]
    Closed,
    /// An answer line longer than the client's limit.
    #[error("the service sent a line longer than {max} bytes")]
    LineTooLong {
        /// The limit (bytes).
        max: usize,
    },
    /// An answer line that is not JSON.
    #[error("the service sent a line that is not JSON")]
    NotJson(#[source] serde_json::Error),
}

/// One answer line: its text as sent and the JSON it holds.
#[derive(Debug, Clone, PartialEq)]
pub struct Answer {
    /// The line as the service sent it, newline included: for callers that
    /// pass answers on byte for byte.
    pub line: String,
    /// The line read as JSON.
    pub doc: Value,
}

/// An error answer: its code and message.
#[derive(Debug, Clone, PartialEq)]
pub struct Refusal {
    /// The error's code, e.g. `timeout` (as sent: a newer server may send
    /// codes this build does not know; see [`Refusal::known_code`]).
    pub code: String,
    /// Its message, for a person.
    pub message: String,
}

impl Refusal {
    /// The code, when it is one this build knows.
    pub fn known_code(&self) -> Option<ErrorCode> {
        ErrorCode::ALL.into_iter().find(|c| c.as_str() == self.code)
    }
}

impl Answer {
    /// Whether it is an answer (`"ok": true`) rather than an error.
    pub fn is_ok(&self) -> bool {
        self.doc["ok"] == true
    }

    /// What the error says, for an error answer; `None` for an answer.
    pub fn refusal(&self) -> Option<Refusal> {
        (!self.is_ok()).then(|| Refusal {
            code: self.doc["error"]["code"]
                .as_str()
                .unwrap_or("?")
                .to_string(),
            message: self.doc["error"]["message"]
                .as_str()
                .unwrap_or("")
                .to_string(),
        })
    }

    /// The answer's document, or what the error says.
    pub fn into_result(self) -> Result<Value, Refusal> {
        match self.refusal() {
            None => Ok(self.doc),
            Some(r) => Err(r),
        }
    }

    /// Whether it is a result (a line with `frame`), as `latest` and a
    /// subscription send them.
    pub fn is_result(&self) -> bool {
        self.doc.get("frame").is_some()
    }

    /// Whether it is the server's goodbye to a subscription
    /// (`"event": "shutdown"`).
    pub fn is_shutdown(&self) -> bool {
        self.doc.get("event").is_some_and(|e| e == "shutdown")
    }
}

/// An open connection to the service.
#[derive(Debug)]
pub struct Client {
    /// Where answers come from. Public for callers that read the raw
    /// stream (tests of the framing).
    pub reader: BufReader<TcpStream>,
    /// Where requests go. Public for callers that write raw bytes.
    pub writer: TcpStream,
    /// The server's token, added to every request without one.
    token: Option<String>,
    /// The longest answer line read (bytes, newline included).
    max_line: usize,
}

impl Client {
    /// The address from [`ADDR_ENV`], else [`DEFAULT_ADDR`].
    pub fn addr_from_env() -> String {
        std::env::var(ADDR_ENV)
            .ok()
            .filter(|a| !a.is_empty())
            .unwrap_or_else(|| DEFAULT_ADDR.to_string())
    }

    /// The token from [`TOKEN_ENV`], if it is set.
    pub fn token_from_env() -> Option<String> {
        std::env::var(TOKEN_ENV).ok().filter(|t| !t.is_empty())
    }

    /// Connects to `addr` (`"HOST:PORT"`, or a socket address).
    pub fn connect(
        addr: impl std::net::ToSocketAddrs + std::fmt::Display,
    ) -> Result<Client, ClientError> {
        let stream = TcpStream::connect(&addr).map_err(|source| ClientError::Connect {
            addr: addr.to_string(),
            source,
        })?;
        Client::from_stream(stream)
    }

    /// Connects to `addr`, giving up after `timeout`.
    pub fn connect_timeout(addr: SocketAddr, timeout: Duration) -> Result<Client, ClientError> {
        let stream =
            TcpStream::connect_timeout(&addr, timeout).map_err(|source| ClientError::Connect {
                addr: addr.to_string(),
                source,
            })?;
        Client::from_stream(stream)
    }

    /// A client over an open connection (with `TCP_NODELAY`: requests are
    /// small and wait for their answer).
    pub fn from_stream(stream: TcpStream) -> Result<Client, ClientError> {
        stream.set_nodelay(true)?;
        Ok(Client {
            writer: stream.try_clone()?,
            // A result line is up to ~100 kB: read it in a few system
            // calls, not a dozen.
            reader: BufReader::with_capacity(128 * 1024, stream),
            token: None,
            max_line: MAX_ANSWER_BYTES,
        })
    }

    /// With the server's token, added to every request that has none.
    pub fn with_token(mut self, token: Option<String>) -> Client {
        self.token = token;
        self
    }

    /// With another limit on an answer line's length (bytes, newline included).
    pub fn with_max_line(mut self, bytes: usize) -> Client {
        self.max_line = bytes;
        self
    }

    /// How long a read may wait (`None`: for ever).
    pub fn set_read_timeout(&self, timeout: Option<Duration>) -> Result<(), ClientError> {
        self.reader.get_ref().set_read_timeout(timeout)?;
        Ok(())
    }

    /// Sends one request (an object with `cmd`), with the token when the
    /// client has one and the request none.
    pub fn send(&mut self, request: &Value) -> Result<(), ClientError> {
        let line = match (&self.token, request) {
            (Some(t), Value::Object(o)) if !o.contains_key("token") => {
                let mut o = o.clone();
                o.insert("token".into(), t.clone().into());
                format!("{}\n", Value::Object(o))
            }
            _ => format!("{request}\n"),
        };
        self.send_raw(line.as_bytes())
    }

    /// Sends bytes as they are (a request line already written, or a test's
    /// malformed one).
    pub fn send_raw(&mut self, bytes: &[u8]) -> Result<(), ClientError> {
        self.writer.write_all(bytes)?;
        Ok(())
    }

    /// The next line's bytes into `line` (cleared first), newline included;
    /// `Ok(false)` when the service closed the connection. For callers that
    /// only count or look at the head of lines.
    pub fn read_raw(&mut self, line: &mut Vec<u8>) -> Result<bool, ClientError> {
        line.clear();
        let limit = u64::try_from(self.max_line).unwrap_or(u64::MAX);
        let n = (&mut self.reader).take(limit).read_until(b'\n', line)?;
        if n == 0 {
            return Ok(false);
        }
        if line.last() != Some(&b'\n') && line.len() >= self.max_line {
            return Err(ClientError::LineTooLong { max: self.max_line });
        }
        Ok(true)
    }

    /// The next answer; `None` when the service closed the connection.
    pub fn next_answer(&mut self) -> Result<Option<Answer>, ClientError> {
        let mut bytes = Vec::new();
        if !self.read_raw(&mut bytes)? {
            return Ok(None);
        }
        let line = String::from_utf8(bytes).map_err(|e| {
            ClientError::Io(std::io::Error::new(std::io::ErrorKind::InvalidData, e))
        })?;
        let doc = serde_json::from_str(&line).map_err(ClientError::NotJson)?;
        Ok(Some(Answer { line, doc }))
    }

    /// The next answer, which must come.
    pub fn read(&mut self) -> Result<Answer, ClientError> {
        self.next_answer()?.ok_or(ClientError::Closed)
    }

    /// One request and its answer.
    pub fn ask(&mut self, request: &Value) -> Result<Answer, ClientError> {
        self.send(request)?;
        self.read()
    }

    /// Sends a subscription request and yields every line the service sends
    /// until it closes the connection: the acknowledgement, the results, and
    /// at the end an error (`lagging`, `evicted`) or the goodbye
    /// (`"event": "shutdown"`). Reads wait as the client's read timeout says.
    pub fn subscribe(mut self, request: &Value) -> Result<Subscription, ClientError> {
        self.send(request)?;
        Ok(Subscription { client: self })
    }
}

/// The lines of a subscription, as they come ([`Client::subscribe`]).
#[derive(Debug)]
pub struct Subscription {
    /// The connection, which is now one-way.
    client: Client,
}

impl Subscription {
    /// The connection, e.g. to change its read timeout.
    pub fn client(&mut self) -> &mut Client {
        &mut self.client
    }
}

impl Iterator for Subscription {
    type Item = Result<Answer, ClientError>;

    fn next(&mut self) -> Option<Self::Item> {
        self.client.next_answer().transpose()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::net::TcpListener;

    /// A one-connection fake service on 127.0.0.1: reads one request line,
    /// hands it to `reply` and writes what it returns.
    fn fake(reply: impl FnOnce(String) -> Vec<u8> + Send + 'static) -> SocketAddr {
        let listener = TcpListener::bind("127.0.0.1:0").unwrap();
        let addr = listener.local_addr().unwrap();
        std::thread::spawn(move || {
            let (s, _) = listener.accept().unwrap();
            let mut line = String::new();
            BufReader::new(s.try_clone().unwrap())
                .read_line(&mut line)
                .unwrap();
            let mut w = s;
            let _ = w.write_all(&reply(line));
        });
        addr
    }

    #[test]
    fn a_request_carries_the_token_unless_it_has_one() {
        let addr = fake(|line| format!("{{\"echo\":{}}}\n", line.trim_end()).into_bytes());
        let mut c = Client::connect(addr)
            .unwrap()
            .with_token(Some("s3cret".into()));
        let a = c.ask(&serde_json::json!({"cmd": "status"})).unwrap();
        assert_eq!(
            a.doc["echo"],
            serde_json::json!({"cmd":"status","token":"s3cret"})
        );
        assert_eq!(
            a.line,
            "{\"echo\":{\"cmd\":\"status\",\"token\":\"s3cret\"}}\n"
        );

        let addr = fake(|line| format!("{{\"echo\":{}}}\n", line.trim_end()).into_bytes());
        let mut c = Client::connect(addr)
            .unwrap()
            .with_token(Some("s3cret".into()));
        let a = c
            .ask(&serde_json::json!({"cmd": "status", "token": "own"}))
            .unwrap();
        assert_eq!(a.doc["echo"]["token"], "own");
    }

    #[test]
    fn an_error_answer_is_a_refusal_with_its_code() {
        let addr = fake(|_| {
            let mut line = crate::protocol::error::CmdError::new(ErrorCode::NoResult, "none yet")
                .to_line()
                .into_bytes();
            line.push(b'\n');
            line
        });
        let mut c = Client::connect(addr).unwrap();
        let a = c.ask(&serde_json::json!({"cmd": "latest"})).unwrap();
        assert!(!a.is_ok());
        let r = a.into_result().unwrap_err();
        assert_eq!(
            (r.code.as_str(), r.message.as_str()),
            ("no_result", "none yet")
        );
        assert_eq!(r.known_code(), Some(ErrorCode::NoResult));
    }

    #[test]
    fn a_line_over_the_limit_is_an_error_not_a_growing_buffer() {
        let addr = fake(|_| vec![b'x'; 10_000]);
        let mut c = Client::connect(addr).unwrap().with_max_line(1000);
        match c.ask(&serde_json::json!({"cmd": "latest"})) {
            Err(ClientError::LineTooLong { max: 1000 }) => {}
            other => panic!("{other:?}"),
        }
    }

    #[test]
    fn a_closed_connection_and_a_line_not_json_are_told_apart() {
        let addr = fake(|_| Vec::new());
        let mut c = Client::connect(addr).unwrap();
        assert!(matches!(
            c.ask(&serde_json::json!({"cmd": "latest"})),
            Err(ClientError::Closed)
        ));
        let addr = fake(|_| b"HTTP/1.1 400\n".to_vec());
        let mut c = Client::connect(addr).unwrap();
        assert!(matches!(
            c.ask(&serde_json::json!({"cmd": "latest"})),
            Err(ClientError::NotJson(_))
        ));
    }

    #[test]
    fn a_subscription_yields_every_line_until_the_end() {
        let addr = fake(|_| {
            b"{\"ok\":true,\"subscribed\":true}\n{\"frame\":{\"seq\":1},\"ok\":true}\n{\"event\":\"shutdown\",\"ok\":true}\n"
                .to_vec()
        });
        let c = Client::connect(addr).unwrap();
        let lines: Vec<Answer> = c
            .subscribe(&serde_json::json!({"cmd": "subscribe"}))
            .unwrap()
            .collect::<Result<_, _>>()
            .unwrap();
        assert_eq!(lines.len(), 3);
        assert!(!lines[0].is_result() && lines[1].is_result());
        assert!(lines[2].is_shutdown());
    }

    #[test]
    fn nothing_listening_is_a_connect_error_naming_the_address() {
        let addr = {
            let l = TcpListener::bind("127.0.0.1:0").unwrap();
            l.local_addr().unwrap()
        };
        let e = Client::connect(addr).unwrap_err();
        assert!(e.to_string().contains(&addr.to_string()), "{e}");
        assert!(matches!(e, ClientError::Connect { .. }), "{e:?}");
    }
}
