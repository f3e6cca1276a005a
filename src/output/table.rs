//! Column tables and their file formats. A `Table` is plain Rust data (named, typed columns);
//! polars is used only to encode and decode Parquet, and rust_xlsxwriter for XLSX. CSV is read
//! by hand so that a bad cell is reported by file, line and column.

use std::fs;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};

use polars::io::parquet::write::BatchedWriter;
use polars::prelude::{
    DataFrame, DataType, NamedFrom, ParquetCompression, ParquetReader, ParquetWriter, SerReader,
    Series,
};

use super::{temporary_path, write_atomic};
use crate::error::{Error, Result};

/// One typed column.
#[derive(Debug, Clone, PartialEq)]
pub enum Column {
    /// Floating-point values (NaN for a missing cell).
    F64(Vec<f64>),
    /// Integers.
    I64(Vec<i64>),
    /// Booleans.
    Bool(Vec<bool>),
    /// Text.
    Str(Vec<String>),
}

impl Column {
    /// Number of rows.
    pub fn len(&self) -> usize {
        match self {
            Column::F64(v) => v.len(),
            Column::I64(v) => v.len(),
            Column::Bool(v) => v.len(),
            Column::Str(v) => v.len(),
        }
    }

    /// True when the column has no rows.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    fn cell_text(&self, row: usize) -> String {
        match self {
            Column::F64(v) => format_float(v[row]),
            Column::I64(v) => v[row].to_string(),
            Column::Bool(v) => v[row].to_string(),
            Column::Str(v) => quote_csv(&v[row]),
        }
    }
}

/// Shortest text that reads back to the same f64.
fn format_float(value: f64) -> String {
    if value.is_finite() {
        format!("{value:?}")
    } else {
        String::new()
    }
}

fn quote_csv(text: &str) -> String {
    if text.contains([',', '"', '\n']) {
        format!("\"{}\"", text.replace('"', "\"\""))
    } else {
        text.to_string()
    }
}

/// Named columns of equal length.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Table {
    names: Vec<String>,
    columns: Vec<Column>,
}

impl Table {
    /// An empty table.
    pub fn new() -> Self {
        Table::default()
    }

    /// Adds a column (builder form).
    pub fn with(mut self, name: impl Into<String>, column: Column) -> Self {
        self.push(name, column);
        self
    }

    /// Adds a column. Panics if its length differs from the existing columns: that is a
    /// programming error, not an input error.
    pub fn push(&mut self, name: impl Into<String>, column: Column) {
        let name = name.into();
        if let Some(first) = self.columns.first() {
            assert_eq!(
                first.len(),
                column.len(),
                "column {name} has a different length"
            );
        }
        self.names.push(name);
        self.columns.push(column);
    }

    /// Appends the columns of `other` (same number of rows).
    pub fn append(&mut self, other: Table) {
        for (name, column) in other.names.into_iter().zip(other.columns) {
            self.push(name, column);
        }
    }

    /// Number of rows.
    pub fn rows(&self) -> usize {
        self.columns.first().map_or(0, Column::len)
    }

    /// Column names in order.
    pub fn names(&self) -> &[String] {
        &self.names
    }

    /// Columns in order.
    pub fn columns(&self) -> &[Column] {
        &self.columns
    }

    /// The column called `name`.
    pub fn get(&self, name: &str) -> Option<&Column> {
        self.names
            .iter()
            .position(|n| n == name)
            .map(|i| &self.columns[i])
    }

    /// The f64 column called `name`, if it exists with that type.
    pub fn f64s(&self, name: &str) -> Option<&[f64]> {
        match self.get(name) {
            Some(Column::F64(values)) => Some(values),
            _ => None,
        }
    }

    /// The rows at `indices`, in that order.
    pub fn select_rows(&self, indices: &[usize]) -> Table {
        let mut table = Table::new();
        for (name, column) in self.names.iter().zip(&self.columns) {
            let picked = match column {
                Column::F64(v) => Column::F64(indices.iter().map(|&i| v[i]).collect()),
                Column::I64(v) => Column::I64(indices.iter().map(|&i| v[i]).collect()),
                Column::Bool(v) => Column::Bool(indices.iter().map(|&i| v[i]).collect()),
                Column::Str(v) => Column::Str(indices.iter().map(|&i| v[i].clone()).collect()),
            };
            table.push(name.clone(), picked);
        }
        table
    }

