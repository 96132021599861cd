//! A person's annotations: `fibregrasp annotate`'s HTTP API ([`api`]), its
//! page in a real browser ([`page`]), and `eval --annotations` ([`eval`]).

mod api;
mod eval;
mod files;
mod ids;
mod page;
