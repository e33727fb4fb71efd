//! One function per command, typed input to typed output (cargo's `ops` is the model): the
//! command line parses its flags into the input, calls the operation, and exports the result
//! as text or JSON. Results are `Serialize` structs, so every JSON output has its keys written
//! once, in the type.

pub mod check;
pub mod sensitivity;
