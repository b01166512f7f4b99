//! Files: the packing table and its metadata (`packing.rs`), the run's tables and their
//! readers (`tables.rs`), the exports to LAMMPS and VTK (`export.rs`), the run's settings and
//! JSON reports. Every file is written to a temporary name beside its destination and renamed
//! into place when complete, so an interrupted or failed write never leaves half a file, and
//! never replaces an earlier result with one.

use std::fs;
use std::io::Write;
use std::path::{Path, PathBuf};

use crate::error::{Error, Result};

mod export;
mod packing;
mod rows;
mod tables;

pub use export::{lammps_data, vtk_polydata};
pub use packing::{PACKING_HEADER, PackingMeta, packing_csv, read_packing, write_packing};
pub use rows::Num;
pub use tables::*;

pub(crate) fn io_err(path: &Path, e: impl std::fmt::Display) -> Error {
    Error::Io {
        path: path.to_path_buf(),
        message: e.to_string(),
    }
}

/// Reads the JSON file `path` as a `T`; `what` names what it should be, for the error
/// ("not {what}: …"). Every JSON file crackle reads back goes through here.
pub fn read_json<T: serde::de::DeserializeOwned>(path: &Path, what: &str) -> Result<T> {
    let text = fs::read_to_string(path).map_err(|e| io_err(path, format!("cannot read: {e}")))?;
    parse_json(path, &text, what)
}

/// [`read_json`], or `None` where `path` does not exist.
pub fn read_json_if_exists<T: serde::de::DeserializeOwned>(
    path: &Path,
    what: &str,
) -> Result<Option<T>> {
    match fs::read_to_string(path) {
        Ok(text) => parse_json(path, &text, what).map(Some),
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(None),
        Err(e) => Err(io_err(path, format!("cannot read: {e}"))),
    }
}

fn parse_json<T: serde::de::DeserializeOwned>(path: &Path, text: &str, what: &str) -> Result<T> {
    serde_json::from_str(text).map_err(|e| Error::Format {
        path: path.to_path_buf(),
        message: format!("not {what}: {e}"),
    })
}

/// Creates `dir` (and its parents) if needed and checks that files can be written in it.
pub fn prepare_out_dir(dir: &Path) -> Result<()> {
    fs::create_dir_all(dir).map_err(|e| io_err(dir, format!("cannot create directory: {e}")))?;
    let probe = dir.join(".crackle-write-test");
    fs::write(&probe, b"").map_err(|e| io_err(dir, format!("directory is not writable: {e}")))?;
    let _ = fs::remove_file(&probe);
    Ok(())
}

/// Writes `bytes` to `path` through a temporary file and a rename.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<()> {
    write_atomic_with(path, |w| w.write_all(bytes))
}

/// [`write_atomic`] of what `write` writes, as it writes it (through a buffer): a large file
/// needs no copy of itself in memory.
pub fn write_atomic_with(
    path: &Path,
    write: impl FnOnce(&mut dyn Write) -> std::io::Result<()>,
) -> Result<()> {
    let tmp = temp_name(path);
    let result = (|| {
        let mut f = std::io::BufWriter::new(fs::File::create(&tmp)?);
        write(&mut f)?;
        let f = f.into_inner().map_err(|e| e.into_error())?;
        f.sync_all()?;
        fs::rename(&tmp, path)
    })();
    result.map_err(|e| {
        let _ = fs::remove_file(&tmp);
        io_err(path, format!("cannot write: {e}"))
    })
}

fn temp_name(path: &Path) -> PathBuf {
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    path.with_file_name(format!(".{name}.tmp-{}", std::process::id()))
}

/// The run's resolved settings in its directory: every parameter, as `crackle config`
/// prints them (what `crackle analyze` and `crackle versus-paper` read back).
pub const CONFIG_FILE: &str = "config.toml";

/// Writes `config` as `dir/config.toml`.
pub fn write_config(dir: &Path, config: &crate::Config) -> Result<()> {
    write_atomic(&dir.join(CONFIG_FILE), config.to_toml().as_bytes())
}

/// Reads a configuration written by [`write_config`] (laid over its preset, validated).
pub fn read_config(path: &Path) -> Result<crate::Config> {
    let text = fs::read_to_string(path).map_err(|e| io_err(path, format!("cannot read: {e}")))?;
    Ok(crate::Config::resolve(
        Some((&path.display().to_string(), &text)),
        &crate::Overrides::default(),
    )?)
}

/// Writes `value` as pretty JSON (NaN as `null`) to `path`, atomically.
pub fn write_json<T: serde::Serialize>(path: &Path, value: &T) -> Result<()> {
    let json = serde_json::to_string_pretty(value).expect("crackle's reports serialise");
    write_atomic(path, format!("{json}\n").as_bytes())
}
