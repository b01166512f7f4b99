//! A session (the whole run as `crackle run` does it) whose observer fails ends at that step
//! with everything kept: the error names the step and the directory, the tables hold the run
//! up to that step, and its checkpoint continues the run to the very tables of a run that
//! never failed.

use std::path::Path;

use crackle::Error;
use crackle::compression::{Compression, NoObserver, Observer};
use crackle::engine::BeamBreak;
use crackle::experiment::prepare;
use crackle::session::{
    Outcome, SessionOptions, checkpoint_config, checkpoint_path, compress, read_checkpoint, restore,
};

use crate::common::temp_dir;
use crate::compression_experiment::{tiny_config, tiny_packing};

/// Fails at step `.0`.
struct FailAt(u64);

impl Observer for FailAt {
    fn step(&mut self, run: &Compression, _: &[BeamBreak]) -> Result<(), Error> {
        if run.step_count() == self.0 {
            Err(Error::Setup("the observer gives up".into()))
        } else {
            Ok(())
        }
    }
}

fn options() -> SessionOptions {
    SessionOptions {
        elastic_check: false,
        ..Default::default()
    }
}

fn session(c: Compression, out: &Path, observer: &mut dyn Observer) -> Result<Outcome, Error> {
    compress(
        tiny_packing(),
        c,
        out,
        None,
        &options(),
        &mut crackle::progress::Silent,
        observer,
    )
}

/// The run's files other than its settings and checkpoint, by name, with `summary.json`'s
/// wall time taken out.
fn files(dir: &Path) -> Vec<(String, String)> {
    let mut out: Vec<(String, String)> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|x| x == "csv" || x == "json"))
        .map(|p| {
            let name = p.file_name().unwrap().to_string_lossy().into_owned();
            let mut text = std::fs::read_to_string(&p).unwrap();
            if name == "summary.json" {
                text = text
                    .lines()
                    .filter(|l| !l.contains("\"wall_secs\""))
                    .collect::<Vec<_>>()
                    .join("\n");
            }
            (name, text)
        })
        .collect();
    out.sort();
    out
}

#[test]
fn an_observer_error_stops_the_run_with_its_tables_and_a_checkpoint_that_resumes_it() {
    let config = tiny_config(1);
    let whole = temp_dir("session-whole");
    let done = session(
        prepare(tiny_packing(), &config).unwrap(),
        &whole,
        &mut NoObserver,
    )
    .unwrap();
    let steps = done.result.record.steps;
    // On the curve's grid (`record_every = 10`), late enough for beams to have broken.
    let fail_at = (steps * 9 / 10) / 10 * 10;
    assert!(done.result.record.breaks.iter().any(|b| b.step < fail_at));

    let failed = temp_dir("session-failed");
    let err = session(
        prepare(tiny_packing(), &config).unwrap(),
        &failed,
        &mut FailAt(fail_at),
    )
    .unwrap_err();
    let message = err.to_string();
    assert!(matches!(err, Error::Stopped(_)), "{message}");
    assert!(
        message.contains(&format!("step {fail_at}"))
            && message.contains("the observer gives up")
            && message.contains(&failed.display().to_string()),
        "{message}"
    );
    // The tables end at the failed step, its row included.
    let curve = std::fs::read_to_string(failed.join("stress_strain.csv")).unwrap();
    let last = curve.lines().last().unwrap();
    assert_eq!(last.split(',').next().unwrap(), fail_at.to_string());
    let broken = std::fs::read_to_string(failed.join("breaks.csv")).unwrap();
    let before = done
        .result
        .record
        .breaks
        .iter()
        .filter(|b| b.step <= fail_at)
        .count();
    assert_eq!(broken.lines().count(), 1 + before);

    // The checkpoint goes on to the tables of the run that never failed.
    let ckpt = read_checkpoint(&checkpoint_path(&failed)).unwrap();
    assert_eq!(ckpt.state.engine.step, fail_at);
    let resumed_config = checkpoint_config(&ckpt, &checkpoint_path(&failed), Some(1)).unwrap();
    assert_eq!(resumed_config, config);
    let (_, c) = restore(ckpt, &resumed_config).unwrap();
    session(c, &failed, &mut NoObserver).unwrap();
    assert!(!checkpoint_path(&failed).exists());
    let (a, b) = (files(&whole), files(&failed));
    assert_eq!(
        a.iter().map(|f| &f.0).collect::<Vec<_>>(),
        b.iter().map(|f| &f.0).collect::<Vec<_>>()
    );
    for ((name, x), (_, y)) in a.iter().zip(&b) {
        assert!(x == y, "{name} differs after the resume");
    }
    let _ = std::fs::remove_dir_all(&whole);
    let _ = std::fs::remove_dir_all(&failed);
}
