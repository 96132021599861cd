//! The protocol's commands by name: the one list, which the server's
//! dispatch, its `unknown_command` message, `fibregrasp query` and the
//! request counters all take, so that a command added here is known to
//! each (the dispatch's `match` does not compile without it).

/// A command of the protocol.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum CommandName {
    /// `latest`: the latest result.
    Latest,
    /// `subscribe`: results as they come.
    Subscribe,
    /// `status`: source state and counters.
    Status,
    /// `params`: the analysis parameters in use.
    Params,
    /// `set_params`: change analysis parameters live.
    SetParams,
    /// `snapshot`: a picture of the latest frame.
    Snapshot,
    /// `stage_move`: announce a move of the stage to the tracker.
    StageMove,
    /// `track`: where a tracked fibre is now.
    Track,
    /// `sim_jog`: move the simulated camera's stage.
    SimJog,
    /// `attempt_begin`: the bench is about to grasp a fibre.
    AttemptBegin,
    /// `attempt_end`: the grasp is over; its outcome.
    AttemptEnd,
    /// `attempts`: the open and recent grasp attempts.
    Attempts,
    /// `sim_grasp`: the simulated camera plays a grasp.
    SimGrasp,
    /// `pairs`: fibre pairs for bonds, planned on the latest frame.
    Pairs,
    /// `pair_check`: does the pair put down cross as planned?
    PairCheck,
    /// `sim_place`: the simulated camera puts a pair's A down across B.
    SimPlace,
    /// `population`: the population statistics of the fibres seen.
    Population,
}

impl CommandName {
    /// Every command, in the order the README and `--help` list them.
    pub const ALL: [CommandName; 17] = [
        CommandName::Latest,
        CommandName::Subscribe,
        CommandName::Status,
        CommandName::Params,
        CommandName::SetParams,
        CommandName::Snapshot,
        CommandName::StageMove,
        CommandName::Track,
        CommandName::SimJog,
        CommandName::AttemptBegin,
        CommandName::AttemptEnd,
        CommandName::Attempts,
        CommandName::SimGrasp,
        CommandName::Pairs,
        CommandName::PairCheck,
        CommandName::SimPlace,
        CommandName::Population,
    ];

    /// Every command's wire name, in the order of [`ALL`](Self::ALL).
    pub const NAMES: [&'static str; 17] = {
        let mut names = [""; 17];
        let mut i = 0;
        while i < names.len() {
            names[i] = CommandName::ALL[i].as_str();
            i += 1;
        }
        names
    };

    /// The wire name, e.g. `set_params`.
    pub const fn as_str(self) -> &'static str {
        match self {
            CommandName::Latest => "latest",
            CommandName::Subscribe => "subscribe",
            CommandName::Status => "status",
            CommandName::Params => "params",
            CommandName::SetParams => "set_params",
            CommandName::Snapshot => "snapshot",
            CommandName::StageMove => "stage_move",
            CommandName::Track => "track",
            CommandName::SimJog => "sim_jog",
            CommandName::AttemptBegin => "attempt_begin",
            CommandName::AttemptEnd => "attempt_end",
            CommandName::Attempts => "attempts",
            CommandName::SimGrasp => "sim_grasp",
            CommandName::Pairs => "pairs",
            CommandName::PairCheck => "pair_check",
            CommandName::SimPlace => "sim_place",
            CommandName::Population => "population",
        }
    }

    /// What it does, in a few words (for `query --help`).
    pub const fn about(self) -> &'static str {
        match self {
            CommandName::Latest => "The latest result",
            CommandName::Subscribe => "Results as they come",
            CommandName::Status => "Source state and counters",
            CommandName::Params => "The analysis parameters in use",
            CommandName::SetParams => "Change analysis parameters (needs --params)",
            CommandName::Snapshot => "A picture of the latest frame with its overlay (needs --out)",
            CommandName::StageMove => "Announce a move of the stage (its fields with --options)",
            CommandName::Track => "Where a tracked fibre is now (needs --id)",
            CommandName::SimJog => {
                "Move the simulated camera's stage (--options '{\"position_stage_um\":[X,Y]}')"
            }
            CommandName::AttemptBegin => {
                "The bench is about to grasp fibre TRACK_ID: its pose is recorded"
            }
            CommandName::AttemptEnd => "The grasp of fibre TRACK_ID is over: waits for its outcome",
            CommandName::Attempts => "The open and recent grasp attempts",
            CommandName::SimGrasp => {
                "The simulated camera plays a grasp (its fields with --options)"
            }
            CommandName::Pairs => "Fibre pairs for bonds: which fibre to lay across which, and how",
            CommandName::PairCheck => {
                "Does a pair put down cross as planned? (--options '{\"lift\":A,\"base\":B}')"
            }
            CommandName::SimPlace => {
                "The simulated camera puts a pair's A across its B (--options '{\"lift\":A,\"base\":B}')"
            }
            CommandName::Population => {
                "Population statistics of the fibres seen, each once (--options '{\"since_seq\":N}')"
            }
        }
    }

    /// The command of a wire name, `None` for one that does not exist.
    pub fn from_name(name: &str) -> Option<CommandName> {
        CommandName::ALL.into_iter().find(|c| c.as_str() == name)
    }
}

impl std::fmt::Display for CommandName {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.as_str())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_are_unique_and_read_back() {
        for (i, c) in CommandName::ALL.into_iter().enumerate() {
            assert_eq!(CommandName::NAMES[i], c.as_str());
            assert_eq!(CommandName::from_name(c.as_str()), Some(c));
            assert_eq!(
                CommandName::NAMES
                    .iter()
                    .filter(|n| **n == c.as_str())
                    .count(),
                1
            );
        }
        assert_eq!(CommandName::from_name("fly"), None);
    }
}
