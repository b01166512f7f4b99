//! `crackle blueprint`: writes the viewer layouts crackle ships as `.rbl` files (the
//! checked-in `blueprints/` are these; a test fails when they differ from the code).

use std::path::PathBuf;

use anyhow::Result;
use clap::Args;
use crackle::io::prepare_out_dir;
use crackle::telemetry::blueprint::{LAYOUTS, write_layouts};

#[derive(Debug, Args)]
pub struct BlueprintArgs {
    /// Directory for the `.rbl` files (created if missing).
    #[arg(long, value_name = "DIR", default_value = "blueprints")]
    out: PathBuf,
}

pub fn run(args: BlueprintArgs) -> Result<()> {
    prepare_out_dir(&args.out)?;
    let written = write_layouts(&args.out)?;
    for (path, (_, about, _)) in written.iter().zip(LAYOUTS) {
        println!("{}: {about}", path.display());
    }
    Ok(())
}
