//! Grasp attempts over TCP against the binary on the simulated camera's
//! drifting scene: from begin to outcome, with the page told and the log
//! surviving a kill ([`outcomes`]), their time limits ([`limits`]), and a
//! disk that does not take the log ([`full_disk`]).

mod full_disk;
mod limits;
mod outcomes;
