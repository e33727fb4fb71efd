//! What a part file says it is: its identity in the Parquet key-value metadata (`skidlab.*`),
//! written with it and read back by the verifier, and the experiment text it carries.

use super::manifest::Manifest;
use super::part_problem::PartProblem;
use parquet::file::metadata::KeyValue;
use std::collections::BTreeMap;

pub use super::layout::KEY_PREFIX;

/// The longest experiment text a part carries in its metadata, bytes. A longer one (a file
/// with a long comment) would be copied into every part; the shard's manifest keeps it once.
pub const MAX_TEXT_IN_PART: usize = 64 * 1024;

/// The part metadata that carries the experiment's text (keys without the `skidlab.` prefix):
/// `experiment_toml` when it is at most [`MAX_TEXT_IN_PART`] bytes, otherwise
/// `experiment_toml_omitted` saying where it is.
pub fn experiment_text(text: &str) -> Vec<(&'static str, String)> {
    if text.len() <= MAX_TEXT_IN_PART {
        vec![("experiment_toml", text.to_string())]
    } else {
        vec![(
            "experiment_toml_omitted",
            format!(
                "{} bytes, more than {MAX_TEXT_IN_PART}: in the directory's manifest or state file (experiment_toml)",
                text.len()
            ),
        )]
    }
}

/// What a part file says it is.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct PartIdentity {
    pub schema_version: u32,
    pub skidlab_version: String,
    pub experiment_name: String,
    pub experiment_hash: String,
    pub master_seed: u64,
    pub total_runs: u64,
    pub shard_index: u64,
    pub shard_count: u64,
    /// The round of an adaptive sweep (`skidlab.round`; absent in a plain sweep).
    pub round: Option<u64>,
    pub chunk_index: u64,
    pub chunk_runs: u64,
    pub run_id_first: u64,
    pub run_id_last: u64,
    pub rows: u64,
}

impl PartIdentity {
    /// The identity chunk `chunk` of `m`'s shard must have, or `None` if the shard has no such
    /// chunk.
    pub fn expected(m: &Manifest, chunk: u64) -> Option<PartIdentity> {
        Self::expected_at(m, chunk, m.chunk_runs)
    }

    /// [`PartIdentity::expected`] had the shard been written in chunks of `chunk_runs`.
    pub fn expected_at(m: &Manifest, chunk: u64, chunk_runs: u64) -> Option<PartIdentity> {
        let chunk_runs = chunk_runs.max(1);
        let lo = chunk.checked_mul(chunk_runs)?;
        if lo >= m.shard_runs {
            return None;
        }
        let hi = (lo + chunk_runs).min(m.shard_runs);
        Some(PartIdentity {
            schema_version: m.schema_version,
            skidlab_version: m.skidlab_version.clone(),
            experiment_name: m.experiment_name.clone(),
            experiment_hash: m.experiment_hash.clone(),
            master_seed: m.master_seed,
            total_runs: m.total_runs,
            shard_index: m.shard_index,
            shard_count: m.shard_count,
            round: m.round.as_ref().map(|r| r.round),
            chunk_index: chunk,
            chunk_runs,
            run_id_first: m.run_id(lo)?,
            run_id_last: m.run_id(hi - 1)?,
            rows: hi - lo,
        })
    }

    /// The key-value metadata of a part: this identity, plus the provenance a notebook holding
    /// only the file needs (`skidlab.experiment_toml`, `skidlab.git_revision`).
    pub fn to_key_values(
        &self,
        experiment_toml: &str,
        git_revision: Option<&str>,
    ) -> Vec<KeyValue> {
        let kv = |k: &str, v: String| KeyValue::new(format!("{KEY_PREFIX}{k}"), v);
        let mut out = vec![
            kv("schema_version", self.schema_version.to_string()),
            kv("skidlab_version", self.skidlab_version.clone()),
            kv("experiment_name", self.experiment_name.clone()),
            kv("experiment_hash", self.experiment_hash.clone()),
            kv("master_seed", self.master_seed.to_string()),
            kv("total_runs", self.total_runs.to_string()),
            kv("shard_index", self.shard_index.to_string()),
            kv("shard_count", self.shard_count.to_string()),
            kv("chunk_index", self.chunk_index.to_string()),
            kv("chunk_runs", self.chunk_runs.to_string()),
            kv("run_id_first", self.run_id_first.to_string()),
            kv("run_id_last", self.run_id_last.to_string()),
            kv("rows", self.rows.to_string()),
        ];
        out.extend(
            experiment_text(experiment_toml)
                .into_iter()
                .map(|(k, v)| kv(k, v)),
        );
        if let Some(r) = self.round {
            out.push(kv("round", r.to_string()));
        }
        if let Some(r) = git_revision {
            out.push(kv("git_revision", r.to_string()));
        }
        out
    }

