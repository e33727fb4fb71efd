//! Where a writer of a directory stands, as the manifests and state files record it.

use schemars::JsonSchema;
use serde::{Deserialize, Serialize};

/// A shard's, search's or adaptive sweep's status on disk, serialised in lowercase.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash, Serialize, Deserialize, JsonSchema)]
#[serde(rename_all = "lowercase")]
pub enum Status {
    /// Being written, or stopped by a crash (a writer that holds the lock is still at it).
    #[default]
    Running,
    /// Stopped by a signal between chunks or steps; finish with `--resume`.
    Interrupted,
    /// Every run it was asked for is on disk.
    Complete,
}

impl Status {
    /// The name on disk (`"complete"`).
    pub fn name(self) -> &'static str {
        match self {
            Status::Running => "running",
            Status::Interrupted => "interrupted",
            Status::Complete => "complete",
        }
    }

    pub fn is_complete(self) -> bool {
        self == Status::Complete
    }
}

impl std::fmt::Display for Status {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The names on disk are the lowercase words older files hold, and anything else is refused
    /// (a manifest edited to `"bogus"` is not read as unfinished).
    #[test]
    fn statuses_are_the_lowercase_words_and_nothing_else() {
        for s in [Status::Running, Status::Interrupted, Status::Complete] {
            let json = serde_json::to_string(&s).unwrap();
            assert_eq!(json, format!("\"{}\"", s.name()));
            assert_eq!(serde_json::from_str::<Status>(&json).unwrap(), s);
        }
        assert!(serde_json::from_str::<Status>("\"bogus\"").is_err());
        assert!(serde_json::from_str::<Status>("\"Complete\"").is_err());
    }
}
