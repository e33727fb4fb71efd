//! Every name in a sweep directory, in one place: what a writer creates and what a reader,
//! `check` and `--resume` look for.
//!
//! ```text
//! DIR/
//!   _manifest-sKKKKofNNNN.json          one per shard (rRRRR-sKKKKofNNNN in an adaptive round)
//!   _checksums-sKKKKofNNNN.jsonl        the shard's ledger of part hashes
//!   _trace-checksums-sKKKKofNNNN.jsonl  the shard's ledger of trace hashes
//!   _adaptive.json                      an adaptive sweep's settings and rounds
//!   _rare_event.json, _rare_event.lock  a [rare_event] run's state and its writer's lock
//!   _worst_case.json, _worst_case.lock  a [worst_case] run's state and its writer's lock
//!   .lock, .lock-sKKKKofNNNN            the directory's and the shard's advisory locks
//!   runs/part-sKKKKofNNNN-cCCCCCC.parquet   run rows, one file per chunk (only these)
//!   runs/part-ss-bSSSSSS.parquet        a [rare_event] run's rows, one file per batch step
//!   runs/part-wc-bSSSSSS.parquet        a [worst_case] run's rows, one file per batch step
//!   _traces/run-IIIIIIII.parquet        one trace per traced run (schemas 2 and 3: traces/)
//!   _corrupt/                           parts that failed verification, moved aside
//!   .<name>.<pid>-<n>.tmp               a file being written (renamed into place when whole)
//! ```
//! Schema 1 wrote parts directly in `DIR`; readers still find them.
//!
//! ## Schema history
//!
//! The version ([`crate::columns::SCHEMA_VERSION`]) is recorded in manifests, state files and
//! every part's metadata; readers take every version below.
//!
//! - 1: the columns of [`crate::columns::RUN_COLUMNS`] with `since = 1`, manifests.
//! - 2: run parts in `DIR/runs/`, traces in `DIR/traces/` (so every reader opens `DIR/runs` as
//!   a directory of run rows); the error metrics carry their unit (`rms_error_m`,
//!   `max_error_m`, `final_error_m`); categorical strings (`controller`, `reference`,
//!   `plant_model`, `integrator`, `friction_law`, `failure_reason`) are dictionary columns;
//!   every part carries its identity and provenance in its key-value metadata (`skidlab.*`:
//!   experiment hash, name and TOML text, master seed, shard, chunk, run-id range, rows,
//!   skidlab version and revision, schema version) and declares `run_id` as its sort order;
//!   each shard keeps a ledger of its parts' SHA-256 (`_checksums-sKKKKofNNNN.jsonl`).
//!   `check` and `summarize` read both versions ([`crate::columns::legacy_names`] maps the renamed ones).
//! - 3: a `round` column (the round of an adaptive sweep that ran the row; 0 in a plain
//!   sweep); an adaptive sweep's shards are named per round (`_manifest-rRRRR-sKKKKofNNNN.json`,
//!   `part-rRRRR-sKKKKofNNNN-cCCCCCC.parquet`), their manifests carry the round's plan and
//!   their parts `skidlab.round`; `_adaptive.json` records the settings and every round.
//!   Readers take schema 2 parts as round 0.
//! - 4: `sa_matrix` and `sa_base`, the Saltelli matrix (`A`, `B`, `AB:<factor>`) and base row
//!   of a `[sensitivity]` sweep's run (null in other sweeps); `margin_m`, the failure margin
//!   e_fail − max error (positive when safe; −∞ for a non-finite state); traces in `DIR/_traces/` (skipped by pyarrow's
//!   discovery, so `pd.read_parquet(DIR)` reads only run rows; schema 2 and 3 wrote `traces/`).
//! - 5: `ss_level`, `ss_chain`, `ss_step` and `ss_parent`: a `[rare_event]` run's level,
//!   chain and step in subset simulation and the run id its chain moved from (null in other
//!   sweeps and, for `ss_parent`, at level 0); such a sweep keeps `_rare_event.json` (settings,
//!   parts with their SHA-256, each cell's estimate) instead of manifests.
//! - 6: `failure_rule` (`exceed`, `persist` or `window`: which excursions of the error fail
//!   a run, [`crate::sim::failure`]) and `failed_at_start` (the failing window began at the
//!   rule's first scored instant: a start-up transient?); `margin_m` is the rule's margin.
//!
//! Beside these, a plan adds its own columns ([`crate::experiment::plan::PlanColumn`]): its
//! laws' counters (`<law>_<counter>`) and its gain axes' values (`gains_<law>_<key>`). They are
//! present exactly when the plan has them, so they need no version of their own.

