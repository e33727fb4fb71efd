//! How a plan's runs are laid out over its replicates, and who decides which of them happen.
//!
//! An experiment file has at most one of `[adaptive]`, `[sensitivity]`, `[rare_event]` and
//! `[worst_case]`; without any it is a plain grid. [`Layout`] holds exactly one, so the cases
//! are matched where a command dispatches instead of rediscovered from four `Option`s.

use super::rare_event::RareEvent;
use super::saltelli::Saltelli;
use super::worst_case::WorstCase;

/// A plan's layout: which runs of the run-id space `grid × replicates × controllers` happen.
#[derive(Clone, Debug)]
pub enum Layout {
    /// Every run happens; the random axes are sampled by [`super::Plan::sampling`].
    Grid,
    /// `[adaptive]`: rounds add replicates where the failure rate is undecided. The grid's
    /// refined axis then holds the whole lattice, and `replicates` is `max_replicates` (the
    /// run-id layout).
    Adaptive(crate::adaptive::Design),
    /// `[sensitivity]`: the replicates are a Saltelli design's matrices.
    Sensitivity(Saltelli),
    /// `[rare_event]`: subset simulation per cell; `replicates` is every point index a cell can
    /// use, while the algorithm decides which runs happen.
    RareEvent(RareEvent),
    /// `[worst_case]`: a search per cell; `replicates` is its budget, while the search decides
    /// which runs happen.
    WorstCase(WorstCase),
}

impl Layout {
    /// The experiment file's section for this layout (`"grid"` for none).
    pub fn section(&self) -> &'static str {
        match self {
            Layout::Grid => "grid",
            Layout::Adaptive(_) => "adaptive",
            Layout::Sensitivity(_) => "sensitivity",
            Layout::RareEvent(_) => "rare_event",
            Layout::WorstCase(_) => "worst_case",
        }
    }

    /// The experiment file's key that sets the runs per grid point and controller in this
    /// layout (what an error about the sweep's size names).
    pub fn replicates_key(&self) -> &'static str {
        match self {
            Layout::Grid => "replicates",
            Layout::Adaptive(_) => "adaptive.max_replicates",
            Layout::Sensitivity(_) => "sensitivity.base_samples",
            Layout::RareEvent(_) => "rare_event.samples_per_level",
            Layout::WorstCase(_) => "worst_case.budget_runs",
        }
    }

    /// Whether a search ([`Layout::RareEvent`] or [`Layout::WorstCase`]) decides the runs as it
    /// goes, cell by cell.
    pub fn is_search(&self) -> bool {
        matches!(self, Layout::RareEvent(_) | Layout::WorstCase(_))
    }

    /// Independent searches per grid point × controller: `[rare_event]`'s `repetitions`, else 1.
    pub fn repetitions(&self) -> u64 {
        match self {
            Layout::RareEvent(r) => r.repetitions,
            _ => 1,
        }
    }

    /// The adaptive design, for code that only applies to one.
    pub fn adaptive(&self) -> Option<&crate::adaptive::Design> {
        match self {
            Layout::Adaptive(d) => Some(d),
            _ => None,
        }
    }

    /// The Saltelli design, for code that only applies to one.
    pub fn sensitivity(&self) -> Option<&Saltelli> {
        match self {
            Layout::Sensitivity(s) => Some(s),
            _ => None,
        }
    }

    /// The subset-simulation settings, for code that only applies to them.
    pub fn rare_event(&self) -> Option<&RareEvent> {
        match self {
            Layout::RareEvent(r) => Some(r),
            _ => None,
        }
    }

    /// The worst-case search settings, for code that only applies to them.
    pub fn worst_case(&self) -> Option<&WorstCase> {
        match self {
            Layout::WorstCase(w) => Some(w),
            _ => None,
        }
    }
}
