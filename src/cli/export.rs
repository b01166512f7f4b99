//! `crackle export`: the bonded sample for other tools — a LAMMPS data file
//! (`atom_style bpm/sphere`) to run the same network in LAMMPS BPM, and a VTK file for
//! ParaView.

use std::path::PathBuf;

use anyhow::{Result, bail};
use clap::Args;
use crackle::bonds::network::BeamNetwork;
use crackle::io::{lammps_data, prepare_out_dir, read_packing, vtk_polydata, write_atomic};
use crackle::sample::sediment;

use super::Common;
use super::progress::Reporter;

#[derive(Debug, Args)]
pub struct ExportArgs {
    #[command(flatten)]
    common: Common,
    /// Use the sample saved in DIR (by `crackle sample`) instead of making one.
    #[arg(long, value_name = "DIR")]
    sample: Option<PathBuf>,
    /// Write a LAMMPS data file (atom_style bpm/sphere, SI units).
    #[arg(long, value_name = "FILE")]
    lammps: Option<PathBuf>,
    /// Write a legacy VTK poly-data file (grains as points with radius, beams as lines).
    #[arg(long, value_name = "FILE")]
    vtk: Option<PathBuf>,
    /// No progress output.
    #[arg(long, short)]
    quiet: bool,
}

pub fn run(args: ExportArgs) -> Result<()> {
    if args.lammps.is_none() && args.vtk.is_none() {
        bail!(crackle::Error::Format {
            path: PathBuf::from("export"),
            message: "nothing to write: give --lammps FILE and/or --vtk FILE".into(),
        });
    }
    let config = args.common.resolve()?;
    // Check the destinations before the work, not after.
    for path in args.lammps.iter().chain(&args.vtk) {
        let parent = path.parent().filter(|p| !p.as_os_str().is_empty());
        prepare_out_dir(parent.unwrap_or(std::path::Path::new(".")))?;
    }
    let packing = match &args.sample {
        Some(dir) => read_packing(dir)?,
        None => sediment(&config, &mut Reporter::new(args.quiet)).0,
    };
    let m = &config.material;
    let net = BeamNetwork::for_packing(&packing, m, &config.bonds)?;
    if let Some(path) = &args.lammps {
        write_atomic(
            path,
            lammps_data(&packing, &net, m.density_kg_m3).as_bytes(),
        )?;
    }
    if let Some(path) = &args.vtk {
        write_atomic(path, vtk_polydata(&packing, &net).as_bytes())?;
    }
    if !args.quiet {
        eprintln!(
            "export: {} grains, {} beams",
            packing.len(),
            net.intact_count()
        );
    }
    Ok(())
}
