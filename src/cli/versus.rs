//! `crackle versus-paper DIR`: the reproduction table of a run, an ensemble or one point of
//! a sweep (model.md §10, docs/model-choices.md); and `crackle aggregate` on a sweep: one row
//! of those metrics per point (`sweep.csv`, `sweep.json`, `sweep.rrd`).

use std::path::{Path, PathBuf};

use anyhow::Result;
use clap::Args;
use crackle::Config;
use crackle::ensemble::{SampleData, aggregate};
use crackle::io::{read_sample_data, write_atomic, write_json};
use crackle::reproduction::{Row, describe, table};
use serde::Serialize;

use super::ensemble::finished_samples;
use super::sweep::{SWEEP_FILE, read_sweep};

#[derive(Debug, Args)]
pub struct VersusArgs {
    /// A run directory (of `crackle run`), an ensemble directory, or one point of a sweep.
    #[arg(value_name = "DIR")]
    dir: PathBuf,
    /// Print the table as JSON (for scripts).
    #[arg(long)]
    json: bool,
    /// Width of the bins of ε/ε_c of the pooling.
    #[arg(long, default_value_t = 0.1)]
    ratio_bin: f64,
}

/// The settings a directory's samples were run with: `DIR/config.toml`, the ensemble's
/// manifest, or its first sample's `config.toml`.
fn dir_config(dir: &Path, samples: &[PathBuf]) -> Option<Config> {
    if let Ok(c) = crackle::io::read_config(&dir.join(crackle::io::CONFIG_FILE)) {
        return Some(c);
    }
    let first = samples.first()?;
    crackle::io::read_config(&first.join(crackle::io::CONFIG_FILE)).ok()
}

/// The samples of `dir`: the run itself, or the finished samples of an ensemble.
fn samples_of(dir: &Path) -> Result<(Vec<PathBuf>, Option<Config>)> {
    if dir.join(SWEEP_FILE).exists() {
        return Err(crackle::Error::Setup(format!(
            "{} is a sweep: give one of its points (e.g. {}), or `crackle aggregate {}` for a \
             row per point",
            dir.display(),
            dir.join("point-000").display(),
            dir.display()
        ))
        .into());
    }
    let dirs = if dir.join("summary.json").exists() {
        vec![dir.to_path_buf()]
    } else {
        finished_samples(dir)?
    };
    if dirs.is_empty() {
        return Err(crackle::Error::Setup(format!(
            "{}: neither a run (summary.json) nor an ensemble with a finished sample",
            dir.display()
        ))
        .into());
    }
    let config = dir_config(dir, &dirs);
    Ok((dirs, config))
}

/// The reproduction table of the samples in `dirs`.
fn rows_of(
    dirs: &[PathBuf],
    config: Option<&Config>,
    ratio_bin: f64,
) -> Result<(Vec<SampleData>, Vec<Row>)> {
    let samples = dirs
        .iter()
        .map(|d| read_sample_data(d))
        .collect::<Result<Vec<_>, _>>()?;
    let b = config.map_or_else(crackle::config::BurstConfig::default, |c| c.bursts.clone());
    let agg = aggregate(&samples, b.window, ratio_bin, b.powder_grains)?;
    let rows = table(&samples, &agg);
    Ok((samples, rows))
}

#[derive(Serialize)]
struct VersusJson<'a> {
    dir: String,
    samples: usize,
    particles: f64,
    preset: Option<&'a str>,
    rows: &'a [Row],
}

pub fn run(args: VersusArgs) -> Result<()> {
    if !(args.ratio_bin > 0.0 && args.ratio_bin.is_finite()) {
        return Err(crackle::Error::Setup(format!(
            "--ratio-bin {}: expected a number > 0",
            args.ratio_bin
        ))
        .into());
    }
    let (dirs, config) = samples_of(&args.dir)?;
    let (samples, rows) = rows_of(&dirs, config.as_ref(), args.ratio_bin)?;
    let particles = samples
        .iter()
        .map(|s| s.scalars.particles as f64)
        .sum::<f64>()
        / samples.len() as f64;
    let preset = config.as_ref().map(|c| c.preset.name());
    if args.json {
        let out = VersusJson {
            dir: args.dir.display().to_string(),
            samples: samples.len(),
            particles,
            preset,
            rows: &rows,
        };
        outln!(
            "{}",
            serde_json::to_string_pretty(&out).expect("the table serialises")
        )?;
    } else {
        let heading = format!(
            "versus-paper: {} ({} sample{}, preset {}, {:.0} grains on average; the paper: 20 000 grains, 600–740 samples)",
            args.dir.display(),
            samples.len(),
            if samples.len() == 1 { "" } else { "s" },
            preset.unwrap_or("unknown"),
            particles
        );
        out!("{}", describe(&rows, &heading))?;
    }
    Ok(())
}

