//! One module per subcommand (as cargo's `src/bin/cargo/commands/`): each resolves its
//! arguments into validated library types, runs, and prints.

pub(crate) mod bench;
pub(crate) mod check;
pub(crate) mod compare;
pub(crate) mod design;
pub(crate) mod paper;
pub(crate) mod plan;
pub(crate) mod replay;
pub(crate) mod report;
pub(crate) mod run;
pub(crate) mod search;
pub(crate) mod sensitivity;
pub(crate) mod simulate;
pub(crate) mod summarize;
