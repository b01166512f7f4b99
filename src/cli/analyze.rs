//! `crackle analyze DIR`: the crackling-noise statistics from a run's tables alone
//! (`bursts.csv`, `fragments.csv`, `summary.json`): updates the statistics' keys of
//! `summary.json` and rewrites `windows.csv`, `strain_bins.csv`, `correlation.csv` and
//! `burst_series.csv`. The settings are the run's own (`DIR/config.toml`), with `--config`
//! laid over them (e.g. another `[bursts]` window); a run written before crackle saved its
//! settings falls back to the flags.

use std::path::PathBuf;
use std::time::Instant;

use anyhow::Result;
use clap::Args;
use crackle::analysis::crackling::crackling_stats;
use crackle::io::{read_bursts, read_fragment_masses, write_atomic, write_stats};

use super::Common;

/// The damage band of the reassembled sample `g` (grains of density `density`), whose
/// fragments are `fragments` (by decreasing mass, as fragments.csv).
fn band_of(
    g: &crackle::io::GrainTable,
    fragments: &[crackle::analysis::crackling::FragmentSize],
    density: f64,
    path: &std::path::Path,
) -> Result<Option<crackle::analysis::fragments::Band>> {
    use crackle::analysis::fragments::{Fragment, Fragments, damage_band};
    if let Some(&bad) = g.fragment.iter().find(|&&f| f >= fragments.len()) {
        return Err(crackle::Error::Format {
            path: path.to_path_buf(),
            message: format!(
                "fragment {bad} is not in fragments.csv ({} fragments)",
                fragments.len()
            ),
        }
        .into());
    }
    let frags = Fragments {
        list: fragments
            .iter()
            .enumerate()
            .map(|(id, f)| Fragment {
                id,
                particles: f.particles,
                mass_kg: f.mass_kg,
                mass_fraction: 0.0,
                centre: [0.0; 3],
            })
            .collect(),
        of_grain: g.fragment.clone(),
    };
    let mass: Vec<f64> = g
        .radii
        .iter()
        .map(|&r| crackle::engine::grain_mass(density, r))
        .collect();
    Ok(damage_band(&frags, &g.positions, &mass, &g.radii))
}

/// The fewest intact beams tying the largest fragment's two clamped layers together (see
/// `largest_fragment_bridge_beams`), from the run's network rebuilt from `grains.csv` with the
/// run's `[bonds]` — the same bits as the run's, checked: as many beams as the summary says,
/// and every broken pair of breaks.csv one of them. `Some(None)` when the sample has split;
/// `None` (the key left as it is) when the network cannot be rebuilt to match.
fn bridge_of(
    g: &crackle::io::GrainTable,
    broken: &[(usize, usize)],
    config: &crackle::Config,
    beams: usize,
    dir: &std::path::Path,
) -> Option<Option<usize>> {
    use crackle::compression::Role;
    let packing = crackle::sample::Packing {
        positions: g.positions.clone(),
        radii: g.radii.clone(),
        diameter_m: 0.0,
        height_m: 0.0,
        r_min_m: config.sample.r_min_m,
    };
    let mut net = crackle::bonds::network::BeamNetwork::for_packing(
        &packing,
        &config.material,
        &config.bonds,
    )
    .ok()?;
    let index: std::collections::HashMap<(u32, u32), usize> = (0..net.len())
        .map(|k| ((net.a[k].min(net.b[k]), net.a[k].max(net.b[k])), k))
        .collect();
    let mut matched = net.len() == beams;
    for &(a, b) in broken {
        let key = ((a.min(b)) as u32, (a.max(b)) as u32);
        match index.get(&key) {
            Some(&k) => net.intact[k] = false,
            None => matched = false,
        }
    }
    if !matched {
        eprintln!(
            "analyze: the network rebuilt from {} is not the run's: \
             largest_fragment_bridge_beams left as it was",
            dir.join("grains.csv").display()
        );
        return None;
    }
    let of_role = |r: Role| -> Vec<u32> {
        (0..g.role.len() as u32)
            .filter(|&i| g.role[i as usize] == r)
            .collect()
    };
    Some(crackle::analysis::fragments::bridge_beams(
        (&net).into(),
        &g.fragment,
        0,
        &of_role(Role::Top),
        &of_role(Role::Bottom),
        crackle::analysis::fragments::BRIDGE_COUNT_CAP,
    ))
}

/// The settings of the run in `args.dir`: its `config.toml`, with `--config`, `--threads`
/// laid over it; `--preset` and `--seed` would change what the run was and are refused.
fn run_config(args: &AnalyzeArgs) -> Result<crackle::Config> {
    let path = args.dir.join(crackle::io::CONFIG_FILE);
    if !path.exists() {
        // A run of an older crackle (a directory with no run at all fails below).
        if !args.quiet && args.dir.join("summary.json").exists() {
            eprintln!(
                "analyze: {} has no {}: using the settings of the command line",
                args.dir.display(),
                crackle::io::CONFIG_FILE
            );
        }
        return args.common.resolve();
    }
    if args.common.preset.is_some() || args.common.seed.is_some() {
        return Err(crackle::Error::Setup(format!(
            "--preset and --seed do not apply to analyze: {} holds the run's own settings",
            path.display()
        ))
        .into());
    }
    let base = crackle::io::read_config(&path)?;
    let text = match &args.common.config {
        Some(p) => Some((
            p.display().to_string(),
            std::fs::read_to_string(p).map_err(|e| crackle::Error::Io {
                path: p.clone(),
                message: format!("cannot read config file: {e}"),
            })?,
        )),
        None => None,
    };
    let config = base.overlay(
        text.as_ref().map(|(n, t)| (n.as_str(), t.as_str())),
        &crackle::Overrides {
            threads: args.common.threads,
            ..Default::default()
        },
    )?;
    let _ = rayon::ThreadPoolBuilder::new()
        .num_threads(config.threads)
        .build_global();
    Ok(config)
}