use std::path::{Path, PathBuf};

/// Prefix of every key skidlab writes into a part's key-value metadata.
pub const KEY_PREFIX: &str = "skidlab.";

/// The subdirectory of a sweep directory that holds its run parts (schema ≥ 2), and nothing
/// else, so that every reader can open it as a directory of run rows.
pub const RUNS_DIR: &str = "runs";

/// The subdirectory of a sweep directory that holds its traces (schema 1 and ≥ 4). Its leading
/// `_` makes pyarrow's and pandas' dataset discovery skip it, so `pd.read_parquet(DIR)` reads
/// exactly the run rows.
pub const TRACES_DIR: &str = "_traces";

/// Schema 2 and 3's trace directory (read, never written): `pd.read_parquet(DIR)` mixed its
/// traces into the run rows.
pub const SCHEMA2_TRACES_DIR: &str = "traces";

/// Where parts that failed verification are moved (never deleted).
pub const CORRUPT_DIR: &str = "_corrupt";

/// An adaptive sweep's state: its settings and every round's plan.
pub const ADAPTIVE_STATE_FILE: &str = "_adaptive.json";

/// A `[rare_event]` run's state: settings, every part with its SHA-256, each cell's result.
pub const RARE_EVENT_STATE_FILE: &str = "_rare_event.json";

/// A `[worst_case]` run's state, as [`RARE_EVENT_STATE_FILE`].
pub const WORST_CASE_STATE_FILE: &str = "_worst_case.json";

/// Format tag of [`RARE_EVENT_STATE_FILE`] (2: a cell's `estimate` became `result`; 3:
/// estimates and levels carry their `genealogy`, cells their `repetition`). Older files still
/// read and verify, on the keys they have.
pub const RARE_EVENT_STATE_FORMAT: &str = "skidlab-rare-event/3";

/// Format tag of [`WORST_CASE_STATE_FILE`].
pub const WORST_CASE_STATE_FORMAT: &str = "skidlab-worst-case/1";

/// The lock a `[rare_event]` run's writer holds.
pub const RARE_EVENT_LOCK_FILE: &str = "_rare_event.lock";

/// The lock a `[worst_case]` run's writer holds.
pub const WORST_CASE_LOCK_FILE: &str = "_worst_case.lock";

/// The tag in a `[rare_event]` run's part names, `runs/part-ss-bSSSSSS.parquet`.
pub const RARE_EVENT_PART_TAG: &str = "ss";

/// The tag in a `[worst_case]` run's part names, `runs/part-wc-bSSSSSS.parquet`.
pub const WORST_CASE_PART_TAG: &str = "wc";

/// Format tag of [`ADAPTIVE_STATE_FILE`].
pub const ADAPTIVE_STATE_FORMAT: &str = "skidlab-adaptive/1";

/// What tells one kind of search directory from another on disk: its state file and the
/// file's format tag, its writer's lock and the tag in its parts' names, with the names
/// messages and experiment files use for it.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct SearchFiles {
    /// In messages: "rare-event", "worst-case".
    pub name: &'static str,
    /// The experiment file's section: "rare_event", "worst_case".
    pub section: &'static str,
    pub state_file: &'static str,
    /// The state file's format tag (the current one; older ones still read).
    pub format: &'static str,
    pub lock_file: &'static str,
    /// Part files are `runs/part-<tag>-bSSSSSS.parquet`.
    pub part_tag: &'static str,
}

/// A `[rare_event]` directory's files.
pub const RARE_EVENT_FILES: SearchFiles = SearchFiles {
    name: "rare-event",
    section: "rare_event",
    state_file: RARE_EVENT_STATE_FILE,
    format: RARE_EVENT_STATE_FORMAT,
    lock_file: RARE_EVENT_LOCK_FILE,
    part_tag: RARE_EVENT_PART_TAG,
};

/// A `[worst_case]` directory's files.
pub const WORST_CASE_FILES: SearchFiles = SearchFiles {
    name: "worst-case",
    section: "worst_case",
    state_file: WORST_CASE_STATE_FILE,
    format: WORST_CASE_STATE_FORMAT,
    lock_file: WORST_CASE_LOCK_FILE,
    part_tag: WORST_CASE_PART_TAG,
};

/// Every kind of search directory, in the order readers try them.
pub const SEARCH_FILES: [SearchFiles; 2] = [RARE_EVENT_FILES, WORST_CASE_FILES];

