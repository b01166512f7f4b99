//! `crackle compare A.rrd B.rrd`: the differences that matter between two recordings (e.g.
//! made by two versions of crackle), as a table or JSON; exit 0 within tolerance, 1 beyond,
//! 2 when a recording cannot be read.

use std::path::PathBuf;

use anyhow::Result;
use clap::Args;
use crackle::telemetry::compare::{Tolerances, compare, digest};
use crackle::telemetry::read::Recording;

#[derive(Debug, Args)]
pub struct CompareArgs {
    /// The reference recording.
    a: PathBuf,
    /// The recording compared with it.
    b: PathBuf,
    /// Largest |Δσ| on the common strain grid, relative to A's peak stress.
    #[arg(long, default_value_t = Tolerances::default().stress_max)]
    stress_max_tol: f64,
    /// RMS Δσ on the grid, relative to A's peak stress.
    #[arg(long, default_value_t = Tolerances::default().stress_rms)]
    stress_rms_tol: f64,
    /// Relative tolerance of the peak stress, peak strain and modulus.
    #[arg(long, default_value_t = Tolerances::default().peak)]
    peak_tol: f64,
    /// Relative tolerance of the broken-beam and burst counts.
    #[arg(long, default_value_t = Tolerances::default().counts)]
    count_tol: f64,
    /// Absolute tolerance of ξ (all events, and each window).
    #[arg(long, default_value_t = Tolerances::default().xi)]
    xi_tol: f64,
    /// Print JSON instead of the table.
    #[arg(long)]
    json: bool,
}

pub fn run(args: CompareArgs) -> Result<()> {
    let tol = Tolerances {
        stress_max: args.stress_max_tol,
        stress_rms: args.stress_rms_tol,
        peak: args.peak_tol,
        counts: args.count_tol,
        xi: args.xi_tol,
    };
    for (name, v) in [
        ("--stress-max-tol", tol.stress_max),
        ("--stress-rms-tol", tol.stress_rms),
        ("--peak-tol", tol.peak),
        ("--count-tol", tol.counts),
        ("--xi-tol", tol.xi),
    ] {
        if !(v >= 0.0 && v.is_finite()) {
            return Err(
                crackle::Error::Setup(format!("{name} {v}: expected a finite number ≥ 0")).into(),
            );
        }
    }
    let a = Recording::open_complete(&args.a)?;
    let b = Recording::open_complete(&args.b)?;
    let c = compare(digest(&a)?, digest(&b)?, tol);
    if args.json {
        outln!("{}", serde_json::to_string_pretty(&c)?)?;
    } else {
        out!("{}", c.table())?;
    }
    if !c.within_tolerance {
        std::process::exit(1);
    }
    Ok(())
}
