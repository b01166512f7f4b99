//! `crackle run`: sample → bonds → compression → analysis in one go (or from a saved sample),
//! writing the tables, `summary.json`, the implicit elastic check `elastic_check.json` and the
//! recording into one directory.

use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::Result;
use clap::Args;
use crackle::Config;
use crackle::compression::{Compression, NoObserver};
use crackle::experiment::Summary;
use crackle::implicit::{ExplicitProbe, ImplicitCheck};
use crackle::io::{prepare_out_dir, read_packing, write_json, write_run};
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
    /// The recording stream with every sink asked for, or `None` if there is none.
    pub(super) fn open(&self, dir: &Path) -> Result<Option<rerun::RecordingStream>> {
        use rerun::sink::{FileSink, GrpcSink, LogSink};
        let mut sinks: Vec<Box<dyn LogSink>> = Vec::new();
        if !self.no_recording {
            let path = self.save.clone().unwrap_or_else(|| dir.join("run.rrd"));
            let sink = FileSink::new(&path).map_err(|e| crackle::Error::Io {
                path: path.clone(),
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
    /// Output directory (created if missing).
    #[arg(long, value_name = "DIR", default_value = "out/run")]
    out: PathBuf,
    #[command(flatten)]
    sinks: SinkArgs,
    /// Particle frames in the recording over a run to `compression.max_strain`.
    #[arg(long, default_value_t = 300)]
    frames: u64,
    /// Skip the implicit elastic check (DIR/elastic_check.json; see `crackle check-elastic`).
    #[arg(long)]
    no_elastic_check: bool,
    /// No progress output.
    #[arg(long, short)]
    quiet: bool,
}

pub fn run(args: RunArgs) -> Result<()> {
    let config = args.common.resolve()?;
    let existed = args.out.exists();
    prepare_out_dir(&args.out)?;
    let started = Instant::now();
    let mut reporter = Reporter::new(args.quiet);
    let packing = match &args.sample {
        Some(dir) => read_packing(dir)?,
        None => sediment(&config, &mut reporter).0,
    };
    let compression = match crackle::experiment::prepare(&packing, &config) {
        Ok(c) => c,
        Err(e) => {
            // Bad input leaves nothing behind: not even the directory made for it.
            if !existed {
                let _ = std::fs::remove_dir(&args.out);
            }
            return Err(e.into());
        }
    };
    let options = RunOptions {
        frames: args.frames,
        elastic_check: !args.no_elastic_check,
        quiet: args.quiet,
        label: "run".into(),
    };
    let rec = args.sinks.open(&args.out)?;
    let s = compress(
        &config,
        &packing,
        compression,
        &args.out,
        rec,
        &options,
        &mut reporter,
    )?;
    if !args.quiet {
        eprintln!(
            "run: {} steps, peak {:.2} MPa at ε = {:.5}, E = {:.2} GPa, {} beams broken in {} bursts (largest {}), {} fragments; {:.1} s -> {}",
            s.steps,
            s.peak_stress_pa * 1e-6,
            s.peak_strain,
            s.youngs_modulus_pa * 1e-9,
            s.broken_beams,
            s.bursts,
            s.largest_burst,
            s.fragments,
            started.elapsed().as_secs_f64(),
            args.out.display()
        );
    }
    Ok(())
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
}

/// Compresses `packing` (set up as `compression`) with `config`: the implicit check, the
/// recording to `rec` with the default blueprint, the run, and every table, `summary.json`
/// and `elastic_check.json` into `out`.
pub(super) fn compress(
    config: &Config,
    packing: &Packing,
    compression: Compression,
    out: &Path,
    rec: Option<rerun::RecordingStream>,
    options: &RunOptions,
    reporter: &mut dyn Progress,
) -> Result<Summary> {
    let label = &options.label;
    if !options.quiet {
        eprintln!(
            "{label}: {} grains, {} beams, dt = {:.3e} s, top layer at {:.3} m/s",
            packing.len(),
            compression.engine.net.len(),
            compression.engine.dt,
            compression.v0
        );
    }
    let mut c = compression;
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
    let mut telemetry = match rec {
        None => None,
        Some(rec) => {
            crackle::telemetry::blueprint::send_default(&rec)?;
            Some(Telemetry::new(rec, &c, options.frames, config)?)
        }
    };
    if let (Some(t), Some(check)) = (telemetry.as_mut(), &implicit) {
        t.log_implicit(&c, check)?;
    }
    let mut no_observer = NoObserver;
    let observer: &mut dyn crackle::compression::Observer = match telemetry.as_mut() {
        Some(t) => t,
        None => &mut no_observer,
    };
    let (result, check) = match &implicit {
        Some(k) => {
            let mut probe = ExplicitProbe::new(observer, k.check_strain, false);
            let r = crackle::experiment::run(&mut c, packing, config, reporter, &mut probe);
            let check = k
                .compare(&c, &r.record.curve, &probe)
                .with_curve_modulus(r.summary.youngs_modulus_pa);
            (r, Some((check, probe.at_check)))
        }
        None => (
            crackle::experiment::run(&mut c, packing, config, reporter, observer),
            None,
        ),
    };
    write_run(out, &result, &c)?;
    if let Some((check, at_check)) = &check {
        write_json(&out.join("elastic_check.json"), check)?;
        if let Some(t) = &telemetry {
            t.log_elastic_check(&c, check, at_check.as_ref())?;
        }
    }
    if let Some(t) = telemetry.as_mut() {
        t.finish(&c, &result)?;
    }
    Ok(result.summary)
}