    /// Rows `start..end` (clamped to the table).
    pub fn slice(&self, start: usize, end: usize) -> Table {
        let end = end.min(self.rows());
        let start = start.min(end);
        let mut table = Table::new();
        for (name, column) in self.names.iter().zip(&self.columns) {
            let picked = match column {
                Column::F64(v) => Column::F64(v[start..end].to_vec()),
                Column::I64(v) => Column::I64(v[start..end].to_vec()),
                Column::Bool(v) => Column::Bool(v[start..end].to_vec()),
                Column::Str(v) => Column::Str(v[start..end].to_vec()),
            };
            table.push(name.clone(), picked);
        }
        table
    }

    /// Appends the rows of `other`, which must have the same columns.
    pub fn extend(&mut self, other: &Table) -> Result<()> {
        if self.names != other.names {
            return Err(Error::Format(format!(
                "tables to join differ in their columns ({} vs {})",
                self.names.join(","),
                other.names.join(",")
            )));
        }
        for (name, (a, b)) in self
            .names
            .iter()
            .zip(self.columns.iter_mut().zip(&other.columns))
        {
            match (a, b) {
                (Column::F64(a), Column::F64(b)) => a.extend_from_slice(b),
                (Column::I64(a), Column::I64(b)) => a.extend_from_slice(b),
                (Column::Bool(a), Column::Bool(b)) => a.extend_from_slice(b),
                (Column::Str(a), Column::Str(b)) => a.extend_from_slice(b),
                _ => {
                    return Err(Error::Format(format!(
                        "tables to join differ in the type of column {name}"
                    )));
                }
            }
        }
        Ok(())
    }

    /// Tables with the same columns, one after the other. `template` gives the columns when
    /// `tables` is empty.
    pub fn concat(tables: &[Table], template: &Table) -> Result<Table> {
        let first = tables.first().unwrap_or(template);
        let mut out = Table::new();
        for (c, name) in first.names.iter().enumerate() {
            let mut column = match &first.columns[c] {
                Column::F64(_) => Column::F64(Vec::new()),
                Column::I64(_) => Column::I64(Vec::new()),
                Column::Bool(_) => Column::Bool(Vec::new()),
                Column::Str(_) => Column::Str(Vec::new()),
            };
            for table in tables {
                if table.names.get(c) != Some(name) {
                    return Err(Error::Format(format!(
                        "tables to join differ in column {c} ({name})"
                    )));
                }
                match (&mut column, &table.columns[c]) {
                    (Column::F64(a), Column::F64(b)) => a.extend_from_slice(b),
                    (Column::I64(a), Column::I64(b)) => a.extend_from_slice(b),
                    (Column::Bool(a), Column::Bool(b)) => a.extend_from_slice(b),
                    (Column::Str(a), Column::Str(b)) => a.extend_from_slice(b),
                    _ => {
                        return Err(Error::Format(format!(
                            "tables to join differ in the type of column {name}"
                        )));
                    }
                }
            }
            out.push(name.clone(), column);
        }
        Ok(out)
    }

    /// The i64 column called `name`, if it exists with that type.
    pub fn i64s(&self, name: &str) -> Option<&[i64]> {
        match self.get(name) {
            Some(Column::I64(values)) => Some(values),
            _ => None,
        }
    }

    /// The string column called `name`, if it exists with that type.
    pub fn strs(&self, name: &str) -> Option<&[String]> {
        match self.get(name) {
            Some(Column::Str(values)) => Some(values),
            _ => None,
        }
    }

    fn to_frame(&self) -> Result<DataFrame> {
        let series: Vec<polars::prelude::Column> = self
            .names
            .iter()
            .zip(&self.columns)
            .map(|(name, column)| {
                let name = name.as_str().into();
                match column {
                    Column::F64(v) => Series::new(name, v),
                    Column::I64(v) => Series::new(name, v),
                    Column::Bool(v) => Series::new(name, v),
                    Column::Str(v) => Series::new(name, v),
                }
                .into()
            })
            .collect();
        DataFrame::new(self.rows(), series).map_err(|e| Error::Format(e.to_string()))
    }

