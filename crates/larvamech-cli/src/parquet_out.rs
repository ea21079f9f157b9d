//! The sweep table as Parquet (`runs.parquet`), for pandas and polars users.
//!
//! Column types follow the values: `run`, `steps` and `movements` as 64-bit integers, `status`
//! as text, `diverged` as a boolean, every other column as a 64-bit float (an empty field is
//! null), except a swept parameter whose values are not all numbers, which stays text.

use crate::output::OutDir;
use arrow_array::{ArrayRef, BooleanArray, Float64Array, Int64Array, RecordBatch, StringArray};
use arrow_schema::{DataType, Field, Schema};
use miette::{IntoDiagnostic, Result};
use std::sync::Arc;

/// Writes `rows` under `header` as `runs.parquet` in `dir`.
pub fn write_runs(dir: &OutDir, header: &[String], rows: &[Vec<String>]) -> Result<()> {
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
            _ if cells
                .iter()
                .all(|v| v.is_empty() || v.parse::<f64>().is_ok()) =>
            {
                (
                    DataType::Float64,
                    Arc::new(Float64Array::from(
                        cells
                            .iter()
                            .map(|v| v.parse::<f64>().ok())
                            .collect::<Vec<_>>(),
                    )),
                )
            }
            _ => (DataType::Utf8, Arc::new(StringArray::from(cells.clone()))),
        };
        fields.push(Field::new(name, dtype, true));
        columns.push(array);
    }
    let schema = Arc::new(Schema::new(fields));
    let batch = RecordBatch::try_new(schema.clone(), columns).into_diagnostic()?;
    dir.write_atomic("runs.parquet", |f| {
        let mut writer = parquet::arrow::ArrowWriter::try_new(f, schema, None).into_diagnostic()?;
        writer.write(&batch).into_diagnostic()?;
        writer.close().into_diagnostic()?;
        Ok(())
    })?;
    Ok(())
}
