//! `crackle run`: sample → bonds → compression → analysis in one go (or from a saved sample),
//! writing the tables, `summary.json`, the implicit elastic check `elastic_check.json` and the
//! recording into one directory.

use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Instant;

use anyhow::Result;
use clap::Args;
use crackle::Config;
use crackle::compression::{
    Compression, Divergence, NoObserver, Observer, StopReason, StressPoint,
};
use crackle::engine::BeamBreak;
use crackle::experiment::Summary;
use crackle::implicit::{ExplicitProbe, ImplicitCheck};
use crackle::io::{read_packing, write_atomic, write_json, write_run};
use crackle::outdir;
use crackle::progress::Progress;
use crackle::sample::Packing;
use crackle::sample::sediment;
use crackle::telemetry::Telemetry;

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
        use rerun::sink::{FileSink, GrpcSink, LogSink};
        let mut sinks: Vec<Box<dyn LogSink>> = Vec::new();
        if let Some(path) = file {
            let sink = FileSink::new(path).map_err(|e| crackle::Error::Io {
                path: path.to_path_buf(),
                message: format!("cannot start the recording: {e}"),
            })?;
            sinks.push(Box::new(sink));
        }
        if let Some(url) = &self.connect {
            let uri = url.parse().map_err(|e| {
                crackle::Error::Setup(format!("--connect {url}: not a Rerun viewer URL ({e})"))
            })?;
            sinks.push(Box::new(GrpcSink::new(uri)));
        }
        if self.stdout {
            let sink = FileSink::stdout().map_err(|e| crackle::Error::Io {
                path: "<stdout>".into(),
                message: format!("cannot stream the recording: {e}"),
            })?;
            sinks.push(Box::new(sink));
        }
        if sinks.is_empty() {
            return Ok(None);
        }
        let rec = rerun::RecordingStreamBuilder::new(crackle::telemetry::blueprint::APPLICATION_ID)
            .set_sinks(sinks)?;
        Ok(Some(rec))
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
    /// 100 000.
    #[arg(long, default_value_t = 300, value_parser = clap::value_parser!(u64).range(0..=100_000))]
    frames: u64,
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
    let options = RunOptions {
        frames: args.frames,
        elastic_check: !args.no_elastic_check,
        quiet: args.quiet,
        label: "run".into(),
        checkpoints: true,
    };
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
        &config,
        &packing,
        compression,
        &stage,
        rec,
        &options,
        &mut reporter,
    )
    .map_err(|e| left_in(e, &stage, &out))?;
    finish(
        &outcome,
        &stage,
        started,
        args.quiet,
        save.as_deref(),
        file.as_deref(),
    )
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
            outcome.summary.line(),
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

/// How a run handed to [`compress`] ended (its errors apart).
pub(super) struct Outcome {
    /// The run's summary.
    pub summary: Summary,
    /// Where the numerics blew up, if they did (the outputs hold everything before).
    pub divergence: Option<Divergence>,
    /// The step at which a signal stopped it (its checkpoint is written), if one did.
    pub interrupted_at: Option<u64>,
}

/// How [`compress`] runs.
pub(super) struct RunOptions {
    /// Particle frames of the recording.
    pub frames: u64,
    /// Whether to do the implicit elastic check.
    pub elastic_check: bool,
    /// No progress lines.
    pub quiet: bool,
    /// Prefix of the progress lines.
    pub label: String,
    /// Whether to write checkpoints (`compression.checkpoint_every`, and when interrupted by
    /// SIGINT or SIGTERM) to `out/checkpoint.bin`.
    pub checkpoints: bool,
}

/// The checkpoint file of a run directory.
pub(super) fn checkpoint_path(dir: &Path) -> PathBuf {
    dir.join(outdir::CHECKPOINT)
}

