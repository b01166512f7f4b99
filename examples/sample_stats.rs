//! Builds a sample through the library API and prints its packing statistics — the first
//! stage of crackle's flow, without the command line.
//!
//! ```sh
//! cargo run --release --example sample_stats            # preset `small`
//! cargo run --release --example sample_stats -- paper   # the paper's cylinder
//! ```

use crackle::progress::Silent;
use crackle::sample::{packing_stats, sediment};
use crackle::{Config, Overrides, Preset};

fn main() -> anyhow::Result<()> {
    let preset = match std::env::args().nth(1).as_deref() {
        None | Some("small") => Preset::Small,
        Some("paper") => Preset::Paper,
        Some(other) => anyhow::bail!("unknown preset `{other}` (small or paper)"),
    };
    let config = Config::resolve(
        None,
        &Overrides {
            preset: Some(preset),
            ..Overrides::default()
        },
    )?;
    let (packing, report) = sediment(&config, &mut Silent);
    let stats = packing_stats(&packing, &config);
    println!(
        "grains            {} (dropped {}, cut at H0 {})",
        stats.particles, report.dropped, report.cut
    );
    println!(
        "<R>/R_min         {:.3} (distribution: {:.3})",
        stats.mean_radius_rmin, stats.mean_radius_analytic_rmin
    );
    println!(
        "<n_c>             {:.3} (bulk {:.3})",
        stats.mean_contacts, stats.mean_contacts_bulk
    );
    println!(
        "packing fraction  {:.3} (bulk {:.3})",
        stats.packing_fraction, stats.packing_fraction_bulk
    );
    println!(
        "KS distance of R  {:.4} (5 % critical {:.4})",
        stats.radius_ks_distance, stats.radius_ks_critical_5pct
    );
    println!("\n z/R_min   <R>/R_min   <n_c>");
    for (i, z) in stats.radius_vs_height.z_rmin.iter().enumerate() {
        let r = stats.radius_vs_height.mean[i].unwrap_or(f64::NAN);
        let c = stats.contacts_vs_height.mean[i].unwrap_or(f64::NAN);
        println!("{z:8.1} {r:10.2} {c:9.2}");
    }
    Ok(())
}
