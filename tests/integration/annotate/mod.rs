//! A person's annotations: `fibregrasp annotate`'s HTTP API ([`api`]), its
//! page in a real browser ([`page`]), its connection places ([`places`]), and
//! `eval --annotations` ([`eval`]).

mod api;
mod eval;
mod files;
mod ids;
mod page;
mod places;