    fn from_frame(frame: &DataFrame, path: &Path) -> Result<Table> {
        let mut table = Table::new();
        for column in frame.columns() {
            let name = column.name().to_string();
            let unsupported = |e: polars::prelude::PolarsError| {
                Error::Format(format!("{}: column {name}: {e}", path.display()))
            };
            let series = column.as_materialized_series();
            let data = match series.dtype() {
                DataType::Float64 | DataType::Float32 => {
                    let cast = series.cast(&DataType::Float64).map_err(unsupported)?;
                    Column::F64(
                        cast.f64()
                            .map_err(unsupported)?
                            .iter()
                            .map(|v| v.unwrap_or(f64::NAN))
                            .collect(),
                    )
                }
                DataType::Boolean => Column::Bool(
                    series
                        .bool()
                        .map_err(unsupported)?
                        .iter()
                        .map(|v| v.unwrap_or(false))
                        .collect(),
                ),
                DataType::String => Column::Str(
                    series
                        .str()
                        .map_err(unsupported)?
                        .iter()
                        .map(|v| v.unwrap_or_default().to_string())
                        .collect(),
                ),
                dtype if dtype.is_integer() => {
                    let cast = series.cast(&DataType::Int64).map_err(unsupported)?;
                    Column::I64(
                        cast.i64()
                            .map_err(unsupported)?
                            .iter()
                            .map(|v| v.unwrap_or_default())
                            .collect(),
                    )
                }
                other => {
                    return Err(Error::Format(format!(
                        "{}: column {name} has unsupported type {other}",
                        path.display()
                    )));
                }
            };
            table.push(name, data);
        }
        Ok(table)
    }
}

/// File formats a table can be written to, chosen by extension.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Format {
    Csv,
    Parquet,
    Xlsx,
}

fn format_of(path: &Path) -> Result<Format> {
    let extension = path
        .extension()
        .map(|e| e.to_string_lossy().to_ascii_lowercase());
    match extension.as_deref() {
        Some("csv") => Ok(Format::Csv),
        Some("parquet") | Some("pq") => Ok(Format::Parquet),
        Some("xlsx") => Ok(Format::Xlsx),
        _ => Err(Error::input(format!(
            "{}: unknown file type; use a .csv, .parquet or .xlsx extension",
            path.display()
        ))),
    }
}

/// Writes `table` to `path` as CSV, Parquet or XLSX (by extension), atomically.
/// Parquet is written uncompressed-statistics-free with zstd, single-threaded, so that the same
/// table always gives the same bytes.
pub fn write_table(path: &Path, table: &Table) -> Result<()> {
    let format = format_of(path)?;
    write_atomic(path, |file| match format {
        Format::Csv => write_csv(file, table).map_err(|e| Error::io(path, e)),
        Format::Parquet => {
            let mut frame = table.to_frame()?;
            ParquetWriter::new(file)
                .with_compression(ParquetCompression::Zstd(None))
                .set_parallel(false)
                .finish(&mut frame)
                .map(|_| ())
                .map_err(|e| Error::Format(format!("{}: {e}", path.display())))
        }
        Format::Xlsx => write_xlsx(file, table, path),
    })
}

/// Rows per Parquet row group: polars' default, so that a table of fewer rows gives the same
/// bytes streamed through `ParquetStream` as written at once by `write_table`.
pub const ROW_GROUP_ROWS: usize = 512 * 512;

/// A Parquet file written a table at a time (same options as `write_table`): rows are cut into
/// row groups of `ROW_GROUP_ROWS` (the last one shorter), so the bytes depend only on the rows
/// in order, never on how they were pushed, and memory holds at most one row group. The file
/// appears under its name only at `finish`; dropped unfinished, it leaves nothing.
pub struct ParquetStream {
    path: PathBuf,
    temporary: PathBuf,
    writer: Option<BatchedWriter<fs::File>>,
    pending: Table,
}