/// Writes the checkpoint of `c` (the sample `packing`, settings `config`) to `path`.
fn write_checkpoint(
    path: &Path,
    config: &Config,
    packing: &Packing,
    c: &Compression,
) -> Result<()> {
    let bytes = crackle::checkpoint::encode(&crackle::checkpoint::Checkpoint {
        crackle_version: env!("CARGO_PKG_VERSION").into(),
        config_toml: config.to_toml(),
        packing: packing.clone(),
        state: c.state(),
    });
    write_atomic(path, &bytes)?;
    Ok(())
}

/// Wraps the run's observers: asks the run to stop on SIGINT or SIGTERM and writes the
/// periodic checkpoints.
struct Guard<'a> {
    inner: &'a mut dyn Observer,
    signal: Arc<AtomicBool>,
    checkpoint: Option<(PathBuf, u64)>,
    config: &'a Config,
    packing: &'a Packing,
    failed: bool,
}

impl Observer for Guard<'_> {
    fn step(&mut self, run: &Compression, breaks: &[BeamBreak]) {
        self.inner.step(run, breaks);
    }

    fn record(&mut self, run: &Compression, point: &StressPoint) {
        self.inner.record(run, point);
        // On the recorded steps only, so that the checkpoint holds the whole curve so far.
        if let Some((path, every)) = &self.checkpoint
            && *every > 0
            && run.step_count() > 0
            && run.step_count().is_multiple_of(*every)
            && let Err(e) = write_checkpoint(path, self.config, self.packing, run)
            && !self.failed
        {
            self.failed = true;
            eprintln!("crackle: warning: cannot write the checkpoint: {e:#}");
        }
    }

    fn stop_requested(&mut self) -> bool {
        self.signal.load(Ordering::Relaxed) || self.inner.stop_requested()
    }
}

