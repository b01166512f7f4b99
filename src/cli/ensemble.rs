//! `crackle ensemble`: many samples (seeds `S, S+1, …`), one per core, each a full
//! `crackle run` into `DIR/sample-XXXX/`, resumable and shardable; `crackle aggregate`: the
//! paper's pooled statistics of the finished samples (docs/ensembles.md).

use std::path::{Path, PathBuf};
use std::sync::Mutex;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::Instant;

use anyhow::Result;
use clap::Args;
use crackle::Config;
use crackle::ensemble::{Aggregate, Shard, aggregate, members, sample_dir_name};
use crackle::io::{prepare_out_dir, read_sample_data, write_atomic, write_json};
use crackle::progress::Silent;
use crackle::sample::sediment;
use serde::{Deserialize, Serialize};

use super::Common;
use super::progress::Reporter;

#[derive(Debug, Args)]
pub struct EnsembleArgs {
    #[command(flatten)]
    common: Common,
    /// Samples in the ensemble.
    #[arg(long)]
    samples: usize,
    /// Seed of sample 0 (sample k has seed S + k) [default: the configuration's seed, 1].
    #[arg(long, value_name = "S")]
    first_seed: Option<u64>,
    /// Run only every K-th sample, starting at I (I/K, e.g. 0/4; for a cluster's array job).
    #[arg(long, value_name = "I/K")]
    shard: Option<Shard>,
    /// Samples run at once [default: one per core, or --threads].
    #[arg(long)]
    jobs: Option<usize>,
    /// Ensemble directory (created if missing; an existing one is resumed).
    #[arg(long, value_name = "DIR")]
    out: PathBuf,
    /// Do not write each sample's recording.
    #[arg(long)]
    no_recording: bool,
    /// Particle frames in each sample's recording, at most 100 000.
    #[arg(long, default_value_t = 100, value_parser = clap::value_parser!(u64).range(0..=100_000))]
    frames: u64,
    /// Skip the implicit elastic check of each sample.
    #[arg(long)]
    no_elastic_check: bool,
    /// No progress lines.
    #[arg(long, short)]
    quiet: bool,
}

/// `DIR/ensemble.json`: what every sample of the directory shares.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
struct EnsembleFile {
    crackle_version: String,
    first_seed: u64,
    /// The resolved configuration of sample 0 (seed and threads aside), as TOML.
    config: String,
}

/// A sample's completion marker, written after everything else of it.
#[derive(Debug, Clone, Serialize)]
struct Done {
    seed: u64,
    wall_secs: f64,
}

const DONE: &str = "done.json";

/// The configuration every sample shares, as text that does not depend on seed or threads.
fn shared_config(config: &Config) -> String {
    let mut c = config.clone();
    c.seed = 0;
    c.threads = 0;
    c.to_toml()
}

/// Writes `DIR/ensemble.json` for samples from `first_seed` with `config`, or checks that
/// the one there holds the same settings (so that a resumed directory never mixes two).
pub(super) fn claim_ensemble_dir(out: &Path, first_seed: u64, config: &Config) -> Result<()> {
    prepare_out_dir(out)?;
    let manifest = EnsembleFile {
        crackle_version: env!("CARGO_PKG_VERSION").into(),
        first_seed,
        config: shared_config(config),
    };
    let manifest_path = out.join("ensemble.json");
    if manifest_path.exists() {
        let old: EnsembleFile = crackle::io::read_json(&manifest_path, "an ensemble manifest")?;
        // Compared as settings, not as text: a newer crackle that only adds parameters (with
        // their defaults) can resume an ensemble of an older one.
        let old_config = Config::resolve(
            Some((&manifest_path.display().to_string(), &old.config)),
            &crackle::Overrides::default(),
        )
        .map(|c| shared_config(&c));
        if old.first_seed != manifest.first_seed || old_config.ok() != Some(manifest.config.clone())
        {
            return Err(crackle::Error::Setup(format!(
                "{} holds an ensemble with other parameters (first seed {}, or another \
                 configuration); use another --out or the same settings",
                out.display(),
                old.first_seed
            ))
            .into());
        }
    } else {
        write_json(&manifest_path, &manifest)?;
    }
    Ok(())
}

/// How each sample of an ensemble or a sweep is run.
#[derive(Debug, Clone, Copy)]
pub(super) struct SampleOptions {
    /// No recording of the sample.
    pub no_recording: bool,
    /// Particle frames of its recording.
    pub frames: u64,
    /// Skip its implicit elastic check.
    pub no_elastic_check: bool,
    /// No progress lines.
    pub quiet: bool,
}

