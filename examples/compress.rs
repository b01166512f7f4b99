//! The whole experiment through the library API, without the command line: build a small
//! sample, bond it, compress it between clamped layers while streaming to a Rerun
//! recording, then write the tables and the summary.
//!
//! ```sh
//! cargo run --release --example compress                 # a quick 1 000-grain cylinder
//! cargo run --release --example compress -- out/example  # another output directory
//! ```
//!
//! The sample is smaller than any preset and is loaded ten times faster than the paper, so
//! the example ends in well under a minute; `crackle run` is the full-size tool.

use std::path::PathBuf;

use crackle::experiment::{prepare, run};
use crackle::io::write_run;
use crackle::progress::Silent;
use crackle::sample::sediment;
use crackle::telemetry::Telemetry;
use crackle::{Config, Overrides};

fn main() -> anyhow::Result<()> {
    let out = PathBuf::from(std::env::args().nth(1).unwrap_or("out/example".into()));
    // A narrow size distribution in a small cylinder, and a faster loading.
    let text = "[sample]\nradius_ratio = 4.0\nmean_radius_rmin = 2.0\nsigma_r = 0.3\n\
        diameter_rmin = 40.0\nheight_rmin = 92.0\n\
        [compression]\nstrain_per_step = 2e-6\nmax_strain = 0.04\n";
    let config = Config::resolve(Some(("example", text)), &Overrides::default())?;
    let (packing, _) = sediment(&config, &mut Silent);
    let mut compression = prepare(&packing, &config)?;
    println!(
        "{} grains, {} beams, dt = {:.3e} s",
        packing.len(),
        compression.engine.net().len(),
        compression.engine.dt()
    );

    std::fs::create_dir_all(&out)?;
    let rec = rerun::RecordingStreamBuilder::new("crackle").save(out.join("run.rrd"))?;
    let mut telemetry = Telemetry::new(rec, &compression, 200, &config)?;
    let result = run(&mut compression, &mut Silent, &mut telemetry);
    write_run(&out, &result)?;
    telemetry.finish(&result)?;

    let s = &result.summary;
    println!("{}; {:.1} s", s.line(), s.wall_secs);
    println!("tables, summary.json and run.rrd in {}", out.display());
    Ok(())
}