/// Compresses `packing` (set up as `compression`) with `config`: the implicit check, the
/// recording to `rec` with the default blueprint, the run, and every table, `summary.json`
/// and `elastic_check.json` into `out`. Returns how the run ended: the summary, the
/// diagnostic if the numerics blew up (the outputs then hold everything up to that step), the
/// step of an interruption (the checkpoint then written).
pub(super) fn compress(
    config: &Config,
    packing: &Packing,
    compression: Compression,
    out: &Path,
    rec: Option<rerun::RecordingStream>,
    options: &RunOptions,
    reporter: &mut dyn Progress,
) -> Result<Outcome> {
    let label = &options.label;
    if !options.quiet {
        eprintln!(
            "{label}: {} grains, {} beams, dt = {:.3e} s, top layer at {:.3} m/s",
            packing.len(),
            compression.engine.net().len(),
            compression.engine.dt(),
            compression.schedule.v0
        );
    }
    let mut c = compression;
    crackle::io::write_config(out, config)?;
    let implicit = if options.elastic_check {
        let check = ImplicitCheck::new(&c, config.compression.elastic_check_fraction)?;
        if !options.quiet {
            eprintln!(
                "{label}: implicit check: E = {:.3} GPa, first break predicted at ε = {:.6} ({} unknowns, factorised in {:.2} s)",
                check.solution.modulus_pa * 1e-9,
                check.predicted.map_or(f64::NAN, |p| p.0),
                check.solution.dofs,
                check.solution.factor_secs
            );
        }
        Some(check)
    } else {
        None
    };
    if let Some(k) = &implicit {
        // The implicit side now, so that a run killed outright and resumed from its staging
        // directory still has it; the explicit side replaces it when the run ends.
        let early = crackle::implicit::compare(
            &k.solution,
            k.predicted,
            &[],
            None,
            None,
            k.check_strain,
            c.strain_at(c.schedule.ramp_steps as f64),
        );
        write_json(&out.join("elastic_check.json"), &early)?;
    }
    let mut telemetry = match rec {
        None => None,
        Some(rec) => {
            crackle::telemetry::blueprint::send_default(&rec)
                .map_err(|e| anyhow::anyhow!("cannot send the viewer layout: {e}"))?;
            Some(Telemetry::new(rec, &c, options.frames, config)?)
        }
    };
    if let (Some(t), Some(check)) = (telemetry.as_mut(), &implicit) {
        t.log_implicit(&c, check)?;
    }
    let mut no_observer = NoObserver;
    let inner: &mut dyn crackle::compression::Observer = match telemetry.as_mut() {
        Some(t) => t,
        None => &mut no_observer,
    };
    // From here a signal stops the run at the end of a step, with its checkpoint.
    let graceful = options.checkpoints.then(super::signals::Graceful::begin);
    let signal = graceful
        .as_ref()
        .map_or_else(|| Arc::new(AtomicBool::new(false)), |g| g.flag());
    let mut guard = Guard {
        inner,
        signal,
        checkpoint: options
            .checkpoints
            .then(|| (checkpoint_path(out), config.compression.checkpoint_every)),
        config,
        packing,
        failed: false,
    };
    let observer: &mut dyn crackle::compression::Observer = &mut guard;
    let (result, check) = match &implicit {
        Some(k) => {
            let mut probe = ExplicitProbe::new(observer, k.check_strain, false);
            let r = crackle::experiment::run(&mut c, reporter, &mut probe);
            let check = k
                .compare(&c, &r.record.curve, &probe)
                .with_curve_modulus(r.summary.youngs_modulus_pa);
            (r, Some((check, probe.at_check)))
        }
        None => (crackle::experiment::run(&mut c, reporter, observer), None),
    };
    write_run(out, &result)?;
    let interrupted = result.record.stop == StopReason::Interrupted;
    if options.checkpoints {
        if interrupted {
            write_checkpoint(&checkpoint_path(out), config, packing, &c)?;
        } else {
            // A finished run has nothing to resume.
            let _ = std::fs::remove_file(checkpoint_path(out));
        }
    }
    if let Some((check, at_check)) = &check {
        write_json(&out.join("elastic_check.json"), check)?;
        if let Some(t) = &telemetry {
            t.log_elastic_check(&c, check, at_check.as_ref())?;
        }
    }
    if let Some(t) = telemetry.as_mut() {
        t.finish(&result)?;
    }
    Ok(Outcome {
        summary: result.summary,
        divergence: c.divergence.clone(),
        interrupted_at: (interrupted && options.checkpoints).then(|| c.step_count()),
    })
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
    let bytes = std::fs::read(&path).map_err(|e| crackle::Error::Io {
        path: path.clone(),
        message: format!("cannot read the checkpoint: {e}"),
    })?;
    let ckpt = crackle::checkpoint::decode(&bytes).map_err(|e| crackle::Error::Format {
        path: path.clone(),
        message: e.to_string(),
    })?;
    let config = crackle::Config::resolve(
        Some((&path.display().to_string(), &ckpt.config_toml)),
        &crackle::Overrides {
            threads: args.common.threads,
            ..Default::default()
        },
    )?;
    let _ = rayon::ThreadPoolBuilder::new()
        .num_threads(config.threads)
        .build_global();
    let started = Instant::now();
    let mut reporter = Reporter::new(args.quiet);
    let mut c = crackle::experiment::prepare(&ckpt.packing, &config)?;
    let step = ckpt.state.engine.step;
    c.restore(ckpt.state)?;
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
    let options = RunOptions {
        frames: args.frames,
        // The check needs the run from its start; elastic_check.json of the first part stays.
        elastic_check: false,
        quiet: args.quiet,
        label: "run".into(),
        checkpoints: true,
    };
    let outcome = compress(&config, &ckpt.packing, c, dir, rec, &options, &mut reporter)?;
    refresh_elastic_check(dir, outcome.summary.youngs_modulus_pa)?;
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
            outcome.summary.line(),
            started.elapsed().as_secs_f64(),
            dir.display()
        );
    }
    Ok(())
}