/// One point of a sweep in `sweep.json`.
#[derive(Serialize)]
struct PointRow {
    dir: String,
    values: Vec<(String, String)>,
    samples: usize,
    rows: Vec<Row>,
}

/// `crackle aggregate DIR` on a sweep: the reproduction metrics of every point with a
/// finished sample, as `sweep.csv` (one row per point: the swept values, then each metric's
/// value, standard error and, for per-sample criteria, how many samples meet it),
/// `sweep.json`, and `sweep.rrd` (each metric against each swept key).
pub fn aggregate_sweep(dir: &Path, ratio_bin: f64, no_recording: bool, quiet: bool) -> Result<()> {
    let sweep = read_sweep(dir)?;
    let mut points = Vec::new();
    for p in &sweep.points {
        let pdir = dir.join(&p.dir);
        let dirs = finished_samples(&pdir).unwrap_or_default();
        if dirs.is_empty() {
            continue;
        }
        let config = dir_config(&pdir, &dirs);
        let (_, rows) = rows_of(&dirs, config.as_ref(), ratio_bin)?;
        points.push(PointRow {
            dir: p.dir.clone(),
            values: p.values.clone(),
            samples: dirs.len(),
            rows,
        });
    }
    if points.is_empty() {
        return Err(crackle::Error::Setup(format!(
            "{}: no point of the sweep has a finished sample yet",
            dir.display()
        ))
        .into());
    }
    let mut csv = String::from("point");
    for k in &sweep.keys {
        csv.push(',');
        csv.push_str(k);
    }
    csv.push_str(",samples");
    for r in &points[0].rows {
        csv.push_str(&format!(",{0},{0}_se", r.key));
        if r.meeting.is_some() {
            csv.push_str(&format!(",{}_meeting", r.key));
        }
    }
    csv.push('\n');
    let num = |x: f64| {
        if x.is_finite() {
            format!("{x}")
        } else {
            String::new()
        }
    };
    for p in &points {
        csv.push_str(&p.dir);
        for (_, v) in &p.values {
            csv.push(',');
            csv.push_str(v);
        }
        csv.push_str(&format!(",{}", p.samples));
        for r in &p.rows {
            csv.push_str(&format!(",{},{}", num(r.value), num(r.se)));
            if let Some(k) = r.meeting {
                csv.push_str(&format!(",{k}"));
            }
        }
        csv.push('\n');
    }
    write_atomic(&dir.join("sweep.csv"), csv.as_bytes())?;
    write_json(&dir.join("sweep.json"), &points)?;
    if !no_recording {
        let path = dir.join("sweep.rrd");
        let rec = crackle::telemetry::open_recording(Some(&path), None, false)?
            .expect("a file sink was asked for");
        let series: Vec<crackle::telemetry::aggregate::SweepPoint> = points
            .iter()
            .map(|p| crackle::telemetry::aggregate::SweepPoint {
                label: format!(
                    "{}: {}",
                    p.dir,
                    p.values
                        .iter()
                        .map(|(k, v)| format!("{k}={v}"))
                        .collect::<Vec<_>>()
                        .join(", ")
                ),
                values: p.values.iter().map(|(_, v)| v.clone()).collect(),
                metrics: p
                    .rows
                    .iter()
                    .map(|r| (r.key.to_string(), r.value, r.se))
                    .collect(),
            })
            .collect();
        crackle::telemetry::aggregate::log_sweep(&rec, &sweep.keys, &series)?;
    }
    if !quiet {
        for p in &points {
            let heading = format!(
                "aggregate: {} ({}; {} samples)",
                p.dir,
                p.values
                    .iter()
                    .map(|(k, v)| format!("{k}={v}"))
                    .collect::<Vec<_>>()
                    .join(", "),
                p.samples
            );
            out!("{}", describe(&p.rows, &heading))?;
        }
        eprintln!(
            "aggregate: {} of {} points -> {}",
            points.len(),
            sweep.points.len(),
            dir.join("sweep.csv").display()
        );
    }
    Ok(())
}
