//! `crackle sweep`: the Cartesian product of parameter values × seeds, one ensemble
//! directory per point (`DIR/point-XXX/sample-YYYY/`), resumable and shardable exactly like
//! `crackle ensemble`; `crackle aggregate DIR` then writes one row per point (docs/ensembles.md).

use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::Result;
use clap::Args;
use crackle::Config;
use crackle::ensemble::{Shard, sample_dir_name};
use crackle::io::{prepare_out_dir, write_json};
use serde::{Deserialize, Serialize};

use super::Common;
use super::ensemble::{Job, SampleOptions, claim_ensemble_dir, is_done, parallel_jobs, run_jobs};

#[derive(Debug, Args)]
pub struct SweepArgs {
    #[command(flatten)]
    common: Common,
    /// A parameter and its values, `KEY=V1,V2,…` (dotted key as in `crackle config`, e.g.
    /// `bonds.breaking=elongated,bending_always`); repeat for more keys (their product).
    #[arg(long = "set", value_name = "KEY=V1,V2,…", required = true)]
    set: Vec<String>,
    /// Samples (seeds) per point.
    #[arg(long)]
    samples: usize,
    /// Seed of sample 0 of every point (sample k has seed S + k) [default: the
    /// configuration's seed, 1].
    #[arg(long, value_name = "S")]
    first_seed: Option<u64>,
    /// Run only every K-th sample of the whole sweep (points × seeds, point by point),
    /// starting at I (I/K, e.g. 0/4; for a cluster's array job).
    #[arg(long, value_name = "I/K")]
    shard: Option<Shard>,
    /// Samples run at once [default: one per core, or --threads].
    #[arg(long)]
    jobs: Option<usize>,
    /// Sweep directory (created if missing; an existing one is resumed).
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

/// One point of a sweep: its directory name and the value of each swept key.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Point {
    /// Directory name in the sweep directory (`point-XXX`).
    pub dir: String,
    /// `(key, value)` for each swept key, in the order of `--set`.
    pub values: Vec<(String, String)>,
}

/// `DIR/sweep_points.json`: what the sweep is.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SweepFile {
    /// crackle's version that started it.
    pub crackle_version: String,
    /// The swept keys, in order.
    pub keys: Vec<String>,
    /// Samples per point.
    pub samples: usize,
    /// Seed of sample 0 of every point.
    pub first_seed: u64,
    /// The points, in order (the first key varies slowest).
    pub points: Vec<Point>,
}

/// The name of the sweep manifest.
pub const SWEEP_FILE: &str = "sweep_points.json";

/// `KEY=V1,V2,…` into the key and its values.
fn parse_set(s: &str) -> Result<(String, Vec<String>)> {
    let bad = || {
        crackle::Error::Setup(format!(
            "--set {s}: expected KEY=V1,V2,… (e.g. bonds.breaking=elongated,bending_always)"
        ))
    };
    let (key, values) = s.split_once('=').ok_or_else(bad)?;
    if matches!(key.trim(), "seed" | "threads" | "preset") {
        return Err(crackle::Error::Setup(format!(
            "--set {s}: `{}` is not swept (seeds come from --samples and --first-seed, the \
             preset from --preset; threads do not change results)",
            key.trim()
        ))
        .into());
    }
    let values: Vec<String> = values
        .split(',')
        .map(|v| v.trim().to_string())
        .filter(|v| !v.is_empty())
        .collect();
    if key.trim().is_empty() || values.is_empty() {
        return Err(bad().into());
    }
    Ok((key.trim().to_string(), values))
}

/// The points of the product of `sets`, with their settings laid over `base`.
fn points(base: &Config, sets: &[(String, Vec<String>)]) -> Result<Vec<(Point, Config)>> {
    let mut out: Vec<(Vec<(String, String)>, Config)> = vec![(Vec::new(), base.clone())];
    for (key, values) in sets {
        let mut next = Vec::new();
        for (assigned, config) in &out {
            for v in values {
                let c = config.with_value(key, v)?;
                let mut a = assigned.clone();
                a.push((key.clone(), v.clone()));
                next.push((a, c));
            }
        }
        out = next;
    }
    Ok(out
        .into_iter()
        .enumerate()
        .map(|(i, (values, c))| {
            (
                Point {
                    dir: format!("point-{i:03}"),
                    values,
                },
                c,
            )
        })
        .collect())
}

/// Reads `DIR/sweep_points.json`.
pub fn read_sweep(dir: &Path) -> Result<SweepFile> {
    Ok(crackle::io::read_json(
        &dir.join(SWEEP_FILE),
        "a sweep manifest",
    )?)
}

