//! A run's output directory: which files make a run, and how a new run reaches its directory
//! without touching what was there before it has finished.
//!
//! A run writes into a staging directory beside its target (`DIR.partial`, or
//! `DIR.partial.2`, … when that is taken) and its files are moved into `DIR` only once it has
//! finished, or been interrupted with a checkpoint. A run that fails, diverges or runs out of
//! space leaves `DIR` exactly as it was and its partial output in the staging directory. A
//! directory that already holds a run (any of [`RUN_FILES`]) is replaced only when asked
//! (`--force`); the replaced run's files are all removed, so that no file of the old run is
//! left beside the new one (an old `run.rrd` beside the tables of a run without a recording).
//! The staging directory keeps a note of its target, so that `crackle run --resume` of a run
//! killed while staging still ends in the directory that was asked for.

use std::fs;
use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};

/// Every file `crackle run` writes into its directory (docs/outputs.md), besides the
/// recordings of resumed parts, `run.from-STEP.rrd`.
pub const RUN_FILES: [&str; 15] = [
    "config.toml",
    "stress_strain.csv",
    "breaks.csv",
    "bursts.csv",
    "fragments.csv",
    "grains.csv",
    "grains_end.csv",
    "windows.csv",
    "strain_bins.csv",
    "correlation.csv",
    "burst_series.csv",
    "summary.json",
    "elastic_check.json",
    "checkpoint.bin",
    "run.rrd",
];

/// The checkpoint's name in a run directory.
pub const CHECKPOINT: &str = "checkpoint.bin";

/// The note a staging directory keeps of its target.
const NOTE: &str = "staging.json";

/// What a staging directory's note says.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct Staging {
    /// The directory the run is for (absolute).
    pub target: PathBuf,
    /// Whether the run may replace a run already in `target`.
    pub force: bool,
}

fn io_err(path: &Path, e: impl std::fmt::Display) -> Error {
    Error::Io {
        path: path.to_path_buf(),
        message: e.to_string(),
    }
}

/// Whether `name` is one of the files a run writes.
fn is_run_file(name: &str) -> bool {
    RUN_FILES.contains(&name)
        || (name.starts_with("run.from-") && name.ends_with(".rrd"))
        || name == NOTE
}

/// The run files in `dir` (none if it does not exist), sorted by name.
pub fn run_files_in(dir: &Path) -> Result<Vec<PathBuf>> {
    let entries = match fs::read_dir(dir) {
        Ok(e) => e,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(Vec::new()),
        Err(e) => return Err(io_err(dir, format!("cannot read the directory: {e}"))),
    };
    let mut files = Vec::new();
    for entry in entries {
        let entry = entry.map_err(|e| io_err(dir, format!("cannot read the directory: {e}")))?;
        if entry.file_name().to_str().is_some_and(is_run_file) {
            files.push(entry.path());
        }
    }
    files.sort();
    Ok(files)
}

/// Refuses a new run into `dir` when it holds one and `force` is not given: the message says
/// what it holds and which flag would go on.
pub fn check_target(dir: &Path, force: bool) -> Result<()> {
    if force {
        return Ok(());
    }
    let files = run_files_in(dir)?;
    if files.iter().any(|f| f.ends_with(CHECKPOINT)) {
        return Err(Error::Setup(format!(
            "{} holds an interrupted run ({CHECKPOINT}): continue it with `crackle run --resume \
             {}`, or pass --force to replace it",
            dir.display(),
            dir.display()
        )));
    }
    if !files.is_empty() {
        let mut names: Vec<String> = files
            .iter()
            .take(3)
            .map(|f| {
                f.file_name()
                    .unwrap_or_default()
                    .to_string_lossy()
                    .into_owned()
            })
            .collect();
        if files.len() > 3 {
            names.push("…".into());
        }
        return Err(Error::Setup(format!(
            "{} already holds a run ({}): pass --force to replace it, or choose another --out",
            dir.display(),
            names.join(", ")
        )));
    }
    Ok(())
}

/// `dir` as an absolute path, whether or not it exists yet.
fn absolute(dir: &Path) -> Result<PathBuf> {
    let abs = std::path::absolute(dir).map_err(|e| io_err(dir, format!("bad path: {e}")))?;
    // Resolve `.` and `..` so that the staging directory is a true sibling.
    let mut clean = PathBuf::new();
    for part in abs.components() {
        match part {
            std::path::Component::ParentDir => {
                clean.pop();
            }
            std::path::Component::CurDir => {}
            other => clean.push(other),
        }
    }
    Ok(clean)
}

/// Makes the staging directory of a run for `target` (the first free of `TARGET.partial`,
/// `TARGET.partial.2`, …, beside it, so that the final moves are renames on one file system)
/// and leaves its note in it.
pub fn make_staging(target: &Path, force: bool) -> Result<PathBuf> {
    let target = absolute(target)?;
    let (Some(parent), Some(name)) = (target.parent(), target.file_name()) else {
        return Err(io_err(&target, "not a directory a run can be written to"));
    };
    fs::create_dir_all(parent)
        .map_err(|e| io_err(parent, format!("cannot create directory: {e}")))?;
    let name = name.to_string_lossy();
    for k in 1..10_000 {
        let stage = match k {
            1 => parent.join(format!("{name}.partial")),
            k => parent.join(format!("{name}.partial.{k}")),
        };
        match fs::create_dir(&stage) {
            Ok(()) => {
                let note = Staging {
                    target: target.clone(),
                    force,
                };
                let json = serde_json::to_string_pretty(&note).expect("the note serialises");
                crate::io::write_atomic(&stage.join(NOTE), format!("{json}\n").as_bytes())?;
                return Ok(stage);
            }
            Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => continue,
            Err(e) => return Err(io_err(&stage, format!("cannot create directory: {e}"))),
        }
    }
    Err(io_err(
        parent,
        format!("too many staging directories {name}.partial.*: remove the old ones"),
    ))
}

