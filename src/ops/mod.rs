//! One function per command, typed input to typed output (cargo's `ops` is the model): the
//! command line parses its flags into the input, calls the operation, and exports the result
//! as text or JSON. Results are `Serialize` structs, so every JSON output has its keys written
//! once, in the type.

pub mod bench;
pub mod check;
pub mod compare;
pub mod figures;
pub mod output;
pub mod paper;
pub mod plan;
pub mod report;
pub mod run;
pub mod schemas;
pub mod search;
pub mod sensitivity;
pub mod simulate;
pub mod summarize;
pub mod view;

use crate::experiment::Plan;
use crate::store::manifest::Manifest;

/// Why an operation on a sweep set could not finish.
#[derive(Debug, thiserror::Error)]
pub enum OpError {
    /// An option does not fit this sweep (a usage error). `option` is the command line's name
    /// for it (`--by`, `--heatmap`, …), which the message is written for.
    #[error("{option}: {message}")]
    Option {
        option: &'static str,
        message: String,
    },
    #[error(transparent)]
    Set(#[from] crate::store::sweep_set::SweepSetError),
    #[error(transparent)]
    Dataset(#[from] crate::store::dataset::DatasetError),
    #[error(transparent)]
    Adaptive(#[from] crate::exec::adaptive::AdaptiveError),
    #[error(transparent)]
    Check(#[from] check::CheckError),
    #[error(transparent)]
    Sensitivity(#[from] sensitivity::SensitivityOpError),
    #[error("{source_name}: the experiment text in the manifest no longer reads")]
    Experiment {
        source_name: String,
        #[source]
        source: crate::experiment::ExperimentError,
    },
    #[error(transparent)]
    Plot(#[from] crate::analysis::plot::figure::PlotError),
}

impl OpError {
    /// The caller's input is at fault (an option, or directories that do not belong
    /// together), not the machine or the data on disk.
    pub fn is_usage(&self) -> bool {
        use crate::store::sweep_set::SweepSetError as S;
        match self {
            OpError::Option { .. } => true,
            OpError::Set(e) | OpError::Check(check::CheckError::Set(e)) => {
                matches!(e, S::Different(_) | S::ShardCounts(_) | S::NotASweep(..))
            }
            OpError::Adaptive(e) => e.is_usage(),
            _ => false,
        }
    }

    /// An option error.
    pub(crate) fn option(option: &'static str, message: impl Into<String>) -> OpError {
        OpError::Option {
            option,
            message: message.into(),
        }
    }
}

/// The plan of the experiment a sweep's manifest carries, read with `reg`'s laws.
pub fn plan_of(m: &Manifest, reg: &crate::registry::Registry) -> Result<Plan, OpError> {
    Plan::from_toml_with(&m.experiment_toml, &m.experiment_source, reg).map_err(|source| {
        OpError::Experiment {
            source_name: m.experiment_source.clone(),
            source,
        }
    })
}
