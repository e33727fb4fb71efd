//! What is wrong with an experiment file: which file, which key, what is allowed.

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

/// An [`ExperimentError::Invalid`] for `key` of `file`.
pub(crate) fn invalid(
    file: &str,
    key: impl Into<String>,
    message: impl Into<String>,
) -> ExperimentError {
    ExperimentError::Invalid {
        file: file.into(),
        key: key.into(),
        message: message.into(),
    }
}
