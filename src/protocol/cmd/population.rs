//! `population`: the population statistics of the fibres the service saw.
//!
//! `{"cmd":"population"}` answers, over every tracked single fibre seen
//! whole in the frame, each counted once by the median of each measure
//! over its first 9 clear frames (`hub::population`): `{"ok":true,
//! "seq":812,"rule":{"lower_cut_off_um":0,"fines_below_um":200},"n":57,
//! "counted":57,"l_n_um":1490.2,"l_l_um":2210.7,"fines_share":0.035,
//! "curl_index_mean":0.061,"kink_index_mean_per_mm":0.42,"width_um":
//! {"median":..,"p10":..,"p90":..},"length_histogram_um":{"step":100,
//! "counts":[..50],"above":0},"curl_index_histogram":{"step":0.02,
//! "counts":[..50],"above":0},"kept":{..}}`.
//!
//! Options: `since_seq` (the fibres seen clear in that frame or later: after
//! a `stage_move` to a new place, its answer's `after_seq` + 1 counts what
//! was seen there), `since_unix_ms` (the same by capture time),
//! `lower_cut_off_um` (fibres shorter are left out of the means and the
//! histograms, default 0; TAPPI T 232 asks for it to be stated, and the
//! answer's `rule` states it) and `fines_below_um` (default 200);
//! `objects_from_um` is the analysis' L_min, below which it reports no
//! object at all (the cut-off in fact). `n` and
//! `fines_share` count every fibre, the rest the fibres at or above the
//! cut-off. At most 20 000 fibres are kept: `kept` says how many were
//! forgotten and whether the span asked about lost any. A service that does
//! not track fibres answers `no_tracking`.

use schemars::JsonSchema;
use serde::{Deserialize, Serialize};
use serde_json::{Map, Value};

use crate::analysis::morphology::histogram::Histogram;
use crate::analysis::morphology::population::Population;
use crate::protocol::answer::Always;
use crate::protocol::error::CmdError;

/// Bins of the length histogram: 100 µm each, up to 5 mm.
pub const LENGTH_BIN_UM: f64 = 100.0;
/// Bins of the curl index histogram: 0.02 each, up to 1.
pub const CURL_BIN: f64 = 0.02;
/// Bins of either histogram (values beyond them are counted as `above`).
pub const BINS: usize = 50;

/// The request's options (also the query of the page's `/population.json`).
#[derive(Debug, Clone, Default, PartialEq, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct PopulationRequest {
    /// Count the fibres last seen clear in this frame (`seq`) or later.
    #[serde(default)]
    pub since_seq: Option<u64>,
    /// Count the fibres last seen clear in a frame captured at this time or
    /// later (ms since the Unix epoch, as `frame.captured_unix_ms`).
    #[serde(default)]
    pub since_unix_ms: Option<f64>,
    /// Fibres shorter than this (µm) are left out of the means and the
    /// histograms (default 0: every fibre).
    #[serde(default)]
    pub lower_cut_off_um: Option<f64>,
    /// Fibres shorter than this (µm) are fines (default 200).
    #[serde(default)]
    pub fines_below_um: Option<f64>,
}

impl PopulationRequest {
    /// Reads the options (the request without `cmd`); an error names the
    /// option that is wrong.
    pub fn from_options(options: Map<String, Value>) -> Result<PopulationRequest, CmdError> {
        serde_path_to_error::deserialize(Value::Object(options)).map_err(|e| {
            let path = e.path().to_string();
            let inner = e.into_inner().to_string();
            // An unknown option names itself (and the known ones).
            CmdError::bad_request(match path.as_str() {
                _ if inner.starts_with("unknown field") => format!("population: {inner}"),
                "." => format!("population: {inner}"),
                option => format!("population: `{option}`: {inner}"),
            })
        })
    }
}

/// How many fibres the service keeps, and whether the answer's span lost any.
#[derive(Debug, Clone, Serialize, JsonSchema)]
pub struct PopulationKept {
    /// Fibres kept now, in all (not only those of the span).
    pub fibres: usize,
    /// The most kept: beyond it the fibre seen least recently is forgotten.
    pub max_fibres: usize,
    /// The clear frames a fibre's medians are taken over, at most.
    pub frames_per_fibre: usize,
    /// Fibres forgotten since the start.
    pub evicted: u64,
    /// `false` when a fibre seen within the span asked about was forgotten:
    /// the statistics then miss it.
    pub complete: bool,
}

/// What `population` answers.
#[derive(Debug, Clone, Serialize, JsonSchema)]
pub struct PopulationAnswer {
    /// Always `true`.
    pub ok: Always<true>,
    /// The last frame looked at (`null` before the first).
    pub seq: Option<u64>,
    /// The span asked about, as given.
    pub since_seq: Option<u64>,
    /// The span asked about, as given (ms since the Unix epoch).
    pub since_unix_ms: Option<f64>,
    /// The analysis' L_min (`[analysis] l_min_um`, µm): it reports no
    /// object of a smaller Feret diameter (trash), so no fibre shorter is
    /// ever counted, whatever the cut-offs; fines are seen only when it is
    /// set below `fines_below_um`.
    pub objects_from_um: f64,
    /// The statistics, with the cut-offs they were taken with.
    #[serde(flatten)]
    pub population: Population,
    /// The counted fibres' contour lengths (µm), in bins of 100 µm.
    pub length_histogram_um: Histogram,
    /// The counted fibres' curl indices, in bins of 0.02.
    pub curl_index_histogram: Histogram,
    /// What is kept.
    pub kept: PopulationKept,
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parse(json: &str) -> Result<PopulationRequest, CmdError> {
        PopulationRequest::from_options(serde_json::from_str(json).unwrap())
    }

    #[test]
    fn the_options_are_read_and_a_wrong_one_is_named() {
        assert_eq!(parse("{}"), Ok(PopulationRequest::default()));
        let r = parse(r#"{"since_seq":40,"lower_cut_off_um":200}"#).unwrap();
        assert_eq!((r.since_seq, r.lower_cut_off_um), (Some(40), Some(200.0)));
        for (json, named) in [
            (r#"{"since_seq":"x"}"#, "since_seq"),
            (r#"{"since_seq":-1}"#, "since_seq"),
            (r#"{"fines_below_um":true}"#, "fines_below_um"),
            (r#"{"since":1}"#, "`since`"),
        ] {
            let e = parse(json).unwrap_err();
            assert_eq!(e.code.as_str(), "bad_request", "{json}");
            assert!(e.message.contains(named), "{json}: {e}");
        }
    }
}
