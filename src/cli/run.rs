//! `crackle run`: sample → bonds → compression → analysis in one go (or from a saved sample),
//! writing the tables, `summary.json`, the implicit elastic check `elastic_check.json` and the
//! recording into one directory.

use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::Result;
use clap::Args;
use crackle::io::{read_packing, write_json};
use crackle::outdir;
use crackle::sample::sediment;
use crackle::session::{
    Outcome, SessionOptions, checkpoint_config, checkpoint_path, compress, read_checkpoint, restore,
};

use super::Common;
use super::progress::Reporter;

/// Where the recording goes: Rerun's usual sink flags, with the file in the run's directory
/// by default.
#[derive(Debug, Args)]
pub struct SinkArgs {
    /// Write the recording to FILE instead of DIR/run.rrd.
    #[arg(long, value_name = "FILE")]
    save: Option<PathBuf>,
    /// Do not write a recording file (`--connect` and `--stdout` still stream).
    #[arg(long)]
    no_recording: bool,
    /// Also stream live to a running Rerun viewer [default URL: rerun+http://127.0.0.1:9876/proxy].
    #[arg(long, value_name = "URL", num_args = 0..=1, default_missing_value = "rerun+http://127.0.0.1:9876/proxy")]
    connect: Option<String>,
    /// Also stream the recording to standard output (to pipe into `rerun -`).
    #[arg(long, short = 'o')]
    stdout: bool,
}

impl SinkArgs {
    /// The recording file asked for: `--save FILE`, else `default`; `None` with
    /// `--no-recording`.
    fn file(&self, default: &Path) -> Option<PathBuf> {
        (!self.no_recording).then(|| self.save.clone().unwrap_or_else(|| default.to_path_buf()))
    }

    /// The recording stream with every sink asked for (the file sink writing to `file`), or
    /// `None` if there is none.
    pub(super) fn open(&self, file: Option<&Path>) -> Result<Option<rerun::RecordingStream>> {
        Ok(crackle::telemetry::open_recording(
            file,
            self.connect.as_deref(),
            self.stdout,
        )?)
    }
}

#[derive(Debug, Args)]
pub struct RunArgs {
    #[command(flatten)]
    common: Common,
    /// Compress the sample saved in DIR (by `crackle sample`) instead of making one.
    #[arg(long, value_name = "DIR")]
    sample: Option<PathBuf>,
    /// Output directory (created if missing; one that holds a run needs --force). Default
    /// `out/run`; with `--resume`, the run's own directory. The run is written beside it, in
    /// DIR.partial, and moved into DIR when it has finished.
    #[arg(long, value_name = "DIR")]
    out: Option<PathBuf>,
    #[command(flatten)]
    sinks: SinkArgs,
    /// Particle frames in the recording over a run to `compression.max_strain`, at most
    /// 100 000. Default 300; with `--resume`, the interrupted run's (kept in its checkpoint),
    /// so that the rest is recorded at the same interval.
    #[arg(long, value_parser = clap::value_parser!(u64).range(0..=100_000))]
    frames: Option<u64>,
    /// Skip the implicit elastic check (DIR/elastic_check.json; see `crackle check-elastic`).
    #[arg(long)]
    no_elastic_check: bool,
    /// Continue the interrupted run in DIR from its checkpoint (DIR/checkpoint.bin); the
    /// settings and the sample come from the checkpoint.
    #[arg(long, value_name = "DIR", conflicts_with_all = ["sample", "preset", "config", "seed"])]
    resume: Option<PathBuf>,
    /// Replace the run already in --out (all of its files, once this run has finished), or
    /// the file of --save.
    #[arg(long)]
    force: bool,
    /// No progress output.
    #[arg(long, short)]
    quiet: bool,
}