/// One sample to run: its directory, settings and seed.
#[derive(Debug, Clone)]
pub(super) struct Job {
    /// Its directory (`…/sample-XXXX`).
    pub dir: PathBuf,
    /// Its settings (the seed is set from `seed`).
    pub config: Config,
    /// Its seed.
    pub seed: u64,
    /// How the progress lines name it.
    pub label: String,
}

/// Whether the sample in `dir` is finished.
pub(super) fn is_done(dir: &Path) -> bool {
    dir.join(DONE).exists()
}

/// Runs `todo`, `jobs` at a time, each on a pool of one thread; `total` and `done_before`
/// count the samples of the whole ensemble or sweep for the progress lines.
pub(super) fn run_jobs(
    todo: &[Job],
    jobs: usize,
    options: &SampleOptions,
    total: usize,
    done_before: usize,
) -> Result<()> {
    if !options.no_elastic_check {
        // Before any sample starts: a setting the check cannot solve fails them all alike.
        for job in todo {
            crackle::implicit::check_supported(&job.config.compression)?;
        }
    }
    let started = Instant::now();
    let next = AtomicUsize::new(0);
    let finished = AtomicUsize::new(done_before);
    let failures: Mutex<Vec<String>> = Mutex::new(Vec::new());
    std::thread::scope(|scope| {
        for _ in 0..jobs.clamp(1, todo.len().max(1)) {
            scope.spawn(|| {
                // One sample per core: each worker's sample runs on a pool of one thread.
                let pool = match rayon::ThreadPoolBuilder::new().num_threads(1).build() {
                    Ok(p) => p,
                    Err(e) => {
                        failures.lock().unwrap().push(format!("thread pool: {e}"));
                        return;
                    }
                };
                loop {
                    let i = next.fetch_add(1, Ordering::SeqCst);
                    let Some(job) = todo.get(i) else { break };
                    let t = Instant::now();
                    let outcome = pool.install(|| run_sample(job, options));
                    let done = finished.fetch_add(1, Ordering::SeqCst) + 1;
                    match outcome {
                        Ok(line) => {
                            if !options.quiet {
                                eprintln!(
                                    "{} (seed {}) done in {:.0} s: {line} [{done}/{total}, {:.0} s]",
                                    job.label,
                                    job.seed,
                                    t.elapsed().as_secs_f64(),
                                    started.elapsed().as_secs_f64()
                                );
                            }
                        }
                        Err(e) => {
                            let msg = format!("{} (seed {}): {e:#}", job.label, job.seed);
                            eprintln!("crackle: {msg}");
                            failures.lock().unwrap().push(msg);
                        }
                    }
                }
            });
        }
    });
    let failures = failures.into_inner().unwrap();
    if !failures.is_empty() {
        anyhow::bail!(
            "{} of {} samples failed (first: {}); rerun the same command to retry them",
            failures.len(),
            todo.len(),
            failures[0]
        );
    }
    Ok(())
}

/// Samples run at once: `--jobs`, else one per core (or per `--threads`), at most `todo`.
pub(super) fn parallel_jobs(jobs: Option<usize>, config: &Config, todo: usize) -> usize {
    jobs.unwrap_or(if config.threads == 0 {
        std::thread::available_parallelism().map_or(1, |n| n.get())
    } else {
        config.threads
    })
    .clamp(1, todo.max(1))
}

pub fn run(args: EnsembleArgs) -> Result<()> {
    let config = args.common.resolve()?;
    if args.samples == 0 {
        return Err(
            crackle::Error::Setup("--samples 0: expected at least one sample".into()).into(),
        );
    }
    let first_seed = args.first_seed.unwrap_or(config.seed);
    crackle::ensemble::check_seeds(first_seed, args.samples)?;
    claim_ensemble_dir(&args.out, first_seed, &config)?;
    let all = members(args.samples, first_seed, args.shard);
    let todo: Vec<Job> = all
        .iter()
        .filter(|(k, _)| !is_done(&args.out.join(sample_dir_name(*k))))
        .map(|&(k, seed)| Job {
            dir: args.out.join(sample_dir_name(k)),
            config: config.clone(),
            seed,
            label: format!("ensemble: {}", sample_dir_name(k)),
        })
        .collect();
    let total = all.len();
    let jobs = parallel_jobs(args.jobs, &config, todo.len());
    if !args.quiet {
        eprintln!(
            "ensemble: {} samples in {}{}, {} already done, {} to run, {} at a time",
            total,
            args.out.display(),
            args.shard.map_or(String::new(), |s| format!(
                " (shard {}/{})",
                s.index, s.count
            )),
            total - todo.len(),
            todo.len(),
            jobs
        );
    }
    let started = Instant::now();
    let options = SampleOptions {
        no_recording: args.no_recording,
        frames: args.frames,
        no_elastic_check: args.no_elastic_check,
        quiet: args.quiet,
    };
    run_jobs(&todo, jobs, &options, total, total - todo.len())?;
    if !args.quiet {
        eprintln!(
            "ensemble: {total} samples done in {:.1} s -> {} (pool them with `crackle aggregate {}`)",
            started.elapsed().as_secs_f64(),
            args.out.display(),
            args.out.display()
        );
    }
    Ok(())
}