    /// Read an identity back from key-value metadata: `Ok(None)` when the file carries no
    /// skidlab keys at all (not a skidlab part, or one from before identities existed).
    pub fn from_key_values(
        kvs: Option<&Vec<KeyValue>>,
    ) -> Result<Option<PartIdentity>, PartProblem> {
        let map: BTreeMap<&str, &str> = kvs
            .into_iter()
            .flatten()
            .filter_map(|kv| {
                let k = kv.key.strip_prefix(KEY_PREFIX)?;
                Some((k, kv.value.as_deref().unwrap_or("")))
            })
            .collect();
        if map.is_empty() {
            return Ok(None);
        }
        let text = |k: &str| -> Result<String, PartProblem> {
            map.get(k)
                .map(|v| v.to_string())
                .ok_or_else(|| PartProblem::IdentityKeyMissing { key: k.to_string() })
        };
        let num = |k: &str| -> Result<u64, PartProblem> {
            text(k)?
                .parse()
                .map_err(|_| PartProblem::IdentityKeyNotANumber { key: k.to_string() })
        };
        Ok(Some(PartIdentity {
            schema_version: num("schema_version")? as u32,
            skidlab_version: text("skidlab_version")?,
            experiment_name: text("experiment_name")?,
            experiment_hash: text("experiment_hash")?,
            master_seed: num("master_seed")?,
            total_runs: num("total_runs")?,
            shard_index: num("shard_index")?,
            shard_count: num("shard_count")?,
            round: match map.get("round") {
                None => None,
                Some(_) => Some(num("round")?),
            },
            chunk_index: num("chunk_index")?,
            chunk_runs: num("chunk_runs")?,
            run_id_first: num("run_id_first")?,
            run_id_last: num("run_id_last")?,
            rows: num("rows")?,
        }))
    }

    /// The fields where `self` (found) differs from `want`, as "field: found X, expected Y".
    pub fn differences(&self, want: &PartIdentity) -> Vec<String> {
        let mut d = vec![];
        macro_rules! cmp {
            ($($f:ident),*) => {$(
                if self.$f != want.$f {
                    d.push(format!("{}: the part has {}, expected {}", stringify!($f), self.$f, want.$f));
                }
            )*};
        }
        cmp!(
            experiment_hash,
            experiment_name,
            master_seed,
            total_runs,
            shard_index,
            shard_count,
            chunk_index,
            chunk_runs,
            run_id_first,
            run_id_last,
            rows,
            schema_version,
            skidlab_version
        );
        if self.round != want.round {
            let show = |r: Option<u64>| r.map_or("none".to_string(), |r| r.to_string());
            d.push(format!(
                "round: the part has {}, expected {}",
                show(self.round),
                show(want.round)
            ));
        }
        d
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn identity_round_trips_through_key_values_and_names_differences() {
        let id = PartIdentity {
            schema_version: 2,
            skidlab_version: "0.1.0".into(),
            experiment_name: "x".into(),
            experiment_hash: "00ff".into(),
            master_seed: 7,
            total_runs: 100,
            shard_index: 1,
            shard_count: 2,
            round: Some(4),
            chunk_index: 3,
            chunk_runs: 10,
            run_id_first: 60,
            run_id_last: 79,
            rows: 10,
        };
        let kv = id.to_key_values("name = 'x'", Some("abc"));
        let back = PartIdentity::from_key_values(Some(&kv)).unwrap().unwrap();
        assert_eq!(back, id);
        assert_eq!(PartIdentity::from_key_values(None).unwrap(), None);
        let mut other = id.clone();
        other.master_seed = 8;
        other.chunk_index = 4;
        let d = other.differences(&id);
        assert_eq!(d.len(), 2, "{d:?}");
        assert!(
            d[0].contains("master_seed: the part has 8, expected 7"),
            "{d:?}"
        );
        other.round = None;
        let d = other.differences(&id);
        assert!(
            d[2].contains("round: the part has none, expected 4"),
            "{d:?}"
        );
    }
}