pub fn run(args: RunArgs) -> Result<()> {
    if let Some(dir) = &args.resume {
        // A resumed run continues in its own directory; another --out would be ignored.
        if let Some(out) = args.out.as_ref().filter(|o| !same_dir(o, dir)) {
            return Err(crackle::Error::Setup(format!(
                "--resume {} continues the run in {} itself: drop --out {} (or copy the \
                 directory first and resume the copy)",
                dir.display(),
                dir.display(),
                out.display()
            ))
            .into());
        }
        return resume(&args, dir);
    }
    let out = args.out.clone().unwrap_or_else(|| PathBuf::from("out/run"));
    let config = args.common.resolve()?;
    if !args.no_elastic_check {
        crackle::implicit::check_supported(&config.compression)?;
    }
    // Nothing of an earlier run is touched unless asked, and then only once this one is done.
    outdir::check_target(&out, args.force)?;
    let save = args.sinks.save.clone();
    if let Some(file) = save.as_ref().filter(|f| f.exists() && !args.force) {
        return Err(crackle::Error::Setup(format!(
            "--save {}: the file exists: pass --force to replace it, or name another file",
            file.display()
        ))
        .into());
    }
    let started = Instant::now();
    let mut reporter = Reporter::new(args.quiet);
    let packing = match &args.sample {
        Some(dir) => read_packing(dir)?,
        None => sediment(&config, &mut reporter).0,
    };
    // Bad input stops here, before any directory is made for the run.
    let compression = crackle::experiment::prepare(&packing, &config)?;
    let stage = outdir::make_staging(&out, args.force)?;
    let options = session_options(
        args.frames.unwrap_or(crackle::session::DEFAULT_FRAMES),
        !args.no_elastic_check,
        args.quiet,
    );
    // A recording named by --save is written beside its name and renamed with the run.
    let file = args
        .sinks
        .file(&stage.join("run.rrd"))
        .map(|f| match &save {
            Some(_) => partial_name(&f),
            None => f,
        });
    let rec = args.sinks.open(file.as_deref()).inspect_err(|_| {
        // Nothing has run: leave nothing behind.
        let _ = std::fs::remove_dir_all(&stage);
    })?;
    let outcome = compress(
        &packing,
        compression,
        &stage,
        rec,
        &options,
        &mut reporter,
        &mut super::signals::OnSignal::default(),
    )
    .map_err(|e| left_in(e.into(), &stage, &out))?;
    finish(
        &outcome,
        &stage,
        started,
        args.quiet,
        save.as_deref(),
        file.as_deref(),
    )
}

/// How `crackle run` runs a session: its lines prefixed `run:` unless `quiet`, warnings always.
fn session_options(frames: u64, elastic_check: bool, quiet: bool) -> SessionOptions {
    SessionOptions {
        frames,
        elastic_check,
        checkpoints: true,
        note: if quiet {
            |_| {}
        } else {
            |m| eprintln!("run: {m}")
        },
        warn: |m| eprintln!("crackle: warning: {m}"),
    }
}

/// Says, after an error, where the run's partial output is and that `out` was not touched.
fn left_in(e: anyhow::Error, stage: &Path, out: &Path) -> anyhow::Error {
    e.context(format!(
        "the partial output is in {}, {} is as it was",
        stage.display(),
        out.display()
    ))
}

/// `FILE` → `FILE.partial` (where a recording named by --save is written until the run ends).
fn partial_name(file: &Path) -> PathBuf {
    let mut name = file.file_name().unwrap_or_default().to_os_string();
    name.push(".partial");
    file.with_file_name(name)
}

/// After a run staged in `stage`: moves a finished or interrupted run into place (and the
/// --save recording to its name), or leaves a diverged one where it is; says which.
fn finish(
    outcome: &Outcome,
    stage: &Path,
    started: Instant,
    quiet: bool,
    save: Option<&Path>,
    file: Option<&Path>,
) -> Result<()> {
    if let Some(d) = &outcome.divergence {
        let target = outdir::staging_of(stage)?.map(|n| n.target);
        return Err(crackle::Error::Diverged(format!(
            "{d}; the tables up to step {} are in {}{}",
            d.step,
            stage.display(),
            target.map_or(String::new(), |t| format!(", {} is as it was", t.display()))
        ))
        .into());
    }
    if let Some(file) = file {
        // The recording is streamed: a full disk shows only in what reached the file.
        crackle::telemetry::read::Recording::open_complete(file).map_err(|e| {
            let target = outdir::staging_of(stage).ok().flatten().map(|n| n.target);
            anyhow::anyhow!(
                "{e}; the run's output is in {}{}",
                stage.display(),
                target.map_or(String::new(), |t| format!(", {} is as it was", t.display()))
            )
        })?;
    }
    let dir = outdir::promote(stage)?;
    if let (Some(save), Some(file)) = (save, file) {
        std::fs::rename(file, save).map_err(|e| crackle::Error::Io {
            path: save.to_path_buf(),
            message: format!(
                "cannot move the recording into place from {}: {e}",
                file.display()
            ),
        })?;
    }
    if let Some(step) = outcome.interrupted_at {
        return Err(interrupted(step, &dir));
    }
    if !quiet {
        eprintln!(
            "run: {}; {:.1} s -> {}",
            outcome.result.summary.line(),
            started.elapsed().as_secs_f64(),
            dir.display()
        );
    }
    Ok(())
}

