//! `skidlab replay DIR RUN_ID`: any row re-simulated from the directory's manifest alone equals
//! the stored row bit for bit (both controllers, a failed run, runs that were simulated in SIMD
//! batches); a row that differs exits 1 naming the columns.

use crate::common;

use common::{skidlab, text};
use skidlab::store::dataset::{read_rows, Cell};
use std::path::Path;

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

#[test]
fn every_kind_of_row_replays_bit_for_bit() {
    let t = tempfile::tempdir().unwrap();
    let exp = t.path().join("r.toml");
    std::fs::write(&exp, "name = 'replay'\nseed = 8\nhorizon_s = 10.0\nreplicates = 8\n[loop]\nnoise_scale = 1.0\n[metrics]\nt_skip_s = 2.0\n[axes]\ndelay_s = { values = [0.0, 0.01] }\nmass_error = { uniform = [-0.2, 0.2] }\n").unwrap();
    let dir = t.path().join("out");
    let o = skidlab()
        .args([
            "run",
            s(&exp),
            "--quiet",
            "--out",
            s(&dir),
            "--shard",
            "1/1",
        ])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", text(&o));
    let (names, rows) = read_rows(std::slice::from_ref(&dir)).unwrap();
    let col = |n: &str| names.iter().position(|c| c == n).unwrap();
    let find = |pred: &dyn Fn(&Vec<Cell>) -> bool| -> u64 {
        match rows.iter().find(|r| pred(r)).map(|r| &r[col("run_id")]) {
            Some(Cell::U64(id)) => *id,
            _ => panic!("no such row"),
        }
    };
    let lyap = find(&|r| r[col("controller")] == Cell::Str("lyapunov".into()));
    let dfl_ok = find(&|r| {
        r[col("controller")] == Cell::Str("dfl".into()) && r[col("failed")] == Cell::Bool(false)
    });
    let failed = find(&|r| r[col("failed")] == Cell::Bool(true));
    // 32 runs of 4 batch keys (controller × delay): every run here was simulated in a batch.
    for id in [lyap, dfl_ok, failed, 31] {
        let o = skidlab()
            .args(["replay", s(&dir), &id.to_string()])
            .output()
            .unwrap();
        assert!(o.status.success(), "run {id}: {}", text(&o));
        assert!(
            text(&o).contains(&format!("run {id}: all 68 columns equal the stored row")),
            "{}",
            text(&o)
        );
    }
    // JSON, a trace and figures.
    let trace = t.path().join("tr.parquet");
    let figs = t.path().join("figs");
    let o = skidlab()
        .args([
            "replay",
            s(&dir),
            &failed.to_string(),
            "--json",
            "--trace",
            s(&trace),
            "--plots",
            s(&figs),
        ])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", text(&o));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v["matches"], true);
    assert_eq!(v["run_id"], failed);
    let cols = v["columns"].as_array().unwrap();
    let failed_col = cols.iter().find(|c| c["column"] == "failed").unwrap();
    assert_eq!(failed_col["stored"], true);
    assert!(cols.iter().all(|c| c["match"] == true));
    // A run seed is a 64-bit hash, above 2⁵³: a string, exact.
    let seed = cols.iter().find(|c| c["column"] == "seed").unwrap();
    let text_seed = seed["stored"].as_str().expect("a string");
    assert!(text_seed.parse::<u64>().unwrap() > 1 << 53);
    let reader =
        parquet::file::reader::SerializedFileReader::new(std::fs::File::open(&trace).unwrap())
            .unwrap();
    use parquet::file::reader::FileReader;
    let first = reader
        .metadata()
        .file_metadata()
        .schema_descr()
        .column(0)
        .name()
        .to_string();
    assert_eq!(first, "run_id");
    assert!(std::fs::read_dir(&figs).unwrap().count() >= 2);
    // Out of range: a usage error.
    let o = skidlab().args(["replay", s(&dir), "999"]).output().unwrap();
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
}

#[test]
fn a_row_that_differs_exits_1_naming_the_columns() {
    use arrow_array::{Array, ArrayRef, Float64Array, RecordBatch};
    let t = tempfile::tempdir().unwrap();
    let fixtures = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/schema1");
    let dir = t.path().join("old");
    std::fs::create_dir_all(&dir).unwrap();
    for e in std::fs::read_dir(&fixtures).unwrap() {
        let e = e.unwrap();
        std::fs::copy(e.path(), dir.join(e.file_name())).unwrap();
    }
    // As if another skidlab had computed run 3's RMS error: schema-1 parts carry no checksum,
    // so only replay can tell.
    let part = dir.join("part-s0001of0001-c000000.parquet");
    let mut batches = vec![];
    skidlab::store::dataset::for_each_batch(&part, None, |b| {
        batches.push(b.clone());
        Ok(())
    })
    .unwrap();
    let b = &batches[0];
    let i = b.schema().index_of("rms_error").unwrap();
    let old = b.column(i).as_any().downcast_ref::<Float64Array>().unwrap();
    let new: Float64Array = (0..old.len())
        .map(|r| {
            Some(if r == 3 {
                old.value(r) + 1e-3
            } else {
                old.value(r)
            })
        })
        .collect();
    let mut cols: Vec<ArrayRef> = b.columns().to_vec();
    cols[i] = std::sync::Arc::new(new);
    let changed = RecordBatch::try_new(b.schema(), cols).unwrap();
    skidlab::store::sink::write_single_batch(std::fs::File::create(&part).unwrap(), &changed)
        .unwrap();
    let o = skidlab().args(["replay", s(&dir), "3"]).output().unwrap();
    assert_eq!(o.status.code(), Some(1), "{}", text(&o));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("1 column(s) differ") && err.contains("rms_error_m"),
        "{err}"
    );
    assert!(
        String::from_utf8_lossy(&o.stdout).contains("differs by -9.99"),
        "{}",
        text(&o)
    );
    // Another row of the same part still replays.
    assert!(skidlab()
        .args(["replay", s(&dir), "2"])
        .status()
        .unwrap()
        .success());
}