/// One sample, from scratch (a half-finished directory is cleared first).
fn run_sample(job: &Job, options: &SampleOptions) -> Result<String> {
    let (dir, seed) = (job.dir.as_path(), job.seed);
    let t = Instant::now();
    if dir.exists() {
        std::fs::remove_dir_all(dir).map_err(|e| crackle::Error::Io {
            path: dir.to_path_buf(),
            message: format!("cannot clear the half-finished sample: {e}"),
        })?;
    }
    prepare_out_dir(dir)?;
    let mut config = job.config.clone();
    config.seed = seed;
    config.threads = 1;
    // Progress as lines, each naming the sample: several samples run at once.
    let mut progress: Box<dyn crackle::progress::Progress> = if options.quiet {
        Box::new(Silent)
    } else {
        Box::new(Reporter::lines(format!("{} (seed {seed}) ", job.label)))
    };
    let (packing, report) = sediment(&config, progress.as_mut());
    let stats = crackle::sample::packing_stats(&packing, &config);
    let meta = crackle::io::PackingMeta {
        crackle_version: env!("CARGO_PKG_VERSION"),
        seed,
        preset: config.preset.name(),
        r_min_m: packing.r_min_m,
        diameter_m: packing.diameter_m,
        height_m: packing.height_m,
        sigma_r: config.sample.sigma_r,
        wall_secs: t.elapsed().as_secs_f64(),
        stats: &stats,
        sedimentation: &report,
    };
    crackle::io::write_packing(dir, &packing, &meta)?;
    let compression = crackle::experiment::prepare(&packing, &config)?;
    let file = (!options.no_recording).then(|| dir.join("run.rrd"));
    let rec = crackle::telemetry::open_recording(file.as_deref(), None, false)?;
    // Several samples at once: their progress lines say enough; an ensemble starts its samples
    // afresh instead of resuming them.
    let session = crackle::session::SessionOptions {
        frames: options.frames,
        elastic_check: !options.no_elastic_check,
        checkpoints: false,
        ..Default::default()
    };
    let outcome = crackle::session::compress(
        &packing,
        compression,
        dir,
        rec,
        &session,
        progress.as_mut(),
        &mut crackle::compression::NoObserver,
    )?;
    if let Some(d) = outcome.divergence {
        return Err(crackle::Error::Diverged(d.to_string()).into());
    }
    let s = outcome.result.summary;
    write_json(
        &dir.join(DONE),
        &Done {
            seed,
            wall_secs: t.elapsed().as_secs_f64(),
        },
    )?;
    Ok(format!(
        "peak {:.1} MPa at ε = {:.5}, {} bursts (largest {}), ξ = {:.2}, residues {:.2} / {:.2}, band {:.0}°",
        s.peak_stress_pa * 1e-6,
        s.peak_strain,
        s.bursts,
        s.largest_burst,
        s.stats.xi_all,
        s.largest_fragment_mass_fraction,
        s.second_fragment_mass_fraction,
        s.band.band_angle_deg
    ))
}

#[derive(Debug, Args)]
pub struct AggregateArgs {
    #[command(flatten)]
    common: Common,
    /// The ensemble directory (of `crackle ensemble`).
    dir: PathBuf,
    /// Width of the bins of ε/ε_c.
    #[arg(long, default_value_t = 0.1)]
    ratio_bin: f64,
    /// Do not write DIR/aggregate.rrd.
    #[arg(long)]
    no_recording: bool,
    /// No summary lines.
    #[arg(long, short)]
    quiet: bool,
}

/// The finished samples (`sample-XXXX/done.json`) of an ensemble directory, in order.
pub(super) fn finished_samples(dir: &Path) -> Result<Vec<PathBuf>> {
    let mut dirs: Vec<PathBuf> = std::fs::read_dir(dir)
        .map_err(|e| crackle::Error::Io {
            path: dir.to_path_buf(),
            message: format!("cannot read the ensemble directory: {e}"),
        })?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| {
            p.file_name()
                .and_then(|n| n.to_str())
                .is_some_and(|n| n.starts_with("sample-"))
                && p.join(DONE).exists()
        })
        .collect();
    dirs.sort();
    Ok(dirs)
}

