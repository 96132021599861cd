//! A command the server does not know: answered `unknown_command`, naming
//! the known ones; the connection stays usable. The name is echoed cut to
//! [`ECHOED_NAME_CHARS`] characters: a request line may be 64 KiB long, and an
//! answer should not repeat it.

use crate::protocol::error::CmdError;
use crate::server::connection::Connection;

use super::strict_json::shortened;

/// How much of an unknown command's name the answer repeats.
pub const ECHOED_NAME_CHARS: usize = 64;

/// The request of an unknown command.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Unknown {
    /// The `cmd` asked for (cut to [`ECHOED_NAME_CHARS`]), to say which.
    pub name: String,
    /// The commands there are, for the message.
    known: &'static [&'static str],
}

impl Unknown {
    /// An unknown command `name`, among the `known`.
    pub fn new(name: impl Into<String>, known: &'static [&'static str]) -> Unknown {
        Unknown {
            name: shortened(&name.into(), ECHOED_NAME_CHARS).into_owned(),
            known,
        }
    }

    /// The error it is answered with.
    pub fn error(&self) -> CmdError {
        CmdError::unknown_command(&self.name, self.known)
    }

    /// Answers `unknown_command`.
    pub async fn apply(self, conn: &mut Connection) -> std::io::Result<()> {
        conn.write_line(&self.error().to_line()).await
    }
}
