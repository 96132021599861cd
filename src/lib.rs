//! fibregrasp: finds single paper fibres in backlit images, decides which can
//! be grasped by microgrippers and where (Hirvonen & Kallio's method), and
//! serves the answer to a test bench.
//!
//! # Layout
//!
//! A frame's way through the service, from the camera to a client:
//!
//! ```text
//! source ──► pipeline ──────────────────────────────► hub ──► server ──► client
//! (camera,    acquisition thread → bounded channel    (latest,  (TCP/JSON:   (query,
//!  replay,    dropping the oldest → analysis worker:   fan-out,  connections, calibrate,
//!  sim)       analysis::analyze, calibration,          counters, cmd/*)       the bench)
//!             the tracker's stage)                     tracker)
//!                                                        ├──► live (the page) ─┐
//!                                                        ├──► metrics ─────────┴─ over http
//!                                                        └──► pictures (overlays for snapshot and the page)
//! ```
//!
//! [`service`] is the one place that builds and wires these parts from the
//! validated [`config`]. Both sides of the wire speak [`protocol`].
//!
//! - The method, pure (image in, result out): [`analysis`], writing the
//!   result format of [`contract`] with the parameters of [`analysis::params`].
//! - Frames: [`source`] (the camera, replays, the simulated camera with its
//!   stage and grasp; it knows nothing of analysis) and [`imageio`]
//!   (reading image files).
//! - The service: [`config`] (the configuration file, validated once),
//!   [`pipeline`] (threads and channel), [`hub`] (the shared state: latest
//!   result, broadcast, counters, parameters, tracker, the fibres seen for
//!   the population), [`server`] (the
//!   TCP/JSON server: connections, their places, the commands' execution),
//!   [`protocol`] (the requests, answers and page documents both sides
//!   share, their schemas, and the client that `query`, `calibrate`, the
//!   benches and the tests speak through), [`http`] (the listeners under the
//!   pages: connections, `Host` and token, error answers), [`live`] (the
//!   live page), [`metrics`] (the counters for Prometheus), [`pictures`]
//!   (overlays of the latest frame, shared by `snapshot` and the page),
//!   [`calibration`] (pixels → stage), [`notify`] (systemd), [`fd_budget`]
//!   (the descriptor limit shared by the connections), [`service`] (the
//!   wiring).
//! - Across frames: [`track`] (fibres keep their ids through stage moves),
//!   [`attempt`] (did a grasp lift the fibre? pure), [`attempt_book`] (the
//!   attempts of a run, kept under the tracker's lock), [`report`] (the
//!   experiment record: attempt logs as tables and a page of plots),
//!   [`pairs`] (which fibre to lay across which for a bond, and whether the
//!   crossing made is the one planned; pure, with the room the service keeps
//!   its plans in).
//! - Pictures: [`overlay`] (the result drawn on the frame).
//! - Proof: [`synth`] (synthetic scenes with ground truth), [`annotation`]
//!   (a person's annotation of an image, and truth as one), [`annotate`]
//!   (the web page on which a person annotates a directory of images) and
//!   [`eval`] (the paper's figures against either); [`tune`] (the parameters
//!   fitted to either, cross-validated).
//! - Shared helpers, each once: [`geom`] (distances, lines fitted in the
//!   plane), [`mat2`] (2×2 matrices: the principal axis of a scatter),
//!   [`stats`] (quantiles and the median), [`validate`] (checks of
//!   configuration values and the errors naming their keys), [`secret`]
//!   (comparing tokens in constant time), [`atomic_write`] (files replaced
//!   whole or not at all); in test builds, `property_cases` (the fixed seed
//!   of every property test, and `make explore`'s new ones).
//! - The book: [`reference`](mod@reference) (its reference pages, made from the code;
//!   `fibregrasp reference --check` fails when `docs/reference` drifts).
//!
//! Dependencies point one way: the analysis imports none of the service;
//! sources know no analysis; the server and the pages know results, status
//! and pictures through the hub, never camera handles; [`http`] knows no
//! page and no configuration. No file imports another in a circle
//! (`tests/integration/layout.rs`).

#![warn(missing_docs)]

pub mod analysis;
pub mod annotate;
pub mod annotation;
pub mod atomic_write;
pub mod attempt;
pub mod attempt_book;
pub mod calibration;
pub mod config;
pub mod contract;
pub mod eval;
pub mod fd_budget;
pub mod geom;
pub mod http;
pub mod hub;
pub mod imageio;
pub mod live;
pub mod mat2;
pub mod metrics;
pub mod notify;
pub mod overlay;
pub mod pairs;
pub mod pictures;
pub mod pipeline;
pub mod protocol;
pub mod reference;
pub mod report;
pub mod secret;
pub mod server;
pub mod service;
pub mod source;
pub mod stats;
pub mod synth;
pub mod track;
pub mod tune;
pub mod validate;

#[cfg(test)]
pub(crate) mod property_cases;
