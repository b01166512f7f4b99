//! `crackle sample`: sequential sedimentation and the packing statistics.

use std::path::PathBuf;
use std::time::Instant;

use anyhow::Result;
use clap::Args;
use crackle::io::{PackingMeta, packing_csv, prepare_out_dir, write_packing};
use crackle::sample::{packing_stats, sediment};

use super::Common;
use super::progress::Reporter;

#[derive(Debug, Args)]
pub struct SampleArgs {
    #[command(flatten)]
    common: Common,
    /// Output directory (created if missing). A sample already there is replaced only by the
    /// same grains (the same seed and settings) or with --force.
    #[arg(long, value_name = "DIR", default_value = "out/sample")]
    out: PathBuf,
    /// Replace a different sample already in --out.
    #[arg(long)]
    force: bool,
    /// No progress output.
    #[arg(long, short)]
    quiet: bool,
}

pub fn run(args: SampleArgs) -> Result<()> {
    let config = args.common.resolve()?;
    // Check the destination before minutes of work, not after.
    prepare_out_dir(&args.out)?;
    let started = Instant::now();
    let mut reporter = Reporter::new(args.quiet);
    let (packing, report) = sediment(&config, &mut reporter);
    let stats = packing_stats(&packing, &config);
    let wall_secs = started.elapsed().as_secs_f64();
    let meta = PackingMeta {
        crackle_version: env!("CARGO_PKG_VERSION"),
        seed: config.seed,
        preset: config.preset.name(),
        r_min_m: packing.r_min_m,
        diameter_m: packing.diameter_m,
        height_m: packing.height_m,
        sigma_r: config.sample.sigma_r,
        wall_secs,
        stats: &stats,
        sedimentation: &report,
    };
    // A run compressed from the sample in DIR (`crackle run --sample DIR`) would no longer
    // match its packing: refuse to put different grains there without --force. The same
    // grains (the same seed and settings) rewrite it harmlessly.
    let old = args.out.join("packing.csv");
    if !args.force
        && let Ok(text) = std::fs::read_to_string(&old)
        && text != packing_csv(&packing)
    {
        return Err(crackle::Error::Setup(format!(
            "{} holds a different sample: pass --force to replace it, or choose another --out",
            args.out.display()
        ))
        .into());
    }
    write_packing(&args.out, &packing, &meta)?;
    if !args.quiet {
        eprintln!(
            "sample: {} grains, <R> = {:.2} R_min, <n_c> = {:.2}, packing fraction {:.3}, {:.1} s -> {}",
            stats.particles,
            stats.mean_radius_rmin,
            stats.mean_contacts,
            stats.packing_fraction,
            wall_secs,
            args.out.display()
        );
    }
    Ok(())
}
