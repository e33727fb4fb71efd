//! What is wrong with an experiment file: which file, which key, what is allowed.
//!
//! The resolvers (`resolve/`) return a [`crate::ParamError`] that names the key; the file is
//! attached once, where the text is read ([`crate::experiment::Plan::from_toml_with`]). A
//! function that checks one value without knowing which key holds it (as `FromStr` does: a
//! friction law, a reference or an experiment name, which the command line parses too)
//! returns the message alone, and its caller, which knows the key, makes it a `ParamError`.

/// A problem with an experiment file: which file, which key, what is allowed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ExperimentError {
    /// The TOML did not parse or did not fit the schema (unknown key, wrong type); the message
    /// carries the parser's line and column.
    #[error("{file}: {message}")]
    Parse { file: String, message: String },
    /// A value is out of range or inconsistent.
    #[error("{file}: key `{key}`: {message}")]
    Invalid {
        file: String,
        key: String,
        message: String,
    },
}
