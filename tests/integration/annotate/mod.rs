//! A person's annotations: `fibregrasp annotate`'s HTTP API ([`api`]), its
//! page in a real browser ([`page`]), its connection places ([`places`]),
//! `eval --annotations` ([`eval`]), and its suggestions accepted unchanged
//! ([`suggestions`]).

mod api;
mod eval;
mod files;
mod ids;
mod page;
mod places;
mod suggestions;
