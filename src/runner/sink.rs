//! Parquet writing.

use arrow_array::RecordBatch;
use parquet::arrow::ArrowWriter;
use parquet::basic::{Compression, ZstdLevel};
use parquet::errors::ParquetError;
use parquet::file::properties::WriterProperties;

/// The writer properties every skidlab Parquet file uses: zstd level 3.
pub fn writer_properties() -> WriterProperties {
    WriterProperties::builder()
        .set_compression(Compression::ZSTD(
            ZstdLevel::try_new(3).expect("3 is a valid zstd level"),
        ))
        .build()
}

/// Write one batch as a whole Parquet file to `out`.
pub fn write_single_batch<W: std::io::Write + Send>(
    out: W,
    batch: &RecordBatch,
) -> Result<(), ParquetError> {
    let mut w = ArrowWriter::try_new(out, batch.schema(), Some(writer_properties()))?;
    w.write(batch)?;
    w.close()?;
    Ok(())
}
