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
