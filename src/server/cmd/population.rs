//! `population`: answering it, over TCP and on the page's
//! `/population.json` alike ([`answer`]). The request and its answer are
//! the protocol's ([`crate::protocol::cmd::population`]).

use super::context::Context;
use crate::analysis::morphology::histogram::Histogram;
use crate::analysis::morphology::population::{population, PopulationRule};
use crate::hub::population::{FRAMES_PER_FIBRE, MAX_FIBRES};
use crate::hub::{Hub, Since};
use crate::protocol::answer::Always;
use crate::protocol::cmd::population::{
    PopulationAnswer, PopulationKept, PopulationRequest, BINS, CURL_BIN, LENGTH_BIN_UM,
};
use crate::protocol::error::{CmdError, ErrorCode};
use crate::server::connection::Connection;

/// A cut-off as given: finite and not negative, or the error naming it.
fn cut_off(name: &str, v: Option<f64>, default: f64) -> Result<f64, CmdError> {
    match v {
        None => Ok(default),
        Some(x) if x.is_finite() && x >= 0.0 => Ok(x),
        Some(x) => Err(CmdError::bad_request(format!(
            "population: `{name}` must be a length in µm, 0 or more; got {x}"
        ))),
    }
}

/// The answer to `request` from what `hub` saw: the one place it is made,
/// so the command and the page give the same numbers.
pub fn answer(hub: &Hub, request: &PopulationRequest) -> Result<PopulationAnswer, CmdError> {
    if hub.tracking().is_none() {
        return Err(CmdError::new(
            ErrorCode::NoTracking,
            "this service does not track fibres, so it cannot count each fibre once",
        ));
    }
    let defaults = PopulationRule::default();
    let rule = PopulationRule {
        lower_cut_off_um: cut_off(
            "lower_cut_off_um",
            request.lower_cut_off_um,
            defaults.lower_cut_off_um,
        )?,
        fines_below_um: cut_off(
            "fines_below_um",
            request.fines_below_um,
            defaults.fines_below_um,
        )?,
    };
    if request.since_unix_ms.is_some_and(|t| !t.is_finite()) {
        return Err(CmdError::bad_request(
            "population: `since_unix_ms` must be a time in ms since the Unix epoch",
        ));
    }
    let view = hub.population(Since {
        seq: request.since_seq,
        unix_ms: request.since_unix_ms,
    });
    let counted = || {
        view.fibres
            .iter()
            .filter(|f| f.contour_um >= rule.lower_cut_off_um)
    };
    Ok(PopulationAnswer {
        ok: Always,
        seq: view.last_seq,
        since_seq: request.since_seq,
        since_unix_ms: request.since_unix_ms,
        objects_from_um: hub.params().l_min_um,
        population: population(&view.fibres, &rule),
        length_histogram_um: Histogram::of(counted().map(|f| f.contour_um), LENGTH_BIN_UM, BINS),
        curl_index_histogram: Histogram::of(counted().map(|f| f.curl_index), CURL_BIN, BINS),
        kept: PopulationKept {
            fibres: view.kept,
            max_fibres: MAX_FIBRES,
            frames_per_fibre: FRAMES_PER_FIBRE,
            evicted: view.evicted,
            complete: view.complete,
        },
    })
}

impl PopulationRequest {
    /// Answers the statistics, or says why not.
    pub async fn apply(self, ctx: &Context, conn: &mut Connection) -> std::io::Result<()> {
        let line = match answer(&ctx.hub, &self) {
            Ok(a) => serde_json::to_string(&a).unwrap_or_default(),
            Err(e) => e.to_line(),
        };
        conn.write_line(&line).await
    }
}
