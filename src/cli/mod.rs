//! Command-line interface: clap commands, each resolving its settings once
//! (command line > config file > preset > defaults) and calling the library.

/// `print!` that returns the write's error instead of panicking: a reader that has gone
/// (`crackle timestep | head`) ends the command quietly (see [`StdoutClosed`]).
macro_rules! out {
    ($($arg:tt)*) => {
        $crate::cli::write_stdout(format_args!($($arg)*))
    };
}

/// `println!` as [`out!`] does it.
macro_rules! outln {
    ($($arg:tt)*) => {
        $crate::cli::write_stdout(format_args!("{}\n", format_args!($($arg)*)))
    };
}

mod analyze;
mod bench;
mod blueprint;
mod check_elastic;
mod compare;
mod ensemble;
mod export;
mod progress;
mod run;
mod sample;
mod signals;
mod sweep;
mod timestep;
mod versus;

use std::path::{Path, PathBuf};

use anyhow::Result;
use clap::{Args, Parser, Subcommand};
use crackle::{Config, Overrides, Preset};

/// crackle: discrete element simulation of porous rock failing under uniaxial compression.
#[derive(Debug, Parser)]
#[command(name = "crackle", version, about, long_about = None)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// Build a sample by sequential sedimentation; writes DIR/packing.csv and DIR/packing.json.
    Sample(sample::SampleArgs),
    /// Compress a sample between clamped layers until it fails; writes the tables,
    /// summary.json and the recording into DIR.
    Run(run::RunArgs),
    /// Recompute the crackling-noise statistics of a run from its tables (updates
    /// summary.json, writes windows.csv, strain_bins.csv, burst_series.csv).
    Analyze(analyze::AnalyzeArgs),
    /// Check the elastic regime against the implicit quasi-static solution of the intact
    /// beam network (faer sparse Cholesky); writes DIR/elastic_check.json.
    CheckElastic(check_elastic::CheckElasticArgs),
    /// Write the viewer layouts (Rerun blueprints) as `.rbl` files, by default into blueprints/.
    Blueprint(blueprint::BlueprintArgs),
    /// Compare two recordings (e.g. of two crackle versions): σ(ε), peak, modulus, breaks,
    /// bursts, ξ, entities. Exit 0 within tolerance, 1 beyond, 2 on unreadable input.
    Compare(compare::CompareArgs),
    /// Run many samples (seeds S, S+1, …), one per core, into DIR/sample-XXXX/; resumes
    /// where it stopped; --shard I/K for a cluster's array job.
    Ensemble(ensemble::EnsembleArgs),
    /// Pool the finished samples of an ensemble as the paper does (windows, strain bins,
    /// fragments); writes DIR/aggregate.json, tables and DIR/aggregate.rrd. On a sweep: one
    /// row of the reproduction metrics per point (DIR/sweep.csv, sweep.json, sweep.rrd).
    Aggregate(ensemble::AggregateArgs),
    /// Run the Cartesian product of parameter values × seeds (--set KEY=V1,V2,…), one
    /// ensemble directory per point; resumable, --shard I/K.
    Sweep(sweep::SweepArgs),
    /// The reproduction table of a run, an ensemble or a sweep point: each quantity of the
    /// paper, its value there, the accepted band, crackle's value ± standard error, verdict.
    VersusPaper(versus::VersusArgs),
    /// Time a stage of the pipeline (benchmark; figures go to docs/performance.md).
    Bench(bench::BenchArgs),
    /// Write the bonded sample for LAMMPS (bpm/sphere data file) and ParaView (VTK).
    Export(export::ExportArgs),
    /// What sets the time step: each beam channel's highest frequency and the grain size
    /// that sets it, and the loading rate that follows.
    Timestep(timestep::TimestepArgs),
    /// Print the resolved configuration as TOML (every parameter, usable with --config).
    Config(ConfigArgs),
}

/// Options every command shares.
#[derive(Debug, Clone, Args)]
pub struct Common {
    /// Starting point of the configuration [default: small].
    #[arg(long, value_enum)]
    pub preset: Option<Preset>,
    /// TOML file laid over the preset (every parameter; unknown keys are rejected).
    #[arg(long, value_name = "FILE.toml")]
    pub config: Option<PathBuf>,
    /// Seed of every random stream [default: 1].
    #[arg(long)]
    pub seed: Option<u64>,
    /// Worker threads, 0 = one per core [default: 0]. Results do not depend on it.
    #[arg(long)]
    pub threads: Option<usize>,
}

/// Stops, before anything is built, a configuration whose sample would not fit this
/// machine's memory (`/proc/meminfo`; where it cannot be read, nothing is checked).
pub fn check_fits(config: &Config) -> Result<()> {
    let Some(total) = machine_memory_bytes() else {
        return Ok(());
    };
    let f = crackle::sample::sedimentation::footprint(config);
    let need = f.grid_bytes.max(0.0) + f.run_bytes.max(0.0);
    if need > 0.8 * total {
        return Err(crackle::Error::Setup(format!(
            "the cylinder of sample.diameter_rmin = {} and sample.height_rmin = {} would hold \
             ≈ {:.2e} grains and need ≈ {:.1} GiB, more than this machine's {:.1} GiB: make it \
             smaller",
            config.sample.diameter_rmin,
            config.sample.height_rmin,
            f.grains,
            need / GIB,
            total / GIB
        ))
        .into());
    }
    Ok(())
}

