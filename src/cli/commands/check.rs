//! `skidlab check`: is a sweep complete and intact?

use super::super::args::*;
use super::super::common::*;
use crate::registry::Registry;
use crate::store::integrity::Verify;
use crate::store::sweep_set::SweepSet;
use anyhow::Result;
use std::path::Path;

/// One shard's state for `check`: what its manifest says and whether a writer holds it now.
pub(crate) fn shard_report(
    set: &SweepSet,
    c: &crate::store::sweep_set::Completeness,
) -> Vec<serde_json::Value> {
    let mut out = vec![];
    for (path, m) in &set.manifests {
        let dir = path.parent().unwrap_or(Path::new("."));
        let writer = crate::store::integrity::lock_holder(&crate::exec::shard_lock_path(
            dir,
            &m.shard_name(),
        ));
        // An adaptive sweep accounts for each round's shards apart.
        let c = match m.shard_name().round {
            Some(r) => c
                .by_round
                .iter()
                .find(|(k, _)| *k == r)
                .map_or(c, |(_, c)| c),
            None => c,
        };
        let verified = c
            .shard_rows
            .iter()
            .find(|(k, _)| *k == m.shard_index)
            .map(|(_, n)| *n)
            .unwrap_or(0);
        let last = chrono::DateTime::from_timestamp(m.updated_unix_s as i64, 0)
            .map(|t| t.to_rfc3339_opts(chrono::SecondsFormat::Secs, true));
        out.push(serde_json::json!({
            "index": m.shard_index,
            "count": m.shard_count,
            "round": m.shard_name().round,
            "directory": dir.display().to_string(),
            "runs": m.shard_runs,
            "verified_runs": verified,
            "status": m.status,
            "last_write": last,
            "last_write_unix_s": m.updated_unix_s,
            "writer": writer.map(|h| h.0),
        }));
    }
    out
}

pub(crate) fn check(a: CheckArgs, _reg: &Registry) -> Result<()> {
    check_format(a.format, &[FormatArg::Table, FormatArg::Json], "check")?;
    let mut set = open_set(&a.dirs)?;
    let mode = if a.fast { Verify::Fast } else { Verify::Full };
    let c = set.verify(mode)?;
    let m = set.manifest().clone();
    let shards = shard_report(&set, &c);
    let problems = c.problems();
    if a.format == FormatArg::Json {
        let v = serde_json::json!({
            "experiment": {"name": m.experiment_name, "hash": m.experiment_hash, "source": m.experiment_source},
            "schema_version": m.schema_version,
            "total_runs": c.total_runs,
            "verified_runs": c.rows,
            "complete": problems.is_empty(),
            "corrupt": c.is_corrupt(),
            "hashed": mode == Verify::Full,
            "missing_runs": c.missing_runs,
            "missing_run_ids_first": c.missing_examples,
            "bad_parts": c.bad_parts.iter().map(|(f, why)| serde_json::json!({"file": f.display().to_string(), "problem": why})).collect::<Vec<_>>(),
            "duplicated_parts": c.duplicated_parts.iter().map(|f| f.display().to_string()).collect::<Vec<_>>(),
            "unhashed_parts": c.unhashed_parts,
            "shard_count": c.shard_count,
            "missing_shards": c.missing_shards,
            "shards_to_resubmit": c.shards_with_missing,
            "shards": shards,
        });
        println!(
            "{}",
            serde_json::to_string_pretty(&v).expect("JSON serialises")
        );
    } else {
        println!(
            "experiment \"{}\" (hash {}): {} verified rows for {} runs in {} shard manifest(s) of {}",
            m.experiment_name,
            m.experiment_hash,
            c.rows,
            c.total_runs,
            set.manifests.len(),
            c.shard_count
        );
        for s in &shards {
            println!(
                "  {}shard {}/{}: {}/{} runs verified ({}), last write {}, {}",
                s["round"]
                    .as_u64()
                    .map_or(String::new(), |r| format!("round {r} ")),
                s["index"],
                s["count"],
                s["verified_runs"],
                s["runs"],
                s["status"].as_str().unwrap_or("?"),
                s["last_write"].as_str().unwrap_or("?"),
                match s["writer"].as_str() {
                    Some(h) => format!("being written now by {h}"),
                    None => "no writer now".to_string(),
                }
            );
        }
        if c.unhashed_parts > 0 {
            println!("note: {} part(s) were written by schema 1, before checksums; their run ids were checked instead", c.unhashed_parts);
        }
        if a.fast {
            println!("note: --fast: footers and identities were checked, contents not hashed");
        }
        if problems.is_empty() {
            println!(
                "complete: every run id is present exactly once, in parts that passed verification"
            );
        }
        for p in &problems {
            println!("  {p}");
        }
    }
    if problems.is_empty() {
        Ok(())
    } else if c.is_corrupt() {
        Err(CorruptParts(c.bad_parts.len()).into())
    } else {
        Err(Incomplete.into())
    }
}
