//! Parquet tables from columns: the column kinds LeRobot's tables use
//! (int64, float32, float64, strings, lists of strings, fixed-size float32
//! lists and nested float64 lists), written atomically with snappy.

use std::collections::HashMap;
use std::path::Path;
use std::sync::Arc;

use arrow_array::builder::{Float64Builder, ListBuilder, StringBuilder};
use arrow_array::{
    ArrayRef, FixedSizeListArray, Float32Array, Float64Array, Int64Array, RecordBatch, StringArray,
};
use arrow_schema::{DataType, Field, Schema};
use parquet::arrow::ArrowWriter;
use parquet::basic::Compression;
use parquet::file::properties::WriterProperties;

use crate::io::atomic::{WriteError, write_atomically};

/// A table being built, column by column.
#[derive(Default)]
pub struct Table {
    fields: Vec<Field>,
    columns: Vec<ArrayRef>,
    metadata: HashMap<String, String>,
}

impl Table {
    /// An empty table.
    pub fn new() -> Self {
        Self::default()
    }

    fn push(&mut self, name: &str, column: ArrayRef) {
        self.fields
            .push(Field::new(name, column.data_type().clone(), false));
        self.columns.push(column);
    }

    /// An int64 column.
    pub fn int64(&mut self, name: &str, values: Vec<i64>) {
        self.push(name, Arc::new(Int64Array::from(values)));
    }

    /// A float32 column.
    pub fn float32(&mut self, name: &str, values: Vec<f32>) {
        self.push(name, Arc::new(Float32Array::from(values)));
    }

    /// A float64 column.
    pub fn float64(&mut self, name: &str, values: Vec<f64>) {
        self.push(name, Arc::new(Float64Array::from(values)));
    }

    /// A string column.
    pub fn string(&mut self, name: &str, values: Vec<String>) {
        self.push(name, Arc::new(StringArray::from(values)));
    }

    /// A list<string> column.
    pub fn string_lists(&mut self, name: &str, values: &[Vec<String>]) {
        let mut builder = ListBuilder::new(StringBuilder::new());
        for row in values {
            for s in row {
                builder.values().append_value(s);
            }
            builder.append(true);
        }
        self.push(name, Arc::new(builder.finish()));
    }

    /// A fixed_size_list<float32>[D] column from rows.
    pub fn float32_rows<const D: usize>(&mut self, name: &str, rows: &[[f32; D]]) {
        self.float32_flat_rows(name, rows.as_flattened(), D);
    }

    /// A fixed_size_list<float32>[dim] column from rows stored one after another in `values`.
    pub fn float32_flat_rows(&mut self, name: &str, values: &[f32], dim: usize) {
        let values: Float32Array = values.to_vec().into();
        let item = Arc::new(Field::new("item", DataType::Float32, true));
        let list = FixedSizeListArray::new(item, dim as i32, Arc::new(values), None);
        self.push(name, Arc::new(list));
    }

    /// A list<float64> column.
    pub fn float64_lists(&mut self, name: &str, rows: &[Vec<f64>]) {
        let mut builder = ListBuilder::new(Float64Builder::new());
        for row in rows {
            builder.values().append_slice(row);
            builder.append(true);
        }
        self.push(name, Arc::new(builder.finish()));
    }

    /// A list<int64> column.
    pub fn int64_lists(&mut self, name: &str, rows: &[Vec<i64>]) {
        let mut builder = ListBuilder::new(arrow_array::builder::Int64Builder::new());
        for row in rows {
            builder.values().append_slice(row);
            builder.append(true);
        }
        self.push(name, Arc::new(builder.finish()));
    }

    /// A list<list<list<float64>>> column of `(C, 1, 1)` values, one list of C per row.
    pub fn channel_lists(&mut self, name: &str, rows: &[Vec<f64>]) {
        let mut builder =
            ListBuilder::new(ListBuilder::new(ListBuilder::new(Float64Builder::new())));
        for row in rows {
            for &v in row {
                let middle = builder.values();
                middle.values().values().append_value(v);
                middle.values().append(true);
                middle.append(true);
            }
            builder.append(true);
        }
        self.push(name, Arc::new(builder.finish()));
    }

    /// A key of the schema's metadata (pandas reads `pandas`).
    pub fn metadata(&mut self, key: &str, value: String) {
        self.metadata.insert(key.into(), value);
    }

    /// Writes the table to `path`.
    pub fn write(self, path: &Path) -> Result<(), WriteError> {
        let schema = Arc::new(Schema::new_with_metadata(self.fields, self.metadata));
        let batch =
            RecordBatch::try_new(schema.clone(), self.columns).map_err(|e| WriteError::Encode {
                path: path.into(),
                reason: e.to_string(),
            })?;
        let properties = WriterProperties::builder()
            .set_compression(Compression::SNAPPY)
            .build();
        write_atomically(path, |w| {
            let mut writer =
                ArrowWriter::try_new(w, schema, Some(properties)).map_err(std::io::Error::other)?;
            writer.write(&batch).map_err(std::io::Error::other)?;
            writer.close().map_err(std::io::Error::other)?;
            Ok(())
        })
    }
}
