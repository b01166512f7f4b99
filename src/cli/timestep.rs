//! `crackle timestep`: what sets the time step of a compression run — each beam channel's
//! highest natural frequency, the stability limit it alone would allow, the grain size that
//! sets it — and the loading rate that follows (steps per unit strain, `ε̇` in 1/s).

use anyhow::Result;
use clap::Args;
use crackle::engine::timestep::{channel_limits, gershgorin_frequency, max_frequency};
use crackle::progress::Silent;
use crackle::sample::sediment;

use super::Common;

#[derive(Debug, Args)]
pub struct TimestepArgs {
    #[command(flatten)]
    common: Common,
    /// The sample saved in DIR (by `crackle sample`) instead of a new one.
    #[arg(long, value_name = "DIR")]
    sample: Option<std::path::PathBuf>,
    /// Print one JSON object instead of text.
    #[arg(long)]
    json: bool,
}

pub fn run(args: TimestepArgs) -> Result<()> {
    let config = args.common.resolve()?;
    let packing = match &args.sample {
        Some(dir) => crackle::io::read_packing(dir)?,
        None => sediment(&config, &mut Silent).0,
    };
    let c = crackle::experiment::prepare(&packing, &config)?;
    let e = &c.engine;
    let limits = channel_limits(e.bodies(), e.net());
    // The per-beam limit the step is set from, and the bound on the assembled network's.
    let (omega_beam, omega_net) = (
        max_frequency(e.bodies(), e.net()),
        gershgorin_frequency(e.bodies(), e.net()),
    );
    let dt = e.dt();
    let per_step = config.compression.strain_per_step;
    let r_min = packing.r_min_m;
    if args.json {
        outln!(
            "{}",
            serde_json::to_string_pretty(&serde_json::json!({
                "preset": config.preset.name(),
                "particles": packing.len(),
                "beams": e.net().len(),
                "dt_fraction": config.compression.dt_fraction,
                "dt_rule": config.compression.dt_rule,
                "dt_s": dt,
                "strain_per_step": per_step,
                "steps_per_unit_strain": 1.0 / per_step,
                "strain_rate_per_s": per_step / dt,
                "channels": limits,
                "omega_max_beam": omega_beam,
                "omega_bound_network": omega_net,
                "network_over_beam": omega_net / omega_beam,
            }))?
        )?;
        return Ok(());
    }
    let rule = match config.compression.dt_rule {
        crackle::engine::DtRule::Beam => "2/ω_max (the fastest beam)",
        crackle::engine::DtRule::Network => "2/ω_net (the network's bound)",
    };
    outln!(
        "timestep ({}): {} grains, {} beams; dt = {:.4e} s = {} × {rule}",
        config.preset.name(),
        packing.len(),
        e.net().len(),
        dt,
        config.compression.dt_fraction
    )?;
    outln!("channel    ω_max (rad/s)  2/ω_max (s)  lighter grain (R_min)  beams with ω ≥ ω_max/2")?;
    for l in &limits {
        outln!(
            "{:<10} {:>13.4e}  {:>11.4e}  {:>21.2}  {:>22}",
            l.channel,
            l.omega_max,
            l.dt_limit_s,
            l.radius_m / r_min,
            l.beams_within_half
        )?;
    }
    outln!(
        "network: ω ≤ {omega_net:.4e} rad/s (Gershgorin bound on the assembled beams), {:.3} × the \
         per-beam ω_max; the step is ω_net Δt = {:.3} by it",
        omega_net / omega_beam,
        omega_net * dt
    )?;
    outln!(
        "loading: ε̇Δt = {per_step:e}, {:.3e} steps per unit strain, ε̇ = {:.4e} /s",
        1.0 / per_step,
        per_step / dt
    )?;
    Ok(())
}
