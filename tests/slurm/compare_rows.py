"""Exit 0 iff two sets of skidlab output directories hold the same rows, bit for bit, apart
from the wall-time column.  Usage: compare_rows.py DIR_A --vs DIR_B [DIR_B2 ...]"""
import glob
import os
import sys

import pyarrow as pa
import pyarrow.parquet as pq


def load(dirs):
    files = sorted(f for d in dirs for f in glob.glob(os.path.join(d, "runs", "part-*.parquet")))
    t = pa.concat_tables([pq.read_table(f) for f in files]).drop(["wall_time_s"])
    # Category columns: compare values, not each file's dictionary order.
    cols = [c.cast(c.type.value_type) if pa.types.is_dictionary(c.type) else c for c in t.columns]
    t = pa.table(cols, names=t.column_names)
    return t.sort_by("run_id")


def main():
    i = sys.argv.index("--vs")
    a, b = load(sys.argv[1:i]), load(sys.argv[i + 1 :])
    if a.schema != b.schema:
        sys.exit(f"schemas differ:\n{a.schema}\nvs\n{b.schema}")
    if a.num_rows != b.num_rows:
        sys.exit(f"row counts differ: {a.num_rows} vs {b.num_rows}")
    for name in a.column_names:
        x, y = a[name].combine_chunks(), b[name].combine_chunks()
        if pa.types.is_floating(x.type):
            # Compare the bits, so NaN == NaN and -0.0 != 0.0.
            x = x.view(pa.uint64()) if hasattr(x, "view") else x
            y = y.view(pa.uint64()) if hasattr(y, "view") else y
        if not x.equals(y):
            sys.exit(f"column {name} differs")
    print(f"identical: {a.num_rows} rows × {a.num_columns} columns (wall_time_s aside)")


if __name__ == "__main__":
    main()
