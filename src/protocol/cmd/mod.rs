//! The commands' requests and answers, one file per command (as the
//! server's `cmd/`), with the reader of their options in [`options`]. A
//! request is a JSON object with `"cmd"` (one of
//! [`CommandName`](super::command::CommandName)), the command's options and,
//! when the server has one, `"token"`; unknown options are errors naming them.
//! The server reads requests into these types and writes answers from them;
//! the schemas of `docs/schema` are derived from them.

pub mod attempt_begin;
pub mod attempt_end;
pub mod attempts;
pub mod latest;
pub mod options;
pub mod pair_check;
pub mod pairs;
pub mod params;
pub mod population;
pub mod set_params;
pub mod sim_grasp;
pub mod sim_jog;
pub mod sim_place;
pub mod snapshot;
pub mod stage_move;
pub mod status;
pub mod subscribe;
pub mod track;