/// Why a state file could not be read: the file itself, or its JSON.
#[derive(Debug)]
pub enum StateFileRead {
    Io(std::io::Error),
    Json(serde_json::Error),
}

/// The state file `path` parsed, or `None` if there is none (a directory with no run of that
/// kind). Read with [`open_regular`], so a FIFO in its place is refused, not waited on.
pub fn read_state_json<T: serde::de::DeserializeOwned>(
    path: &Path,
) -> Result<Option<T>, StateFileRead> {
    let mut text = String::new();
    match open_regular(path).and_then(|mut f| std::io::Read::read_to_string(&mut f, &mut text)) {
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(None),
        Err(e) => Err(StateFileRead::Io(e)),
        Ok(_) => serde_json::from_str(&text)
            .map(Some)
            .map_err(StateFileRead::Json),
    }
}

/// A search's part of batch step `step`, `runs/part-<tag>-bSSSSSS.parquet`.
pub fn search_part_path(dir: &Path, tag: &str, step: u64) -> PathBuf {
    dir.join(RUNS_DIR)
        .join(format!("part-{tag}-b{step:06}.parquet"))
}

/// What a directory already holds, as far as deciding who may write into it goes: each kind
/// of run leaves its own marker (manifests, or a state file), and its rows in `runs/`.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct Holdings {
    /// `_manifest-*.json` files: a plain or adaptive sweep's shards.
    pub manifests: usize,
    pub adaptive: bool,
    pub rare_event: bool,
    pub worst_case: bool,
    /// Files in `runs/` other than temporaries being written (`.…tmp`), sorted.
    pub run_files: Vec<PathBuf>,
}

impl Holdings {
    /// The kinds of run whose markers are here, in words (`"a plain sweep"`, …).
    pub fn kinds(&self) -> Vec<&'static str> {
        let mut v = vec![];
        if self.adaptive {
            v.push("an adaptive sweep (_adaptive.json)");
        } else if self.manifests > 0 {
            v.push("a sweep (_manifest-*.json)");
        }
        v.extend(self.search_kinds());
        v
    }

    /// The searches whose state files are here, in words.
    pub fn search_kinds(&self) -> Vec<&'static str> {
        let mut v = vec![];
        if self.rare_event {
            v.push("a [rare_event] run (_rare_event.json)");
        }
        if self.worst_case {
            v.push("a [worst_case] run (_worst_case.json)");
        }
        v
    }
}

/// What a directory that has no manifest holds, said for the error that refuses it: a
/// search (read by `summarize`, `report`, `check` and `replay`, not by the sweep commands),
/// parts without any state file (moved away?), or nothing skidlab wrote.
pub fn describe_without_manifest(dir: &Path) -> String {
    let Ok(h) = holdings(dir) else {
        return "is this a `skidlab run` output directory?".into();
    };
    let searches = h.search_kinds();
    if !searches.is_empty() {
        return format!(
            "it holds {}, which `summarize`, `report`, `check` and `replay` read (this command reads sweeps)",
            searches.join(" and ")
        );
    }
    if !h.run_files.is_empty() {
        return format!(
            "it holds {} file(s) in runs/ but no manifest and no search state file ({RARE_EVENT_STATE_FILE}, {WORST_CASE_STATE_FILE}): was the state moved away? Restore it, or rerun into another --out",
            h.run_files.len()
        );
    }
    "is this a `skidlab run` output directory?".into()
}

/// Read what `dir` holds (nothing, for a directory that does not exist).
pub fn holdings(dir: &Path) -> std::io::Result<Holdings> {
    let mut h = Holdings::default();
    if !dir.is_dir() {
        return Ok(h);
    }
    for e in std::fs::read_dir(dir)? {
        let name = e?.file_name().to_string_lossy().into_owned();
        if name.starts_with("_manifest-") && name.ends_with(".json") {
            h.manifests += 1;
        }
        h.adaptive |= name == ADAPTIVE_STATE_FILE;
        h.rare_event |= name == RARE_EVENT_STATE_FILE;
        h.worst_case |= name == WORST_CASE_STATE_FILE;
    }
    let runs = dir.join(RUNS_DIR);
    if runs.is_dir() {
        for e in std::fs::read_dir(&runs)? {
            let name = e?.file_name().to_string_lossy().into_owned();
            if !(name.starts_with('.') && name.ends_with(".tmp")) {
                h.run_files.push(runs.join(name));
            }
        }
        h.run_files.sort();
    }
    Ok(h)
}

