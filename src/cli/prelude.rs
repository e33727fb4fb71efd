//! What every command file uses, in one import (cargo's `command_prelude`): the flags, the
//! shared helpers, the errors, the output macros and the exporter.

pub(crate) use super::args::*;
pub(crate) use super::common::*;
pub(crate) use super::error::{Incomplete, Interrupted, UsageError};
pub(crate) use super::export::emit;
pub(crate) use super::output::{errln, out, outln, write_out, write_stdout};
pub(crate) use crate::registry::Registry;
pub(crate) use anyhow::Result;
