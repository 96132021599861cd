//! The live page over real HTTP on 127.0.0.1.

mod hardening;
mod view;