pub fn run(args: SweepArgs) -> Result<()> {
    let base = args.common.resolve()?;
    if args.samples == 0 {
        return Err(
            crackle::Error::Setup("--samples 0: expected at least one sample".into()).into(),
        );
    }
    let sets = args
        .set
        .iter()
        .map(|s| parse_set(s))
        .collect::<Result<Vec<_>>>()?;
    let keys: Vec<String> = sets.iter().map(|(k, _)| k.clone()).collect();
    if let Some(k) = keys
        .iter()
        .enumerate()
        .find_map(|(i, k)| keys[..i].contains(k).then_some(k))
    {
        return Err(crackle::Error::Setup(format!("--set {k}: the key is given twice")).into());
    }
    let first_seed = args.first_seed.unwrap_or(base.seed);
    crackle::ensemble::check_seeds(first_seed, args.samples)?;
    let points = points(&base, &sets)?;
    for (_, c) in &points {
        super::check_fits(c)?;
    }
    let manifest = SweepFile {
        crackle_version: env!("CARGO_PKG_VERSION").into(),
        keys,
        samples: args.samples,
        first_seed,
        points: points.iter().map(|(p, _)| p.clone()).collect(),
    };
    prepare_out_dir(&args.out)?;
    if args.out.join(SWEEP_FILE).exists() {
        let old = read_sweep(&args.out)?;
        if old.keys != manifest.keys
            || old.points != manifest.points
            || old.samples != manifest.samples
            || old.first_seed != manifest.first_seed
        {
            return Err(crackle::Error::Setup(format!(
                "{} holds a sweep of other points ({} × {} samples from seed {}); use another \
                 --out or the same --set, --samples and --first-seed",
                args.out.display(),
                old.points.len(),
                old.samples,
                old.first_seed
            ))
            .into());
        }
    } else {
        write_json(&args.out.join(SWEEP_FILE), &manifest)?;
    }
    // Each point is an ensemble directory of its own (its settings checked on resume).
    for (p, c) in &points {
        claim_ensemble_dir(&args.out.join(&p.dir), first_seed, c)?;
    }
    let mut all = Vec::new();
    for (p, c) in &points {
        for k in 0..args.samples {
            all.push(Job {
                dir: args.out.join(&p.dir).join(sample_dir_name(k)),
                config: c.clone(),
                seed: first_seed + k as u64,
                label: format!(
                    "sweep: {}/{} ({})",
                    p.dir,
                    sample_dir_name(k),
                    p.values
                        .iter()
                        .map(|(k, v)| format!("{k}={v}"))
                        .collect::<Vec<_>>()
                        .join(", ")
                ),
            });
        }
    }
    let mine: Vec<Job> = all
        .into_iter()
        .enumerate()
        .filter(|(i, _)| args.shard.is_none_or(|s| i % s.count == s.index))
        .map(|(_, j)| j)
        .collect();
    let total = mine.len();
    let todo: Vec<Job> = mine.into_iter().filter(|j| !is_done(&j.dir)).collect();
    let jobs = parallel_jobs(args.jobs, &base, todo.len());
    if !args.quiet {
        eprintln!(
            "sweep: {} points × {} samples in {}{}: {} samples, {} already done, {} to run, {} at a time",
            points.len(),
            args.samples,
            args.out.display(),
            args.shard.map_or(String::new(), |s| format!(
                " (shard {}/{})",
                s.index, s.count
            )),
            total,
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
            "sweep: {total} samples done in {:.1} s -> {} (one row per point with `crackle aggregate {}`)",
            started.elapsed().as_secs_f64(),
            args.out.display(),
            args.out.display()
        );
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_product_of_two_keys_in_order() {
        let base = crackle::Preset::Small.config();
        let sets = vec![
            parse_set("bonds.breaking=elongated,bending_always").unwrap(),
            parse_set("compression.local_damping=0,0.3,0.7").unwrap(),
        ];
        let p = points(&base, &sets).unwrap();
        assert_eq!(p.len(), 6);
        assert_eq!(p[0].0.dir, "point-000");
        assert_eq!(
            p[4].0.values,
            vec![
                ("bonds.breaking".to_string(), "bending_always".to_string()),
                ("compression.local_damping".to_string(), "0.3".to_string())
            ]
        );
        assert_eq!(
            p[4].1.bonds.breaking,
            crackle::config::BreakingScope::BendingAlways
        );
        assert_eq!(p[4].1.compression.local_damping, 0.3);
        assert_eq!(p[5].1.compression.local_damping, 0.7);
        assert!(parse_set("nokey").is_err());
        assert!(parse_set("seed=1,2").is_err());
        assert!(points(&base, &[parse_set("compression.local_damping=2").unwrap()]).is_err());
        assert!(points(&base, &[parse_set("compression.no_such_key=1").unwrap()]).is_err());
    }
}