const GIB: f64 = 1024.0 * 1024.0 * 1024.0;

/// `MemTotal` of `/proc/meminfo`, bytes.
fn machine_memory_bytes() -> Option<f64> {
    let text = std::fs::read_to_string("/proc/meminfo").ok()?;
    let line = text.lines().find(|l| l.starts_with("MemTotal:"))?;
    let kib: f64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kib * 1024.0)
}

impl Common {
    /// Resolves the configuration, checks that its sample fits this machine
    /// ([`check_fits`]) and sets up the thread pool.
    pub fn resolve(&self) -> Result<Config> {
        let config = self.resolve_unchecked()?;
        check_fits(&config)?;
        Ok(config)
    }

    /// [`Common::resolve`] without the memory check (to print a configuration meant for
    /// another machine).
    pub fn resolve_unchecked(&self) -> Result<Config> {
        let text = match &self.config {
            Some(path) => Some(
                std::fs::read_to_string(path).map_err(|e| crackle::Error::Io {
                    path: path.clone(),
                    message: format!("cannot read config file: {e}"),
                })?,
            ),
            None => None,
        };
        let name = self
            .config
            .as_deref()
            .map(Path::display)
            .map(|d| d.to_string());
        let file = match (&name, &text) {
            (Some(n), Some(t)) => Some((n.as_str(), t.as_str())),
            _ => None,
        };
        let overrides = Overrides {
            preset: self.preset,
            seed: self.seed,
            threads: self.threads,
        };
        let config = Config::resolve(file, &overrides)?;
        // The global pool can only be built once; a second command in one process keeps it.
        let _ = rayon::ThreadPoolBuilder::new()
            .num_threads(config.threads)
            .build_global();
        Ok(config)
    }
}

#[derive(Debug, Args)]
struct ConfigArgs {
    #[command(flatten)]
    common: Common,
    /// Print every parameter as a table (key, resolved value, unit, allowed values) instead of
    /// the TOML.
    #[arg(long)]
    params: bool,
}

/// Parses the command line and runs the command.
/// Standard output was closed by its reader: not an error of the command, which ends quietly.
#[derive(Debug, thiserror::Error)]
#[error("standard output closed")]
pub struct StdoutClosed;

/// Writes to standard output; a broken pipe becomes [`StdoutClosed`], any other failure an
/// error.
pub fn write_stdout(args: std::fmt::Arguments) -> Result<()> {
    use std::io::Write;
    match std::io::stdout().lock().write_fmt(args) {
        Err(e) if e.kind() == std::io::ErrorKind::BrokenPipe => Err(StdoutClosed.into()),
        r => Ok(r?),
    }
}

pub fn main() -> Result<()> {
    if let Err(e) = signals::install() {
        eprintln!("crackle: warning: cannot watch for SIGINT and SIGTERM: {e}");
    }
    let cli = match Cli::try_parse() {
        Ok(cli) => cli,
        Err(e) => {
            use clap::error::ErrorKind;
            if matches!(
                e.kind(),
                ErrorKind::DisplayHelp
                    | ErrorKind::DisplayVersion
                    | ErrorKind::DisplayHelpOnMissingArgumentOrSubcommand
            ) {
                e.exit();
            }
            // One line for bad usage, like every other bad input; `--help` has the rest.
            let text = e.to_string();
            let line = text
                .lines()
                .find(|l| !l.trim().is_empty())
                .unwrap_or("bad usage");
            eprintln!(
                "crackle: {} (see --help)",
                line.trim_start_matches("error: ").trim()
            );
            std::process::exit(2);
        }
    };
    match cli.command {
        Command::Sample(args) => sample::run(args),
        Command::Run(args) => run::run(args),
        Command::Analyze(args) => analyze::run(args),
        Command::Bench(args) => bench::run(args),
        Command::Blueprint(args) => blueprint::run(args),
        Command::CheckElastic(args) => check_elastic::run(args),
        Command::Compare(args) => compare::run(args),
        Command::Ensemble(args) => ensemble::run(args),
        Command::Aggregate(args) => ensemble::aggregate_run(args),
        Command::Sweep(args) => sweep::run(args),
        Command::VersusPaper(args) => versus::run(args),
        Command::Export(args) => export::run(args),
        Command::Timestep(args) => timestep::run(args),
        Command::Config(args) => {
            let config = args.common.resolve_unchecked()?;
            if args.params {
                out!("{}", config.parameter_table())?;
            } else {
                out!("{}", config.to_toml())?;
            }
            Ok(())
        }
    }
}