/// The error of a run stopped by a signal at `step`, its files and checkpoint in `dir`.
fn interrupted(step: u64, dir: &Path) -> anyhow::Error {
    crackle::Error::Interrupted(format!(
        "interrupted at step {step}: the tables, the recording and {} hold everything so far; \
         continue with `crackle run --resume {}`",
        checkpoint_path(dir).display(),
        dir.display()
    ))
    .into()
}

/// The implicit check of the first part of a resumed run compares its modulus with the curve
/// as far as that part went: set it to the whole curve's, `modulus_pa`.
fn refresh_elastic_check(dir: &Path, modulus_pa: f64) -> Result<()> {
    let path = dir.join("elastic_check.json");
    let Some(mut check) =
        crackle::io::read_json_if_exists::<serde_json::Value>(&path, "valid JSON")?
    else {
        return Ok(());
    };
    if let Some(implicit) = check.get("implicit_modulus_pa").and_then(|v| v.as_f64())
        && let Some(map) = check.as_object_mut()
    {
        map.insert("curve_modulus_pa".into(), modulus_pa.into());
        map.insert(
            "curve_modulus_rel_diff".into(),
            ((modulus_pa - implicit).abs() / implicit).into(),
        );
        write_json(&path, &check)?;
    }
    Ok(())
}

/// Whether `a` and `b` name the same directory (`b` exists; `a` need not).
fn same_dir(a: &Path, b: &Path) -> bool {
    match (a.canonicalize(), b.canonicalize()) {
        (Ok(a), Ok(b)) => a == b,
        _ => a == b,
    }
}

/// `crackle run --resume DIR`: the run of DIR from its checkpoint, to the end.
fn resume(args: &RunArgs, dir: &Path) -> Result<()> {
    let path = checkpoint_path(dir);
    let ckpt = read_checkpoint(&path)?;
    let step = ckpt.state.engine.step;
    let frames = ckpt.frames;
    let config = checkpoint_config(&ckpt, &path, args.common.threads)?;
    let _ = rayon::ThreadPoolBuilder::new()
        .num_threads(config.threads)
        .build_global();
    let started = Instant::now();
    let mut reporter = Reporter::new(args.quiet);
    let (packing, c) = restore(ckpt, &config)?;
    if !args.quiet {
        eprintln!(
            "run: resuming {} at step {step} (strain {:.5}) from {}",
            dir.display(),
            c.strain(),
            path.display()
        );
    }
    // The recording of the rest goes next to the first part, which stays as it was.
    let file = args.sinks.file(&dir.join(format!("run.from-{step}.rrd")));
    if let Some(f) = file.as_ref().filter(|f| f.exists() && !args.force) {
        return Err(crackle::Error::Setup(format!(
            "{}: the file exists: pass --force to replace it, or name another with --save",
            f.display()
        ))
        .into());
    }
    let rec = args.sinks.open(file.as_deref())?;
    // The check needs the run from its start; elastic_check.json of the first part stays.
    // The first part's frame count unless asked otherwise (a checkpoint of version 2 has none).
    let frames = args
        .frames
        .or(frames)
        .unwrap_or(crackle::session::DEFAULT_FRAMES);
    let options = session_options(frames, false, args.quiet);
    let outcome = compress(
        &packing,
        c,
        dir,
        rec,
        &options,
        &mut reporter,
        &mut super::signals::OnSignal::default(),
    )?;
    refresh_elastic_check(dir, outcome.result.summary.youngs_modulus_pa)?;
    if outdir::staging_of(dir)?.is_some() {
        // A run killed while staging: it ends where it was asked to.
        return finish(&outcome, dir, started, args.quiet, None, file.as_deref());
    }
    if let Some(d) = outcome.divergence {
        return Err(crackle::Error::Diverged(d.to_string()).into());
    }
    if let Some(step) = outcome.interrupted_at {
        return Err(interrupted(step, dir));
    }
    if !args.quiet {
        eprintln!(
            "run: {}; {:.1} s -> {}",
            outcome.result.summary.line(),
            started.elapsed().as_secs_f64(),
            dir.display()
        );
    }
    Ok(())
}
