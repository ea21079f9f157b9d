//! The sweep table as Parquet (`runs.parquet`), for pandas and polars users.
//!
//! Column types are fixed by the column, never guessed from the cells (so that no value, not
//! even a damaged resumed one, can change a column's type): `run`, `steps`, `events` and
//! `movements` as 64-bit integers, `status` as text, `diverged` as a boolean, a swept parameter
//! whose values are not all numbers as text, every other column as a 64-bit float (an empty
//! field is null).

use crate::output::OutDir;
use arrow_array::{ArrayRef, BooleanArray, Float64Array, Int64Array, RecordBatch, StringArray};
use arrow_schema::{DataType, Field, Schema};
use miette::{IntoDiagnostic, Result};
use std::sync::Arc;

/// Writes `rows` under `header` as `runs.parquet` in `dir`; `text_axes[i]` tells whether the
/// `i`-th swept column (after `run`) holds text.
pub fn write_runs(
    dir: &OutDir,
    header: &[String],
    text_axes: &[bool],
    rows: &[Vec<String>],
) -> Result<()> {
    let mut fields = Vec::with_capacity(header.len());
    let mut columns: Vec<ArrayRef> = Vec::with_capacity(header.len());
    for (c, name) in header.iter().enumerate() {
        let cells: Vec<&str> = rows.iter().map(|r| r[c].as_str()).collect();
        let (dtype, array): (DataType, ArrayRef) = match name.as_str() {
            "run" | "steps" | "events" | "movements" => (
                DataType::Int64,
                Arc::new(Int64Array::from(
                    cells
                        .iter()
                        .map(|v| v.parse::<i64>().ok())
                        .collect::<Vec<_>>(),
                )),
            ),
            "status" => (DataType::Utf8, Arc::new(StringArray::from(cells.clone()))),
            "diverged" => (
                DataType::Boolean,
                Arc::new(BooleanArray::from(
                    cells.iter().map(|v| *v == "true").collect::<Vec<_>>(),
                )),
            ),
            _ if !(1..=text_axes.len()).contains(&c) || !text_axes[c - 1] => (
                DataType::Float64,
                Arc::new(Float64Array::from(
                    cells
                        .iter()
                        .map(|v| v.parse::<f64>().ok())
                        .collect::<Vec<_>>(),
                )),
            ),
            _ => (DataType::Utf8, Arc::new(StringArray::from(cells.clone()))),
        };
        fields.push(Field::new(name, dtype, true));
        columns.push(array);
    }
    let schema = Arc::new(Schema::new(fields));
    let batch = RecordBatch::try_new(schema.clone(), columns).into_diagnostic()?;
    dir.write_atomic_always("runs.parquet", |f| {
        let mut writer = parquet::arrow::ArrowWriter::try_new(f, schema, None).into_diagnostic()?;
        writer.write(&batch).into_diagnostic()?;
        writer.close().into_diagnostic()?;
        Ok(())
    })?;
    Ok(())
}
