//! The error of a parameter out of range, which every layer's constructors return: in the
//! bottom layer, so that the model and the experiment files name parameters the same way.

/// A parameter that is out of range, with the parameter's name and what is allowed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{param}: {message}")]
pub struct ParamError {
    /// Dotted name of the parameter, e.g. `sampling.hold_s`.
    pub param: String,
    /// What is wrong and what is allowed.
    pub message: String,
}

impl ParamError {
    /// A new error for `param`.
    pub fn new(param: impl Into<String>, message: impl Into<String>) -> Self {
        ParamError {
            param: param.into(),
            message: message.into(),
        }
    }

    /// The same error, with `prefix.` in front of the parameter name.
    pub fn prefixed(self, prefix: &str) -> Self {
        ParamError {
            param: format!("{prefix}.{}", self.param),
            message: self.message,
        }
    }
}
