//! `crackle check-elastic`: the implicit quasi-static solution of the intact network against
//! an explicit run up to its first break (model.md §9); writes DIR/elastic_check.json and the
//! explicit run's DIR/stress_strain.csv.

use std::path::PathBuf;

use anyhow::Result;
use clap::Args;
use crackle::compression::NoObserver;
use crackle::implicit::{ExplicitProbe, ImplicitCheck};
use crackle::io::{prepare_out_dir, read_packing, write_json};
use crackle::sample::sediment;

use super::Common;
use super::progress::Reporter;

#[derive(Debug, Args)]
pub struct CheckElasticArgs {
    #[command(flatten)]
    common: Common,
    /// Check the sample saved in DIR (by `crackle sample`) instead of making one.
    #[arg(long, value_name = "DIR")]
    sample: Option<PathBuf>,
    /// Output directory (created if missing).
    #[arg(long, value_name = "DIR", default_value = "out/check")]
    out: PathBuf,
    /// No progress output.
    #[arg(long, short)]
    quiet: bool,
}

pub fn run(args: CheckElasticArgs) -> Result<()> {
    let config = args.common.resolve()?;
    let mut reporter = Reporter::new(args.quiet);
    let packing = match &args.sample {
        Some(dir) => read_packing(dir)?,
        None => sediment(&config, &mut reporter).0,
    };
    let mut c = crackle::experiment::prepare(&packing, &config)?;
    let implicit = ImplicitCheck::new(&c, config.compression.elastic_check_fraction)?;
    prepare_out_dir(&args.out)?;
    if !args.quiet {
        let s = &implicit.solution;
        eprintln!(
            "check-elastic: {} unknowns, {} nonzeros, factorised in {:.2} s; implicit E = {:.3} GPa, first break predicted at ε = {:.6}; explicit run to its first break…",
            s.dofs,
            s.nonzeros,
            s.factor_secs,
            s.modulus_pa * 1e-9,
            implicit.predicted.map_or(f64::NAN, |p| p.0)
        );
    }
    let mut inner = NoObserver;
    let mut probe = ExplicitProbe::new(&mut inner, implicit.check_strain, true);
    let record = c.run(&mut reporter, &mut probe);
    let report = implicit.compare(&c, &record.curve, &probe);
    crackle::io::write_atomic(
        &args.out.join("stress_strain.csv"),
        crackle::io::stress_strain_csv(&record.curve).as_bytes(),
    )?;
    let path = args.out.join("elastic_check.json");
    write_json(&path, &report)?;
    if !args.quiet {
        eprintln!("check-elastic: {} -> {}", report.line(), path.display());
    }
    Ok(())
}
