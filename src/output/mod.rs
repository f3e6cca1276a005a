//! Every file format trackdet reads or writes: column tables to CSV, Parquet and XLSX, text
//! (TOML, JSON) files, and measured-profile input. All writes are atomic: the data go to a
//! temporary file in the target directory, which is renamed over the target only when complete,
//! so a killed run never leaves a half-written file that looks finished.
//!
//! This is the only module that touches polars. It knows tables and files, not physics.

mod loads;
mod profiles;
mod table;

pub use loads::{LoadColumns, read_loads};
pub use profiles::{profile_table, read_profile, read_tabulated, resolve_psd, welch_table};
pub use table::{
    Column, ParquetStream, ROW_GROUP_ROWS, Sheet, Table, csv_table, default_format, parquet_rows,
    read_parquet_rows, read_table, read_table_with_text, write_table, write_workbook,
};

use std::fs;
use std::io::Write;
use std::path::{Path, PathBuf};

use crate::error::{Error, Result};

/// The temporary sibling a file is written to before its final rename: `.NAME.PID.tmp`.
fn temporary_path(path: &Path) -> PathBuf {
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_else(|| "output".into());
    let mut temporary = path.to_path_buf();
    temporary.set_file_name(format!(".{name}.{}.tmp", std::process::id()));
    temporary
}

/// The file a temporary of `temporary_path` was going to become (`.NAME.PID.tmp` -> `NAME`),
/// or `None` when `file_name` is not such a temporary.
pub fn temporary_target(file_name: &str) -> Option<&str> {
    let inner = file_name.strip_prefix('.')?.strip_suffix(".tmp")?;
    let (name, pid) = inner.rsplit_once('.')?;
    (!name.is_empty() && !pid.is_empty() && pid.bytes().all(|b| b.is_ascii_digit())).then_some(name)
}

/// Lower-case hexadecimal text of bytes (digests in manifests and fingerprints).
pub fn hex(bytes: &[u8]) -> String {
    bytes.iter().map(|b| format!("{b:02x}")).collect()
}

/// Writes a file atomically: `write` fills a temporary file next to `path`, which is synced and
/// renamed over `path`. On error the temporary file is removed and `path` is untouched.
pub fn write_atomic(path: &Path, write: impl FnOnce(&mut fs::File) -> Result<()>) -> Result<()> {
    if let Some(parent) = path.parent().filter(|p| !p.as_os_str().is_empty()) {
        fs::create_dir_all(parent).map_err(|e| Error::io(parent, e))?;
    }
    let temporary = temporary_path(path);
    let result = (|| {
        let mut file = fs::File::create(&temporary).map_err(|e| Error::io(&temporary, e))?;
        write(&mut file)?;
        file.flush().map_err(|e| Error::io(&temporary, e))?;
        file.sync_all().map_err(|e| Error::io(&temporary, e))?;
        drop(file);
        fs::rename(&temporary, path).map_err(|e| Error::io(path, e))
    })();
    if result.is_err() {
        let _ = fs::remove_file(&temporary);
    }
    result
}

/// Writes a binary file (e.g. an image) atomically.
pub fn write_bytes(path: &Path, bytes: &[u8]) -> Result<()> {
    write_atomic(path, |file| {
        file.write_all(bytes).map_err(|e| Error::io(path, e))
    })
}

/// Writes a text file atomically.
pub fn write_text(path: &Path, text: &str) -> Result<()> {
    write_atomic(path, |file| {
        file.write_all(text.as_bytes())
            .map_err(|e| Error::io(path, e))
    })
}

/// Reads a whole text file, naming the file on error.
pub fn read_text(path: &Path) -> Result<String> {
    fs::read_to_string(path).map_err(|e| Error::io(path, e))
}
