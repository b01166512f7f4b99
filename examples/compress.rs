//! The whole experiment through the library API, without the command line: build a small
//! sample, bond it, and hand it to a session, which does what `crackle run` does — the
//! implicit elastic check, the compression between clamped layers streamed to a Rerun
//! recording with the default layout, the analysis, every table and `summary.json`.
//!
//! ```sh
//! cargo run --release --example compress                 # a quick 1 000-grain cylinder
//! cargo run --release --example compress -- out/example  # another output directory
//! ```
//!
//! The sample is smaller than any preset and is loaded ten times faster than the paper, so
//! the example ends in well under a minute; `crackle run` is the full-size tool. Like it, the
//! example writes into `DIR.partial` and moves the run into place when it is whole, and
//! refuses a directory that already holds a run.

use std::path::PathBuf;

use crackle::compression::NoObserver;
use crackle::experiment::prepare;
use crackle::progress::Silent;
use crackle::sample::sediment;
use crackle::session::{SessionOptions, compress};
use crackle::telemetry::open_recording;
use crackle::{Config, Overrides};

fn main() -> anyhow::Result<()> {
    let out = PathBuf::from(std::env::args().nth(1).unwrap_or("out/example".into()));
    // A narrow size distribution in a small cylinder, and a faster loading.
    let text = "[sample]\nradius_ratio = 4.0\nmean_radius_rmin = 2.0\nsigma_r = 0.3\n\
        diameter_rmin = 40.0\nheight_rmin = 92.0\n\
        [compression]\nstrain_per_step = 2e-6\nmax_strain = 0.04\n";
    let config = Config::resolve(Some(("example", text)), &Overrides::default())?;
    if !crackle::outdir::run_files_in(&out)?.is_empty() {
        anyhow::bail!(
            "{} already holds a run: name another directory \
             (`cargo run --release --example compress -- DIR`) or remove it",
            out.display()
        );
    }
    let (packing, _) = sediment(&config, &mut Silent);
    let compression = prepare(&packing, &config)?;

    let stage = crackle::outdir::make_staging(&out, false)?;
    let rec = open_recording(Some(&stage.join("run.rrd")), None, false)?;
    let options = SessionOptions {
        frames: 200,
        note: |m| println!("{m}"),
        warn: |m| eprintln!("warning: {m}"),
        ..Default::default()
    };
    let outcome = compress(
        &packing,
        compression,
        &stage,
        rec,
        &options,
        &mut Silent,
        &mut NoObserver,
    )?;

    let out = crackle::outdir::promote(&stage)?;
    let s = &outcome.result.summary;
    println!("{}; {:.1} s", s.line(), s.wall_secs);
    println!(
        "tables, summary.json, elastic_check.json and run.rrd in {}",
        out.display()
    );
    Ok(())
}