/// `dirs` with every directory once, in the order first named: `A` and `./A`, or a symbolic
/// link and its target, are one directory (compared by their canonical paths).
pub fn distinct_dirs(dirs: &[PathBuf]) -> Vec<PathBuf> {
    let mut seen = std::collections::BTreeSet::new();
    dirs.iter()
        .filter(|d| seen.insert(std::fs::canonicalize(d).unwrap_or_else(|_| (*d).clone())))
        .cloned()
        .collect()
}

/// The directory lock, held while a process opens or creates shards in it.
pub const DIR_LOCK_FILE: &str = ".lock";

/// Which shard of which round (rounds only in adaptive sweeps): what a shard's files are named
/// after, `sKKKKofNNNN` or `rRRRR-sKKKKofNNNN`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub struct ShardName {
    pub round: Option<u64>,
    pub index: u64,
    pub count: u64,
}

impl ShardName {
    /// Shard `index` of `count` of a plain sweep.
    pub fn plain(index: u64, count: u64) -> ShardName {
        ShardName {
            round: None,
            index,
            count,
        }
    }

    /// `sKKKKofNNNN`, with `rRRRR-` in front in a round.
    pub fn stem(&self) -> String {
        let s = format!("s{:04}of{:04}", self.index, self.count);
        match self.round {
            None => s,
            Some(r) => format!("r{r:04}-{s}"),
        }
    }

    /// `K/N`, or `K/N of round R`.
    pub fn describe(&self) -> String {
        match self.round {
            None => format!("{}/{}", self.index, self.count),
            Some(r) => format!("{}/{} of round {r}", self.index, self.count),
        }
    }

    /// The manifest's file name.
    pub fn manifest_file(&self) -> String {
        format!("_manifest-{}.json", self.stem())
    }

    /// The part files' prefix.
    pub fn part_prefix(&self) -> String {
        format!("part-{}-c", self.stem())
    }

    /// The checksum ledger's file name.
    pub fn ledger_file(&self) -> String {
        format!("_checksums-{}.jsonl", self.stem())
    }

    /// The trace checksum ledger's file name.
    pub fn trace_ledger_file(&self) -> String {
        format!("_trace-checksums-{}.jsonl", self.stem())
    }

    /// The shard lock's file name.
    pub fn lock_file(&self) -> String {
        format!(".lock-{}", self.stem())
    }

    /// Parse a stem followed by `rest` (e.g. `-c000001.parquet`): `(name, what follows)`.
    pub fn parse_stem(s: &str) -> Option<(ShardName, &str)> {
        let digits = |s: &str| !s.is_empty() && s.bytes().all(|b| b.is_ascii_digit());
        let (round, s) = match s.strip_prefix('r') {
            Some(rest) => {
                let (r, rest) = rest.split_once("-s")?;
                if !digits(r) {
                    return None;
                }
                (Some(r.parse().ok()?), rest)
            }
            None => (None, s.strip_prefix('s')?),
        };
        let (k, rest) = s.split_once("of")?;
        let end = rest
            .find(|c: char| !c.is_ascii_digit())
            .unwrap_or(rest.len());
        let (n, rest) = rest.split_at(end);
        if !(digits(k) && digits(n)) {
            return None;
        }
        Some((
            ShardName {
                round,
                index: k.parse().ok()?,
                count: n.parse().ok()?,
            },
            rest,
        ))
    }
}

/// Where chunk `chunk` of `shard` lives: `DIR/runs/part-sKKKKofNNNN-cCCCCCC.parquet` (with
/// `rRRRR-` before the shard in a round).
pub fn part_path(dir: &Path, shard: &ShardName, chunk: u64) -> PathBuf {
    dir.join(RUNS_DIR)
        .join(format!("{}{chunk:06}.parquet", shard.part_prefix()))
}

/// The shard (and round) and chunk a part file's name claims:
/// `part-sKKKKofNNNN-cCCCCCC.parquet`, or `part-rRRRR-sKKKKofNNNN-cCCCCCC.parquet` in a round.
pub fn parse_part_name(name: &str) -> Option<(ShardName, u64)> {
    let rest = name.strip_prefix("part-")?.strip_suffix(".parquet")?;
    let (shard, rest) = ShardName::parse_stem(rest)?;
    let c = rest.strip_prefix("-c")?;
    if c.is_empty() || !c.bytes().all(|b| b.is_ascii_digit()) {
        return None;
    }
    Some((shard, c.parse().ok()?))
}

/// Whether `name` looks like a run part's file name (`part-*.parquet`), valid or not.
pub fn is_part_file_name(name: &str) -> bool {
    name.starts_with("part-") && name.ends_with(".parquet")
}

