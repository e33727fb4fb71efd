//! Running an adaptive sweep.
