//! Why a search stopped, as a fixed set of reasons (argmin's `TerminationReason`): what a
//! reader branches on, serialised in snake case (`"max_levels"`), never prose.

use schemars::JsonSchema;
use serde::{Deserialize, Serialize};

/// Why a subset simulation or a worst-case search stopped.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize, JsonSchema)]
#[serde(rename_all = "snake_case", try_from = "String")]
pub enum StopReason {
    /// Subset simulation: a level held at least N_c samples with `g ≤ 0`; the estimate is
    /// complete.
    Reached,
    /// Subset simulation: `max_levels` levels ran before `g ≤ 0` was reached.
    MaxLevels,
    /// Subset simulation: the next threshold would not lie below the current one (`g` does not
    /// vary inside the event, or the chains stopped moving).
    Stalled,
    /// Worst-case search: the budget of runs is spent.
    Budget,
    /// Worst-case search: a run's state became non-finite (`g = −∞`), which no point can beat.
    NonFinite,
}

impl StopReason {
    /// The name serialised (`"max_levels"`).
    pub fn name(self) -> &'static str {
        match self {
            StopReason::Reached => "reached",
            StopReason::MaxLevels => "max_levels",
            StopReason::Stalled => "stalled",
            StopReason::Budget => "budget",
            StopReason::NonFinite => "non_finite",
        }
    }

    /// A sentence for people.
    pub fn describe(self) -> &'static str {
        match self {
            StopReason::Reached => "reached g ≤ 0",
            StopReason::MaxLevels => "max_levels ran out before g ≤ 0",
            StopReason::Stalled => "the threshold stopped falling (g does not vary in the event, or the chains stopped moving)",
            StopReason::Budget => "budget spent",
            StopReason::NonFinite => "a state became non-finite",
        }
    }
}

impl std::fmt::Display for StopReason {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// The names, and the sentences that state files written before 0.4 held in their place (so
/// that such a directory still reads and resumes).
impl TryFrom<String> for StopReason {
    type Error = UnknownStopReason;

    fn try_from(s: String) -> Result<StopReason, UnknownStopReason> {
        Ok(match s.as_str() {
            "reached" => StopReason::Reached,
            "max_levels" => StopReason::MaxLevels,
            "stalled" => StopReason::Stalled,
            "budget" => StopReason::Budget,
            "non_finite" | "non-finite state" => StopReason::NonFinite,
            _ if s.starts_with("max_levels = ") => StopReason::MaxLevels,
            _ if s.starts_with("the threshold stopped falling") => StopReason::Stalled,
            _ => return Err(UnknownStopReason(s)),
        })
    }
}

/// A stop reason in a state file that is none of [`StopReason`]'s names or older sentences.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[error("unknown stop reason \"{0}\" (one of reached, max_levels, stalled, budget, non_finite)")]
pub struct UnknownStopReason(pub String);

#[cfg(test)]
mod tests {
    use super::*;

    /// Every reason round-trips through its name, and the sentences of older state files read
    /// as the reason they described.
    #[test]
    fn names_round_trip_and_old_sentences_still_read() {
        use StopReason::*;
        for r in [Reached, MaxLevels, Stalled, Budget, NonFinite] {
            let json = serde_json::to_string(&r).unwrap();
            assert_eq!(json, format!("\"{}\"", r.name()));
            assert_eq!(serde_json::from_str::<StopReason>(&json).unwrap(), r);
        }
        let old = |s: &str| serde_json::from_str::<StopReason>(&format!("\"{s}\""));
        assert_eq!(
            old("max_levels = 6 reached before g ≤ 0").unwrap(),
            MaxLevels
        );
        assert_eq!(
            old("the threshold stopped falling at level 3 (b = 0.1): g does not vary in the event")
                .unwrap(),
            Stalled
        );
        assert_eq!(old("non-finite state").unwrap(), NonFinite);
        assert!(old("bogus")
            .unwrap_err()
            .to_string()
            .contains("unknown stop reason"));
    }
}