pub fn aggregate_run(args: AggregateArgs) -> Result<()> {
    let config = args.common.resolve()?;
    if !(args.ratio_bin > 0.0 && args.ratio_bin.is_finite()) {
        return Err(crackle::Error::Setup(format!(
            "--ratio-bin {}: expected a number > 0",
            args.ratio_bin
        ))
        .into());
    }
    if args.dir.join(super::sweep::SWEEP_FILE).exists() {
        return super::versus::aggregate_sweep(
            &args.dir,
            args.ratio_bin,
            args.no_recording,
            args.quiet,
        );
    }
    let dirs = finished_samples(&args.dir)?;
    if dirs.is_empty() {
        return Err(crackle::Error::Setup(format!(
            "{}: no finished sample (sample-XXXX/{DONE}) to aggregate",
            args.dir.display()
        ))
        .into());
    }
    let samples = dirs
        .iter()
        .map(|d| read_sample_data(d))
        .collect::<Result<Vec<_>, _>>()?;
    let agg = aggregate(
        &samples,
        config.bursts.window,
        args.ratio_bin,
        config.bursts.powder_grains,
    )?;
    write_json(&args.dir.join("aggregate.json"), &agg)?;
    write_atomic(
        &args.dir.join("aggregate_windows.csv"),
        crackle::io::pooled_groups_csv(&agg.windows).as_bytes(),
    )?;
    write_atomic(
        &args.dir.join("aggregate_strain_bins.csv"),
        crackle::io::pooled_groups_csv(&agg.strain_bins).as_bytes(),
    )?;
    if !args.no_recording {
        let path = args.dir.join("aggregate.rrd");
        let rec = crackle::telemetry::open_recording(Some(&path), None, false)?
            .expect("a file sink was asked for");
        crackle::telemetry::aggregate::log_aggregate(&rec, &agg)?;
    }
    if !args.quiet {
        out!("{}", describe(&agg))?;
    }
    Ok(())
}

fn describe(a: &Aggregate) -> String {
    let mut s = format!(
        "aggregate: {} samples, {} bursts; ξ all events pooled {:.3} ± {:.3} (per sample {:.3} ± {:.3}); windows fitted with {}\n",
        a.samples,
        a.bursts,
        a.xi_all_pooled,
        a.xi_all_pooled_se,
        a.xi_all.mean,
        a.xi_all.se,
        a.window_cutoff
    );
    s.push_str(&format!(
        "aggregate: peak strain {:.5} ± {:.5}, peak stress {:.2} ± {:.2} MPa, E {:.2} ± {:.2} GPa, band angle {:.1} ± {:.1}° (plane), {:.1} ± {:.1}° (local surface) and {:.1} ± {:.1}° (the residues' faces) ({} samples with a band)\n",
        a.peak_strain.mean,
        a.peak_strain.se,
        a.peak_stress_pa.mean * 1e-6,
        a.peak_stress_pa.se * 1e-6,
        a.youngs_modulus_pa.mean * 1e-9,
        a.youngs_modulus_pa.se * 1e-9,
        a.band_angle_deg.mean,
        a.band_angle_deg.se,
        a.band_surface_angle_deg.mean,
        a.band_surface_angle_deg.se,
        a.band_faces_angle_deg.mean,
        a.band_faces_angle_deg.se,
        a.band_angle_deg.n
    ));
    s.push_str(&format!(
        "aggregate: fragments τ = {:.3} ± {:.3}, μ = {:.2}, m*/m0 = {:.4} ({} intermediate fragments, {} above the fit's m_min/m0 = {:.2e})\n",
        a.tau_fragments,
        a.tau_fragments_se,
        a.mu_fragments,
        a.m_star_fraction,
        a.fragments_pooled,
        a.fragments_fitted,
        a.fragments_fit_min_fraction
    ));
    for w in &a.windows {
        s.push_str(&format!(
            "aggregate: window {:>3} ({:>3} samples, ε/ε_c ≈ {:.2}): ξ pooled {:.3} ± {:.3}, per sample {:.3} ± {:.3}, <Δr>/D0 {:.3}, D2 {:.2}\n",
            w.index,
            w.samples,
            w.strain_ratio.mean,
            w.xi_pooled,
            w.xi_pooled_se,
            w.xi.mean,
            w.xi.se,
            w.mean_distance_d0.mean,
            w.d2.mean
        ));
    }
    s
}