impl ParquetStream {
    /// Starts `path` (a .parquet file) with the columns of `template`.
    pub fn create(path: &Path, template: &Table) -> Result<ParquetStream> {
        if format_of(path)? != Format::Parquet {
            return Err(Error::Format(format!(
                "{}: streamed tables are Parquet",
                path.display()
            )));
        }
        if let Some(parent) = path.parent().filter(|p| !p.as_os_str().is_empty()) {
            fs::create_dir_all(parent).map_err(|e| Error::io(parent, e))?;
        }
        let temporary = temporary_path(path);
        let file = fs::File::create(&temporary).map_err(|e| Error::io(&temporary, e))?;
        let frame = template.slice(0, 0).to_frame()?;
        let writer = ParquetWriter::new(file)
            .with_compression(ParquetCompression::Zstd(None))
            .set_parallel(false)
            .batched(frame.schema())
            .map_err(|e| Error::Format(format!("{}: {e}", path.display())))?;
        Ok(ParquetStream {
            path: path.to_path_buf(),
            temporary,
            writer: Some(writer),
            pending: template.slice(0, 0),
        })
    }

    /// Appends the rows of `table` (the template's columns).
    pub fn push(&mut self, table: &Table) -> Result<()> {
        self.pending
            .extend(table)
            .map_err(|e| Error::Format(format!("{}: {e}", self.path.display())))?;
        while self.pending.rows() >= ROW_GROUP_ROWS {
            let group = self.pending.slice(0, ROW_GROUP_ROWS);
            self.pending = self.pending.slice(ROW_GROUP_ROWS, usize::MAX);
            self.write_group(&group)?;
        }
        Ok(())
    }

    fn write_group(&mut self, group: &Table) -> Result<()> {
        let frame = group.to_frame()?;
        let writer = self.writer.as_mut().expect("an unfinished stream");
        writer
            .write_batch(&frame)
            .map_err(|e| Error::Format(format!("{}: {e}", self.path.display())))
    }

    /// Writes the last row group and the footer, and renames the file into place.
    pub fn finish(mut self) -> Result<()> {
        let rest = std::mem::take(&mut self.pending);
        if rest.rows() > 0 {
            self.write_group(&rest)?;
        }
        let writer = self.writer.take().expect("an unfinished stream");
        writer
            .finish()
            .map_err(|e| Error::Format(format!("{}: {e}", self.path.display())))?;
        drop(writer);
        let file = fs::OpenOptions::new()
            .write(true)
            .open(&self.temporary)
            .map_err(|e| Error::io(&self.temporary, e))?;
        file.sync_all().map_err(|e| Error::io(&self.temporary, e))?;
        fs::rename(&self.temporary, &self.path).map_err(|e| Error::io(&self.path, e))
    }
}

impl Drop for ParquetStream {
    fn drop(&mut self) {
        if self.writer.is_some() {
            self.writer = None;
            let _ = fs::remove_file(&self.temporary);
        }
    }
}

/// Rows `start..start + len` of a Parquet file, only the columns named (all when `None`).
pub fn read_parquet_rows(
    path: &Path,
    columns: Option<&[&str]>,
    start: usize,
    len: usize,
) -> Result<Table> {
    let file = fs::File::open(path).map_err(|e| Error::io(path, e))?;
    let frame = ParquetReader::new(file)
        .with_columns(columns.map(|c| c.iter().map(|n| n.to_string()).collect()))
        .with_slice(Some((start, len)))
        .finish()
        .map_err(|e| Error::Format(format!("{}: {e}", path.display())))?;
    Table::from_frame(&frame, path)
}

/// The number of rows of a Parquet file (from its footer).
pub fn parquet_rows(path: &Path) -> Result<usize> {
    let file = fs::File::open(path).map_err(|e| Error::io(path, e))?;
    ParquetReader::new(file)
        .num_rows()
        .map_err(|e| Error::Format(format!("{}: {e}", path.display())))
}

fn write_csv(file: &mut fs::File, table: &Table) -> std::io::Result<()> {
    let mut out = BufWriter::new(file);
    let header: Vec<String> = table.names.iter().map(|n| quote_csv(n)).collect();
    writeln!(out, "{}", header.join(","))?;
    for row in 0..table.rows() {
        for (i, column) in table.columns.iter().enumerate() {
            if i > 0 {
                out.write_all(b",")?;
            }
            out.write_all(column.cell_text(row).as_bytes())?;
        }
        out.write_all(b"\n")?;
    }
    out.flush()
}

fn write_xlsx(file: &mut fs::File, table: &Table, path: &Path) -> Result<()> {
    let sheet = Sheet {
        name: "Sheet1",
        table,
        format: default_format,
    };
    let bytes = workbook_bytes(&[sheet], path)?;
    file.write_all(&bytes).map_err(|e| Error::io(path, e))
}

