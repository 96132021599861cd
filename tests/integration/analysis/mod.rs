//! The analysis and its offline tools, through the library and the
//! binary: `fibregrasp analyze` ([`cli`]), the properties every result
//! has on random scenes ([`properties`]), the reasons every object gives
//! ([`reasons`]), synthetic scenes scored by `eval` ([`synth_eval`]),
//! `tune` ([`tune`]), and the d_min test to sub-pixel with the
//! evaluation's counting of what the image can show ([`clearance`]).

mod clearance;
mod cli;
mod properties;
mod reasons;
mod synth_eval;
mod tune;
