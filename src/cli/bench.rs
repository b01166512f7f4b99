//! `crackle bench`: times a stage of the pipeline. Timings belong in a benchmark, never in a
//! test; the figures in docs/performance.md come from this command.

use std::time::Instant;

use anyhow::Result;
use clap::{Args, ValueEnum};
use crackle::progress::Silent;
use crackle::sample::sediment;

use super::Common;

#[derive(Debug, Clone, Copy, ValueEnum)]
enum Stage {
    /// Sequential sedimentation of the preset's sample.
    Sample,
    /// Delaunay tetrahedralization of the preset's sample (the beam network's edges).
    Bonds,
    /// Steps of the compression of the preset's sample (beams, contacts, clamped layers).
    Step,
    /// A rebuild of the contact candidate list of the preset's sample with no pair bonded
    /// (every pair within reach is a candidate: the worst case).
    Contacts,
}

#[derive(Debug, Args)]
pub struct BenchArgs {
    #[command(flatten)]
    common: Common,
    /// Which stage to time.
    #[arg(long, value_enum, default_value = "sample")]
    stage: Stage,
    /// Repetitions (the fastest and the median are reported).
    #[arg(long, default_value_t = 3)]
    repeat: usize,
    /// Steps to time (stage `step`), after 20 steps of warm-up.
    #[arg(long, default_value_t = 200)]
    steps: u64,
    /// Print one JSON object instead of text.
    #[arg(long)]
    json: bool,
    /// Stage `step`: time the sample saved in DIR (by `crackle sample`) instead of making
    /// one.
    #[arg(long, value_name = "DIR")]
    sample: Option<std::path::PathBuf>,
    /// Run the engine's hot loops as compiled for the baseline x86-64 instruction set, not
    /// their AVX2 instances (same bits, for measuring what AVX2 brings).
    #[arg(long)]
    no_avx2: bool,
}

/// Runs `work` `repeat` times; returns the last result with the fastest and the median time
/// in seconds (the work of each repetition alone, not its set-up outside `work`).
fn timed<T>(repeat: usize, mut work: impl FnMut() -> Result<T>) -> Result<(T, f64, f64)> {
    let mut secs = Vec::with_capacity(repeat);
    let mut last = None;
    for _ in 0..repeat.max(1) {
        let t = Instant::now();
        last = Some(work()?);
        secs.push(t.elapsed().as_secs_f64());
    }
    secs.sort_by(f64::total_cmp);
    let result = last.expect("at least one repetition");
    Ok((result, secs[0], secs[secs.len() / 2]))
}

pub fn run(args: BenchArgs) -> Result<()> {
    let config = args.common.resolve()?;
    let repeat = args.repeat.max(1);
    match args.stage {
        Stage::Sample => {
            let ((packing, report), best, median) =
                timed(repeat, || Ok(sediment(&config, &mut Silent)))?;
            let (particles, dropped, steps) = (packing.len(), report.dropped, report.total_steps);
            if args.json {
                outln!(
                    "{}",
                    serde_json::json!({
                        "stage": "sample",
                        "preset": config.preset.name(),
                        "particles": particles,
                        "grains_dropped": dropped,
                        "steps": steps,
                        "repeat": repeat,
                        "best_secs": best,
                        "median_secs": median,
                        "grains_per_sec": dropped as f64 / best,
                        "ns_per_step": best * 1e9 / steps as f64,
                    })
                )?;
            } else {
                outln!(
                    "sample ({}): {particles} grains kept of {dropped} dropped, {steps} steps; best {best:.3} s, median {median:.3} s ({:.0} grains/s, {:.1} ns/step)",
                    config.preset.name(),
                    dropped as f64 / best,
                    best * 1e9 / steps as f64
                )?;
            }
        }
        Stage::Step => {
            let packing = match &args.sample {
                Some(dir) => crackle::io::read_packing(dir)?,
                None => sediment(&config, &mut Silent).0,
            };
            let mut run = crackle::experiment::prepare(&packing, &config)?;
            if args.no_avx2 {
                run.engine.set_simd(crackle::engine::Simd::baseline());
            }
            let avx2 = run.engine.params().simd.avx2();
            let beams = run.engine.net().len();
            for _ in 0..20 {
                run.step();
            }
            // On a worker of the pool, as `Compression::run` steps.
            let t = Instant::now();
            rayon::scope(|_| {
                for _ in 0..args.steps {
                    run.step();
                }
            });
            let secs = t.elapsed().as_secs_f64();
            let threads = rayon::current_num_threads();
            let ns = secs * 1e9 / (args.steps as f64 * beams as f64);
            let per_sec = args.steps as f64 / secs;
            if args.json {
                outln!(
                    "{}",
                    serde_json::json!({
                        "stage": "step",
                        "preset": config.preset.name(),
                        "particles": packing.len(),
                        "beams": beams,
                        "threads": threads,
                        "steps": args.steps,
                        "ns_per_beam_step": ns,
                        "steps_per_sec": per_sec,
                        "avx2": avx2,
                    })
                )?;
            } else {
                outln!(
                    "step ({}): {} grains, {beams} beams, {threads} threads, {} steps{}: {ns:.1} ns per beam-step, {per_sec:.1} steps/s",
                    config.preset.name(),
                    packing.len(),
                    args.steps,
                    if avx2 { ", AVX2" } else { "" },
                )?;
            }
        }
        Stage::Contacts => {
            let (packing, _) = sediment(&config, &mut Silent);
            let skin = config.compression.skin_rmin * packing.r_min_m;
            let (pairs, best, median) = timed(repeat, || {
                let mut list = crackle::contacts::ContactList::default();
                list.rebuild(&packing.positions, &packing.radii, skin, |_, _| false, &[]);
                Ok(list.pairs.len())
            })?;
            let particles = packing.len();
            if args.json {
                outln!(
                    "{}",
                    serde_json::json!({
                        "stage": "contacts",
                        "preset": config.preset.name(),
                        "particles": particles,
                        "pairs": pairs,
                        "threads": rayon::current_num_threads(),
                        "repeat": repeat,
                        "best_secs": best,
                        "median_secs": median,
                    })
                )?;
            } else {
                outln!(
                    "contacts ({}): {particles} grains, {pairs} candidate pairs, {} threads; best {:.2} ms, median {:.2} ms",
                    config.preset.name(),
                    rayon::current_num_threads(),
                    best * 1e3,
                    median * 1e3
                )?;
            }
        }
        Stage::Bonds => {
            let (packing, _) = sediment(&config, &mut Silent);
            let points: Vec<[f64; 3]> = packing.positions.iter().map(|p| [p.x, p.y, p.z]).collect();
            let (beams, best, median) = timed(repeat, || {
                Ok(crackle::bonds::delaunay::delaunay_edges(&points)?.len())
            })?;
            let particles = packing.len();
            if args.json {
                outln!(
                    "{}",
                    serde_json::json!({
                        "stage": "bonds",
                        "preset": config.preset.name(),
                        "particles": particles,
                        "beams": beams,
                        "beams_per_particle": beams as f64 / particles as f64,
                        "repeat": repeat,
                        "best_secs": best,
                        "median_secs": median,
                    })
                )?;
            } else {
                outln!(
                    "bonds ({}): {particles} grains, {beams} Delaunay edges ({:.2} per grain); best {best:.3} s, median {median:.3} s",
                    config.preset.name(),
                    beams as f64 / particles as f64
                )?;
            }
        }
    }
    Ok(())
}