/// One worksheet of a workbook: a table under a frozen header row of its column names.
/// `format` gives the Excel number format of a numeric column from its name (None: the
/// default for its type).
pub struct Sheet<'a> {
    /// Sheet name.
    pub name: &'a str,
    /// The table on the sheet.
    pub table: &'a Table,
    /// Excel number format of a numeric column, by column name.
    pub format: fn(&str) -> Option<&'static str>,
}

/// No special number formats: reals with up to 6 significant decimals, whole numbers as such.
pub fn default_format(_column: &str) -> Option<&'static str> {
    None
}

/// Writes a workbook with one sheet per table, atomically: values only (no formulas), header
/// row bold and frozen, an autofilter, number formats per column.
pub fn write_workbook(path: &Path, sheets: &[Sheet]) -> Result<()> {
    let bytes = workbook_bytes(sheets, path)?;
    write_atomic(path, |file| {
        file.write_all(&bytes).map_err(|e| Error::io(path, e))
    })
}

fn workbook_bytes(sheets: &[Sheet], path: &Path) -> Result<Vec<u8>> {
    use rust_xlsxwriter::{Format, Workbook};
    const MAX_ROWS: usize = 1_048_575;
    let xlsx_error =
        |e: rust_xlsxwriter::XlsxError| Error::Format(format!("{}: {e}", path.display()));
    let mut workbook = Workbook::new();
    let header = Format::new().set_bold();
    for spec in sheets {
        let table = spec.table;
        if table.rows() > MAX_ROWS {
            return Err(Error::input(format!(
                "{}: sheet {}: {} rows do not fit in a spreadsheet (at most {MAX_ROWS}); write .csv or .parquet",
                path.display(),
                spec.name,
                table.rows()
            )));
        }
        let sheet = workbook.add_worksheet();
        sheet.set_name(spec.name).map_err(xlsx_error)?;
        for (c, (name, column)) in table.names.iter().zip(&table.columns).enumerate() {
            let c = c as u16;
            sheet
                .write_string_with_format(0, c, name, &header)
                .map_err(xlsx_error)?;
            sheet
                .set_column_width(c, (name.len() as f64 + 2.0).clamp(8.0, 40.0))
                .map_err(xlsx_error)?;
            let code = (spec.format)(name).unwrap_or(match column {
                Column::I64(_) => "0",
                _ => "0.000###",
            });
            let number = Format::new().set_num_format(code);
            write_column(sheet, c, column, &number).map_err(xlsx_error)?;
        }
        if !table.names.is_empty() {
            sheet.set_freeze_panes(1, 0).map_err(xlsx_error)?;
            sheet
                .autofilter(0, 0, table.rows() as u32, table.names.len() as u16 - 1)
                .map_err(xlsx_error)?;
        }
    }
    workbook.save_to_buffer().map_err(xlsx_error)
}

fn write_column(
    sheet: &mut rust_xlsxwriter::Worksheet,
    c: u16,
    column: &Column,
    number: &rust_xlsxwriter::Format,
) -> std::result::Result<(), rust_xlsxwriter::XlsxError> {
    for row in 0..column.len() {
        let r = (row + 1) as u32;
        match column {
            Column::F64(v) if v[row].is_finite() => {
                sheet.write_number_with_format(r, c, v[row], number)?;
            }
            Column::F64(_) => {}
            Column::I64(v) => {
                sheet.write_number_with_format(r, c, v[row] as f64, number)?;
            }
            Column::Bool(v) => {
                sheet.write_boolean(r, c, v[row])?;
            }
            Column::Str(v) => {
                sheet.write_string(r, c, &v[row])?;
            }
        };
    }
    Ok(())
}

/// Reads a table from a Parquet file (any supported column types) or a CSV file (numeric
/// columns only; a cell that is not a number is an error naming line and column; an empty
/// cell reads as NaN so the caller can say what is missing).
pub fn read_table(path: &Path) -> Result<Table> {
    read_table_with_text(path, &[])
}