/// The note of `dir` if it is a staging directory.
pub fn staging_of(dir: &Path) -> Result<Option<Staging>> {
    crate::io::read_json_if_exists(&dir.join(NOTE), "a staging note")
}

/// Moves the finished run in `stage` into its target: the target's old run files are removed
/// (only if the note allows it; the target is checked again, in case another run finished
/// there meanwhile), the staged files renamed into it, and the staging directory removed.
/// Files of the target that are not run files (a sample's `packing.csv`, say) stay.
pub fn promote(stage: &Path) -> Result<PathBuf> {
    let note = staging_of(stage)?.ok_or_else(|| io_err(stage, "not a staging directory"))?;
    let target = &note.target;
    check_target(target, note.force).map_err(|e| {
        Error::Setup(format!(
            "{e}; the new run stays in {} (move it by hand)",
            stage.display()
        ))
    })?;
    fs::create_dir_all(target)
        .map_err(|e| io_err(target, format!("cannot create directory: {e}")))?;
    for old in run_files_in(target)? {
        fs::remove_file(&old).map_err(|e| io_err(&old, format!("cannot replace: {e}")))?;
    }
    let entries = fs::read_dir(stage)
        .map_err(|e| io_err(stage, format!("cannot read the directory: {e}")))?;
    for entry in entries {
        let entry = entry.map_err(|e| io_err(stage, format!("cannot read the directory: {e}")))?;
        let name = entry.file_name();
        if name == NOTE {
            continue;
        }
        let to = target.join(&name);
        fs::rename(entry.path(), &to)
            .map_err(|e| io_err(&to, format!("cannot move into place: {e}")))?;
    }
    fs::remove_file(stage.join(NOTE))
        .map_err(|e| io_err(stage, format!("cannot clean up: {e}")))?;
    fs::remove_dir(stage).map_err(|e| io_err(stage, format!("cannot clean up: {e}")))?;
    Ok(target.clone())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn scratch(name: &str) -> PathBuf {
        let d = std::env::temp_dir().join(format!("crackle-outdir-{name}-{}", std::process::id()));
        let _ = fs::remove_dir_all(&d);
        fs::create_dir_all(&d).unwrap();
        d
    }

    #[test]
    fn a_held_run_is_refused_without_force_and_replaced_whole_with_it() {
        let d = scratch("replace");
        let out = d.join("out");
        fs::create_dir_all(&out).unwrap();
        fs::write(out.join("summary.json"), "old").unwrap();
        fs::write(out.join("run.rrd"), "old recording").unwrap();
        fs::write(out.join("packing.csv"), "a sample").unwrap();
        let err = check_target(&out, false).unwrap_err().to_string();
        assert!(
            err.contains("--force") && err.contains("summary.json"),
            "{err}"
        );
        check_target(&out, true).unwrap();

        let stage = make_staging(&out, true).unwrap();
        assert_eq!(stage, absolute(&d).unwrap().join("out.partial"));
        fs::write(stage.join("summary.json"), "new").unwrap();
        promote(&stage).unwrap();
        assert_eq!(fs::read_to_string(out.join("summary.json")).unwrap(), "new");
        assert!(
            !out.join("run.rrd").exists(),
            "no old file beside the new run"
        );
        assert_eq!(
            fs::read_to_string(out.join("packing.csv")).unwrap(),
            "a sample"
        );
        assert!(!stage.exists());
    }

    #[test]
    fn a_checkpoint_points_to_resume_and_a_second_stage_gets_its_own_name() {
        let d = scratch("checkpoint");
        let out = d.join("out");
        fs::create_dir_all(&out).unwrap();
        fs::write(out.join(CHECKPOINT), "ckpt").unwrap();
        let err = check_target(&out, false).unwrap_err().to_string();
        assert!(err.contains("--resume") && err.contains("--force"), "{err}");

        let first = make_staging(&d.join("fresh"), false).unwrap();
        let second = make_staging(&d.join("fresh"), false).unwrap();
        assert!(first.ends_with("fresh.partial"));
        assert!(second.ends_with("fresh.partial.2"));
        // The first finishes; the second may not replace it without --force.
        fs::write(first.join("summary.json"), "first").unwrap();
        fs::write(second.join("summary.json"), "second").unwrap();
        promote(&first).unwrap();
        let err = promote(&second).unwrap_err().to_string();
        assert!(err.contains("stays in"), "{err}");
        let fresh = d.join("fresh");
        assert_eq!(
            fs::read_to_string(fresh.join("summary.json")).unwrap(),
            "first"
        );
        assert_eq!(
            fs::read_to_string(second.join("summary.json")).unwrap(),
            "second"
        );
    }

    #[test]
    fn the_note_reads_back_and_ordinary_directories_have_none() {
        let d = scratch("note");
        let stage = make_staging(&d.join("a/../b"), true).unwrap();
        let note = staging_of(&stage).unwrap().unwrap();
        assert_eq!(note.target, absolute(&d).unwrap().join("b"));
        assert!(note.force);
        assert_eq!(staging_of(&d).unwrap(), None);
    }
}
