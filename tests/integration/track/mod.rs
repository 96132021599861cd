//! The tracker: through the real analysis against the scene generator's
//! truth ([`analysis`]), in the running service over TCP ([`service`]),
//! and in the demo a user first tries ([`demo`]).

mod analysis;
mod demo;
mod service;
