//! What every command may use: the commands' shared ground, so that no
//! command file imports the list of commands.

use std::sync::Arc;

use crate::hub::Hub;
use crate::pictures::Pictures;
use crate::server::response::Responses;
use crate::server::settings::ServerSettings;

/// What every command may use.
pub struct Context {
    /// Results, status, parameters, the tracker.
    pub hub: Arc<Hub>,
    /// The wire format of results and status, shared with the web page.
    pub responses: Arc<Responses>,
    /// Limits and timeouts.
    pub settings: ServerSettings,
    /// Pictures of the latest frame, shared with the web page.
    pub pictures: Arc<Pictures>,
}