/// Cross-checks `bursts.csv` against the run's summary, so that a table cut at a line
/// boundary or from another run is refused instead of analysed: every break is in one burst
/// (the sizes add up to `broken_beams`), the rows are the summary's `bursts`, and no burst is
/// larger than the network.
fn check_bursts(
    bursts: &[crackle::analysis::crackling::BurstRecord],
    summary: &RunKeys,
    path: &std::path::Path,
) -> Result<()> {
    let beams = summary.beams;
    let bad = |message: String| -> anyhow::Error {
        crackle::Error::Format {
            path: path.to_path_buf(),
            message,
        }
        .into()
    };
    if let Some((i, b)) = bursts.iter().enumerate().find(|(_, b)| b.size > beams) {
        return Err(bad(format!(
            "line {}: a burst of {} beams, but the network has {beams} (summary.json)",
            i + 2,
            b.size
        )));
    }
    if let Some(n) = summary.bursts
        && n != bursts.len() as u64
    {
        return Err(bad(format!(
            "{} bursts, but summary.json has `bursts` = {n}: the table was cut short or \
             belongs to another run",
            bursts.len()
        )));
    }
    let total: usize = bursts.iter().map(|b| b.size).sum();
    if let Some(n) = summary.broken_beams
        && n != total as u64
    {
        return Err(bad(format!(
            "the bursts hold {total} breaks, but summary.json has `broken_beams` = {n}: the \
             table was altered or belongs to another run"
        )));
    }
    Ok(())
}

/// What `crackle analyze` reads of the run's `summary.json` (the rest it keeps as it is).
#[derive(serde::Deserialize)]
struct RunKeys {
    beams: usize,
    diameter_m: f64,
    bursts: Option<u64>,
    broken_beams: Option<u64>,
}

#[derive(Debug, Args)]
pub struct AnalyzeArgs {
    #[command(flatten)]
    common: Common,
    /// A directory written by `crackle run`.
    #[arg(value_name = "DIR")]
    dir: PathBuf,
    /// No progress output.
    #[arg(long, short)]
    quiet: bool,
}

pub fn run(args: AnalyzeArgs) -> Result<()> {
    let config = run_config(&args)?;
    let started = Instant::now();
    let summary_path = args.dir.join("summary.json");
    let mut summary: serde_json::Value = crackle::io::read_json(&summary_path, "valid JSON")?;
    let counts: RunKeys =
        serde_json::from_value(summary.clone()).map_err(|e| crackle::Error::Format {
            path: summary_path.clone(),
            message: format!("not a run's summary: {e}"),
        })?;
    let (beams, diameter) = (counts.beams, counts.diameter_m);
    let bursts_path = args.dir.join("bursts.csv");
    let bursts = read_bursts(&bursts_path)?;
    check_bursts(&bursts, &counts, &bursts_path)?;
    let masses = read_fragment_masses(&args.dir.join("fragments.csv"))?;
    let params = crackle::experiment::stats_params(&config, beams, diameter);
    let stats = crackling_stats(&bursts, &masses, &params);
    write_stats(&args.dir, &bursts, &stats)?;
    let mut fields = vec![serde_json::to_value(stats.summary()).expect("statistics serialise")];
    // The damage band from the reassembled sample, when the run wrote it.
    let grains_path = args.dir.join("grains.csv");
    if grains_path.exists() {
        let g = crackle::io::read_grains(&grains_path)?;
        let broken = crackle::io::read_broken_pairs(&args.dir.join("breaks.csv"))?;
        let band = band_of(&g, &masses, config.material.density_kg_m3, &grains_path)?;
        let mass: Vec<f64> = g
            .radii
            .iter()
            .map(|&r| crackle::engine::grain_mass(config.material.density_kg_m3, r))
            .collect();
        let keys =
            crackle::experiment::BandSummary::of(band.as_ref(), &g.positions, &mass, &broken);
        fields.push(serde_json::to_value(keys).expect("band keys serialise"));
        if let Some(bridge) = bridge_of(&g, &broken, &config, beams, &args.dir) {
            fields.push(serde_json::json!({ "largest_fragment_bridge_beams": bridge }));
        }
    }
    for value in fields {
        if let (Some(map), serde_json::Value::Object(new)) = (summary.as_object_mut(), value) {
            for (k, v) in new {
                map.insert(k, v);
            }
        }
    }
    let json = serde_json::to_string_pretty(&summary).expect("summary serialises");
    write_atomic(&summary_path, format!("{json}\n").as_bytes())?;
    if !args.quiet {
        let s = stats.summary();
        eprintln!(
            "analyze: {} bursts, ξ = {:.3} ± {:.3} (b = {:.3}), Δ* = {:.0}, {} windows (cutoff {}), ν_E = {:.3}, τ = {:.3}; {:.2} s",
            bursts.len(),
            s.xi_all,
            s.xi_all_se,
            s.b_value_all,
            s.cutoff_size,
            s.xi_windows.len(),
            s.window_cutoff,
            s.nu_energy,
            s.tau_fragments,
            started.elapsed().as_secs_f64()
        );
    }
    Ok(())
}