/// The trace file of run `run_id`: `DIR/_traces/run-IIIIIIII.parquet`.
pub fn trace_path(dir: &Path, run_id: u64) -> PathBuf {
    dir.join(TRACES_DIR)
        .join(trace_file_stem(run_id) + ".parquet")
}

/// `run-IIIIIIII`: a trace file's name without its extension (also the stem of figures of it).
pub fn trace_file_stem(run_id: u64) -> String {
    format!("run-{run_id:08}")
}

/// The lock file of shard `shard` in `dir`, held for the whole run.
pub fn shard_lock_path(dir: &Path, shard: &ShardName) -> PathBuf {
    dir.join(shard.lock_file())
}

/// The directory lock of `dir`.
pub fn dir_lock_path(dir: &Path) -> PathBuf {
    dir.join(DIR_LOCK_FILE)
}

/// The directory that parts failing verification are moved into.
pub fn corrupt_dir(dir: &Path) -> PathBuf {
    dir.join(CORRUPT_DIR)
}

/// An adaptive sweep's state file in `dir`.
pub fn adaptive_state_path(dir: &Path) -> PathBuf {
    dir.join(ADAPTIVE_STATE_FILE)
}

/// A hidden temporary in `dir` for the file `path`, unique to this process and call (readers
/// skip names starting with '.'; two writers never share a temporary):
/// `dir/.<name>.<pid>-<n>.tmp`.
pub fn temp_name(dir: &Path, path: &Path) -> PathBuf {
    static COUNTER: std::sync::atomic::AtomicU64 = std::sync::atomic::AtomicU64::new(0);
    let n = COUNTER.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
    let name = path.file_name().and_then(|n| n.to_str()).unwrap_or("part");
    dir.join(format!(".{name}.{}-{n}.tmp", std::process::id()))
}

/// Whether `file_name` is a temporary that [`temp_name`] made for a file whose name starts
/// with `prefix` (by any process).
pub fn is_temp_for(file_name: &str, prefix: &str) -> bool {
    file_name
        .strip_prefix('.')
        .is_some_and(|n| n.starts_with(prefix) && n.ends_with(".tmp"))
}

/// Open `path` for reading only if it is a regular file: opened without blocking (a FIFO named
/// like a part, ledger or manifest would otherwise hang the reader in `open`), then checked,
/// so nothing but a file's bytes is ever read as a sweep's.
pub fn open_regular(path: &std::path::Path) -> std::io::Result<std::fs::File> {
    use std::os::unix::fs::OpenOptionsExt;
    let f = std::fs::OpenOptions::new()
        .read(true)
        .custom_flags(libc::O_NONBLOCK)
        .open(path)?;
    let kind = f.metadata()?.file_type();
    if kind.is_file() {
        return Ok(f);
    }
    use std::os::unix::fs::FileTypeExt;
    let what = if kind.is_fifo() {
        "a FIFO"
    } else if kind.is_dir() {
        "a directory"
    } else if kind.is_char_device() || kind.is_block_device() {
        "a device"
    } else if kind.is_socket() {
        "a socket"
    } else {
        "not a file"
    };
    Err(std::io::Error::new(
        std::io::ErrorKind::InvalidInput,
        format!("not a regular file ({what})"),
    ))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn part_names_parse_and_reject_lookalikes() {
        assert_eq!(
            parse_part_name("part-s0002of0016-c000031.parquet"),
            Some((ShardName::plain(2, 16), 31))
        );
        assert_eq!(
            parse_part_name("part-s12345of20000-c1234567.parquet"),
            Some((ShardName::plain(12345, 20000), 1234567))
        );
        let in_round = ShardName {
            round: Some(7),
            index: 1,
            count: 3,
        };
        assert_eq!(
            parse_part_name("part-r0007-s0001of0003-c000002.parquet"),
            Some((in_round, 2))
        );
        assert_eq!(
            parse_part_name(&format!("{}000002.parquet", in_round.part_prefix())),
            Some((in_round, 2))
        );
        for bad in [
            "part-s1of2-c3.parq",
            "part-sXof0002-c000001.parquet",
            "part-s0001of0002.parquet",
            "part-r-s0001of0002-c000001.parquet",
            "part-rx1-s0001of0002-c000001.parquet",
            "part-r0001s0001of0002-c000001.parquet",
            "x.parquet",
        ] {
            assert_eq!(parse_part_name(bad), None, "{bad}");
        }
    }
}