/// [`read_table`] with the CSV columns named in `text` kept as text (cells trimmed, quotes
/// removed): asset tables carry names beside numbers. Parquet columns keep their own types.
pub fn read_table_with_text(path: &Path, text: &[&str]) -> Result<Table> {
    match format_of(path)? {
        Format::Parquet => {
            let file = fs::File::open(path).map_err(|e| Error::io(path, e))?;
            let frame = ParquetReader::new(file)
                .finish()
                .map_err(|e| Error::Format(format!("{}: {e}", path.display())))?;
            Table::from_frame(&frame, path)
        }
        Format::Csv => read_csv(path, text),
        Format::Xlsx => Err(Error::input(format!(
            "{}: reading spreadsheets is not supported; export the sheet as .csv",
            path.display()
        ))),
    }
}

fn read_csv(path: &Path, text_columns: &[&str]) -> Result<Table> {
    let text = fs::read_to_string(path).map_err(|e| Error::io(path, e))?;
    csv_table(&text, &path.display().to_string(), text_columns)
}

/// A CSV text as [`read_table_with_text`] reads a file, by the `csv` crate (RFC 4180 quoting,
/// so the quoted cells `write_table` writes read back): `#` comment lines and blank lines
/// skipped, cells trimmed, the `text_columns` kept as text and the others numeric; `source`
/// names it in messages (an embedded table has no path).
pub fn csv_table(text: &str, source: &str, text_columns: &[&str]) -> Result<Table> {
    let mut reader = csv::ReaderBuilder::new()
        .has_headers(false)
        .comment(Some(b'#'))
        .trim(csv::Trim::All)
        .flexible(true)
        .from_reader(text.as_bytes());
    let unreadable = |e: csv::Error| Error::input(format!("{source}: {e}"));
    // Whitespace-only lines read as one empty cell: skipped like blank lines.
    let mut records = reader
        .records()
        .filter(|r| !r.as_ref().is_ok_and(|r| r.iter().all(str::is_empty)));
    let header = records
        .next()
        .transpose()
        .map_err(unreadable)?
        .ok_or_else(|| Error::input(format!("{source}: the file is empty")))?;
    let names: Vec<String> = header.iter().map(str::to_string).collect();
    let is_text: Vec<bool> = names
        .iter()
        .map(|n| text_columns.contains(&n.as_str()))
        .collect();
    let mut columns: Vec<Vec<f64>> = vec![Vec::new(); names.len()];
    let mut texts: Vec<Vec<String>> = vec![Vec::new(); names.len()];
    for record in records {
        let record = record.map_err(unreadable)?;
        let line = record.position().map_or(0, csv::Position::line);
        if record.len() != names.len() {
            return Err(Error::input(format!(
                "{source}: line {line} has {} fields, the header has {}",
                record.len(),
                names.len()
            )));
        }
        for (c, cell) in record.iter().enumerate() {
            if is_text[c] {
                texts[c].push(cell.to_string());
                continue;
            }
            let value = if cell.is_empty() {
                f64::NAN
            } else {
                cell.parse::<f64>().map_err(|_| {
                    Error::input(format!(
                        "{source}: line {line}, column {}: '{cell}' is not a number",
                        names[c],
                    ))
                })?
            };
            columns[c].push(value);
        }
    }
    let mut table = Table::new();
    for ((name, values), (text, is_text)) in names
        .into_iter()
        .zip(columns)
        .zip(texts.into_iter().zip(is_text))
    {
        table.push(
            name,
            if is_text {
                Column::Str(text)
            } else {
                Column::F64(values)
            },
        );
    }
    Ok(table)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sample() -> Table {
        Table::new()
            .with("x_m", Column::F64(vec![0.0, 0.1, 0.2]))
            .with("section", Column::I64(vec![1, 2, 3]))
            .with("tamped", Column::Bool(vec![true, false, true]))
            .with(
                "policy",
                Column::Str(vec!["a".into(), "b,c".into(), "d".into()]),
            )
    }

    #[test]
    fn parquet_round_trip_is_exact_and_deterministic() {
        let dir = tempfile::tempdir().unwrap();
        let a = dir.path().join("a.parquet");
        let b = dir.path().join("b.parquet");
        write_table(&a, &sample()).unwrap();
        write_table(&b, &sample()).unwrap();
        assert_eq!(fs::read(&a).unwrap(), fs::read(&b).unwrap());
        assert_eq!(read_table(&a).unwrap(), sample());
    }

    fn numbered(rows: usize) -> Table {
        Table::new()
            .with("row", Column::I64((0..rows as i64).collect()))
            .with(
                "half",
                Column::F64((0..rows).map(|r| r as f64 * 0.5).collect()),
            )
            .with("odd", Column::Bool((0..rows).map(|r| r % 2 == 1).collect()))
    }

    fn streamed(path: &Path, table: &Table, cuts: &[usize]) -> Vec<u8> {
        let mut stream = ParquetStream::create(path, table).unwrap();
        let mut start = 0;
        for &end in cuts.iter().chain([&table.rows()]) {
            stream.push(&table.slice(start, end)).unwrap();
            start = end;
        }
        stream.finish().unwrap();
        fs::read(path).unwrap()
    }

    #[test]
    fn streamed_parquet_depends_only_on_the_rows() {
        let dir = tempfile::tempdir().unwrap();
        let at = |name: &str| dir.path().join(name);
        // Under one row group: the same bytes as writing the table at once.
        let small = numbered(1000);
        write_table(&at("whole.parquet"), &small).unwrap();
        let pieces = streamed(&at("pieces.parquet"), &small, &[0, 1, 17, 500]);
        assert_eq!(pieces, fs::read(at("whole.parquet")).unwrap());
        // Across row groups: the cut points do not matter, and the rows read back.
        let large = numbered(ROW_GROUP_ROWS + 1234);
        let one = streamed(&at("one.parquet"), &large, &[]);
        let many = streamed(
            &at("many.parquet"),
            &large,
            &[3, ROW_GROUP_ROWS - 1, ROW_GROUP_ROWS + 5],
        );
        assert_eq!(one, many);
        assert_eq!(parquet_rows(&at("one.parquet")).unwrap(), large.rows());
        let tail =
            read_parquet_rows(&at("one.parquet"), Some(&["row"]), ROW_GROUP_ROWS - 2, 4).unwrap();
        let expected = ROW_GROUP_ROWS as i64 - 2;
        assert_eq!(
            tail.i64s("row"),
            Some(&[expected, expected + 1, expected + 2, expected + 3][..])
        );
        // Unfinished, it leaves nothing behind.
        drop(ParquetStream::create(&at("dropped.parquet"), &small).unwrap());
        let left: Vec<_> = fs::read_dir(dir.path())
            .unwrap()
            .flatten()
            .map(|e| e.file_name())
            .collect();
        assert!(
            !left.iter().any(|n| n.to_string_lossy().contains("dropped")),
            "{left:?}"
        );
    }

    #[test]
    fn csv_reports_bad_cells_by_line_and_column() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("p.csv");
        fs::write(&path, "x_m,vertical_mm\n0,1\n0.1,abc\n").unwrap();
        let message = read_table(&path).unwrap_err().to_string();
        assert!(
            message.contains("line 3") && message.contains("vertical_mm"),
            "{message}"
        );
    }

    #[test]
    fn csv_reads_back_the_quoted_cells_it_writes() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("q.csv");
        let table = Table::new()
            .with("x_m", Column::F64(vec![0.0, 0.5]))
            .with("depth, mm \"D1\"", Column::F64(vec![1.25, f64::NAN]));
        write_table(&path, &table).unwrap();
        let text = fs::read_to_string(&path).unwrap();
        assert!(text.starts_with("x_m,\"depth, mm \"\"D1\"\"\"\n"), "{text}");
        let read = read_table(&path).unwrap();
        assert_eq!(read.names(), table.names());
        assert_eq!(read.f64s("x_m").unwrap(), [0.0, 0.5]);
        let depth = read.f64s("depth, mm \"D1\"").unwrap();
        assert!(depth[0] == 1.25 && depth[1].is_nan(), "{depth:?}");
        // Quoted numbers, comments and blank lines, and the line of a bad cell.
        fs::write(
            &path,
            "# a profile\nx_m,\"a,b\"\n\n\"0.1\", 2\n  \n0.2,\"3,5\"\n",
        )
        .unwrap();
        let message = read_table(&path).unwrap_err().to_string();
        assert!(
            message.contains("line 6")
                && message.contains("column a,b")
                && message.contains("'3,5'"),
            "{message}"
        );
    }

    #[test]
    fn unknown_extension_is_an_input_error() {
        let error = write_table(Path::new("/tmp/x.dat"), &sample()).unwrap_err();
        assert!(error.to_string().contains(".parquet"));
    }
}
