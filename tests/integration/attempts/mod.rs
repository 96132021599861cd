//! Grasp attempts over TCP against the binary on the simulated camera's
//! drifting scene: from begin to outcome, with the page told and the log
//! surviving a kill ([`outcomes`]), and their time limits ([`limits`]).

mod limits;
mod outcomes;
