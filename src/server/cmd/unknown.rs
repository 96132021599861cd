//! A command the server does not know: answered `unknown_command`, naming
//! the known ones; the connection stays usable.

use crate::server::connection::Connection;
use crate::server::error::CmdError;

/// The request of an unknown command.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Unknown {
    /// The `cmd` asked for, to say which.
    pub name: String,
    /// The commands there are, for the message.
    known: &'static [&'static str],
}

impl Unknown {
    /// An unknown command `name`, among the `known`.
    pub fn new(name: impl Into<String>, known: &'static [&'static str]) -> Unknown {
        Unknown {
            name: name.into(),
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
