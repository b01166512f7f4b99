//! The run's tables (docs/outputs.md): each header once, the writer beside it, and the readers
//! that `crackle analyze` and the ensembles use.

use std::path::Path;

use nalgebra::Vector3;

use super::{field, num, prepare_out_dir, read_table, write_atomic, write_json};
use crate::error::{Error, Result};

/// Header of `stress_strain.csv` (units in docs/outputs.md).
pub const STRESS_STRAIN_HEADER: &str =
    "step,time_s,strain,stress_pa,damage,broken_beams,kinetic_energy_j,contact_pairs";
/// Header of `breaks.csv`.
pub const BREAKS_HEADER: &str =
    "step,time_s,strain,beam,grain_a,grain_b,x,y,z,dominant,energy_j,burst";
/// Header of `bursts.csv`.
pub const BURSTS_HEADER: &str =
    "id,size,first_step,last_step,time_s,duration_s,energy_j,waiting_time_s,x,y,z,strain";
/// Header of `fragments.csv`.
pub const FRAGMENTS_HEADER: &str = "id,particles,mass_kg,mass_fraction,x,y,z";

/// `stress_strain.csv`.
pub fn stress_strain_csv(curve: &[crate::compression::StressPoint]) -> String {
    let mut s = String::with_capacity(curve.len() * 120);
    s.push_str(STRESS_STRAIN_HEADER);
    s.push('\n');
    for p in curve {
        s.push_str(&format!(
            "{},{},{},{},{},{},{},{}\n",
            p.step,
            num(p.time_s),
            num(p.strain),
            num(p.stress_pa),
            num(p.damage),
            p.broken_beams,
            num(p.kinetic_energy_j),
            p.contact_pairs
        ));
    }
    s
}

/// `breaks.csv`: one row per broken beam, in time order, with the burst it belongs to.
pub fn breaks_csv(run: &crate::experiment::RunResult) -> String {
    let r = &run.record;
    let dt = r.dt_secs;
    let breaks = &r.breaks;
    let mut burst_of = vec![0usize; breaks.len()];
    for b in &run.bursts {
        for slot in &mut burst_of[b.first_break..b.first_break + b.size] {
            *slot = b.id;
        }
    }
    let mut s = String::with_capacity(breaks.len() * 160);
    s.push_str(BREAKS_HEADER);
    s.push('\n');
    for (b, burst) in breaks.iter().zip(burst_of) {
        let k = b.beam as usize;
        let dominant = match b.dominant {
            crate::bonds::beam::Dominant::Stretching => "stretching",
            crate::bonds::beam::Dominant::Bending => "bending",
        };
        s.push_str(&format!(
            "{},{},{},{},{},{},{},{},{},{dominant},{},{burst}\n",
            b.step,
            num(b.step as f64 * dt),
            num(r.strain_at(b.step as f64)),
            b.beam,
            r.beam_a[k],
            r.beam_b[k],
            num(b.midpoint[0]),
            num(b.midpoint[1]),
            num(b.midpoint[2]),
            num(b.energy_j),
        ));
    }
    s
}

/// `bursts.csv`.
pub fn bursts_csv(bursts: &[crate::analysis::bursts::Burst]) -> String {
    let mut s = String::with_capacity(bursts.len() * 160);
    s.push_str(BURSTS_HEADER);
    s.push('\n');
    for b in bursts {
        s.push_str(&format!(
            "{},{},{},{},{},{},{},{},{},{},{},{}\n",
            b.id,
            b.size,
            b.first_step,
            b.last_step,
            num(b.time_s),
            num(b.duration_s),
            num(b.energy_j),
            num(b.waiting_time_s),
            num(b.position[0]),
            num(b.position[1]),
            num(b.position[2]),
            num(b.strain)
        ));
    }
    s
}

/// Header of `grains.csv`: one grain a row, at its position at the start of the loading.
pub const GRAINS_HEADER: &str = "id,x,y,z,radius,role,fragment";

/// `grains.csv`: each grain's initial position and radius (m), its role in the loading
/// (`free`, `bottom`, `top`) and the fragment it belongs to at the end (the id of
/// `fragments.csv`): the reassembled sample of the paper's Fig. 4.
pub fn grains_csv(
    record: &crate::compression::RunRecord,
    fragments: &crate::analysis::fragments::Fragments,
) -> String {
    use crate::compression::Role;
    let p = &record.initial_positions;
    let r = &record.radius;
    let mut s = String::with_capacity(p.len() * 90);
    s.push_str(GRAINS_HEADER);
    s.push('\n');
    for i in 0..p.len() {
        let role = match record.roles[i] {
            Role::Free => "free",
            Role::Bottom => "bottom",
            Role::Top => "top",
        };
        s.push_str(&format!(
            "{i},{},{},{},{},{role},{}\n",
            num(p[i].x),
            num(p[i].y),
            num(p[i].z),
            num(r[i]),
            fragments.of_grain[i]
        ));
    }
    s
}

/// What `grains.csv` holds: each grain's initial position (m), radius (m) and fragment id.
#[derive(Debug, Clone, PartialEq)]
pub struct GrainTable {
    /// Positions at the start of the loading, m.
    pub positions: Vec<Vector3<f64>>,
    /// Radii, m.
    pub radii: Vec<f64>,
    /// Fragment of each grain at the end (ids of fragments.csv).
    pub fragment: Vec<usize>,
    /// Role of each grain in the loading.
    pub role: Vec<crate::compression::Role>,
}

/// Reads `grains.csv`.
pub fn read_grains(path: &Path) -> Result<GrainTable> {
    let rows = read_table(path, GRAINS_HEADER)?;
    let mut t = GrainTable {
        positions: Vec::with_capacity(rows.len()),
        radii: Vec::with_capacity(rows.len()),
        fragment: Vec::with_capacity(rows.len()),
        role: Vec::with_capacity(rows.len()),
    };
    for (i, r) in rows.iter().enumerate() {
        let f = |c: &str| field::<f64>(path, GRAINS_HEADER, r, i + 2, c);
        t.positions.push(Vector3::new(f("x")?, f("y")?, f("z")?));
        t.radii.push(f("radius")?);
        t.fragment
            .push(field::<usize>(path, GRAINS_HEADER, r, i + 2, "fragment")?);
        let role = field::<String>(path, GRAINS_HEADER, r, i + 2, "role")?;
        t.role.push(match role.as_str() {
            "free" => crate::compression::Role::Free,
            "bottom" => crate::compression::Role::Bottom,
            "top" => crate::compression::Role::Top,
            other => {
                return Err(Error::Format {
                    path: path.to_path_buf(),
                    message: format!(
                        "line {}: column `role`: expected free, bottom or top, found `{other}`",
                        i + 2
                    ),
                });
            }
        });
    }
    Ok(t)
}

/// The grains `(grain_a, grain_b)` of every broken beam in `breaks.csv`.
pub fn read_broken_pairs(path: &Path) -> Result<Vec<(usize, usize)>> {
    let rows = read_table(path, BREAKS_HEADER)?;
    rows.iter()
        .enumerate()
        .map(|(i, r)| {
            Ok((
                field::<usize>(path, BREAKS_HEADER, r, i + 2, "grain_a")?,
                field::<usize>(path, BREAKS_HEADER, r, i + 2, "grain_b")?,
            ))
        })
        .collect()
}

/// `fragments.csv`, by decreasing mass.
pub fn fragments_csv(fragments: &crate::analysis::fragments::Fragments) -> String {
    let mut s = String::with_capacity(fragments.list.len() * 100);
    s.push_str(FRAGMENTS_HEADER);
    s.push('\n');
    for f in &fragments.list {
        s.push_str(&format!(
            "{},{},{},{},{},{},{}\n",
            f.id,
            f.particles,
            num(f.mass_kg),
            num(f.mass_fraction),
            num(f.centre[0]),
            num(f.centre[1]),
            num(f.centre[2])
        ));
    }
    s
}

/// Writes the run's tables and `summary.json` into `dir`.
pub fn write_run(dir: &Path, run: &crate::experiment::RunResult) -> Result<()> {
    prepare_out_dir(dir)?;
    write_atomic(
        &dir.join("stress_strain.csv"),
        stress_strain_csv(&run.record.curve).as_bytes(),
    )?;
    write_atomic(&dir.join("breaks.csv"), breaks_csv(run).as_bytes())?;
    write_atomic(&dir.join("bursts.csv"), bursts_csv(&run.bursts).as_bytes())?;
    write_atomic(
        &dir.join("fragments.csv"),
        fragments_csv(&run.fragments).as_bytes(),
    )?;
    write_atomic(
        &dir.join("grains.csv"),
        grains_csv(&run.record, &run.fragments).as_bytes(),
    )?;
    let records: Vec<crate::analysis::crackling::BurstRecord> =
        run.bursts.iter().map(Into::into).collect();
    write_stats(dir, &records, &run.stats)?;
    write_json(&dir.join("summary.json"), &run.summary)
}

/// Header of `windows.csv` and `strain_bins.csv`.
pub const WINDOWS_HEADER: &str = "index,events,mean_strain,strain_lo,strain_hi,xi,xi_se,b_value,mean_size,mean_waiting_time_s,mean_distance_d0,d2,d2_se";
/// Header of `correlation.csv`.
pub const CORRELATION_HEADER: &str = "window,mean_strain,r_m,c";
/// Header of `burst_series.csv`.
pub const BURST_SERIES_HEADER: &str = "id,strain,size,moving_average_size";

/// `windows.csv` / `strain_bins.csv`.
pub fn windows_csv(windows: &[crate::analysis::crackling::Window]) -> String {
    let mut s = String::from(WINDOWS_HEADER);
    s.push('\n');
    for w in windows {
        s.push_str(&format!(
            "{},{},{},{},{},{},{},{},{},{},{},{},{}\n",
            w.index,
            w.events,
            num(w.mean_strain),
            num(w.strain_lo),
            num(w.strain_hi),
            num(w.xi),
            num(w.xi_se),
            num(w.b_value),
            num(w.mean_size),
            num(w.mean_waiting_time_s),
            num(w.mean_distance_d0),
            num(w.d2),
            num(w.d2_se)
        ));
    }
    s
}

/// `burst_series.csv`: each burst's strain and size with the moving average of the size.
pub fn burst_series_csv(
    bursts: &[crate::analysis::crackling::BurstRecord],
    stats: &crate::analysis::crackling::CracklingStats,
) -> String {
    let mut s = String::from(BURST_SERIES_HEADER);
    s.push('\n');
    for (i, (b, m)) in bursts.iter().zip(&stats.moving_average_size).enumerate() {
        s.push_str(&format!("{i},{},{},{}\n", num(b.strain), b.size, num(*m)));
    }
    s
}

/// Writes the statistics' tables into `dir`.
pub fn write_stats(
    dir: &Path,
    bursts: &[crate::analysis::crackling::BurstRecord],
    stats: &crate::analysis::crackling::CracklingStats,
) -> Result<()> {
    write_atomic(
        &dir.join("windows.csv"),
        windows_csv(&stats.windows).as_bytes(),
    )?;
    write_atomic(
        &dir.join("strain_bins.csv"),
        windows_csv(&stats.strain_bins).as_bytes(),
    )?;
    let mut c = String::from(CORRELATION_HEADER);
    c.push('\n');
    for (w, values) in stats.windows.iter().zip(&stats.correlation) {
        for (r, v) in stats.correlation_radii.iter().zip(values) {
            c.push_str(&format!(
                "{},{},{},{}\n",
                w.index,
                num(w.mean_strain),
                num(*r),
                num(*v)
            ));
        }
    }
    write_atomic(&dir.join("correlation.csv"), c.as_bytes())?;
    write_atomic(
        &dir.join("burst_series.csv"),
        burst_series_csv(bursts, stats).as_bytes(),
    )
}

/// Reads `bursts.csv` back as the statistics' records.
pub fn read_bursts(path: &Path) -> Result<Vec<crate::analysis::crackling::BurstRecord>> {
    let rows = read_table(path, BURSTS_HEADER)?;
    rows.iter()
        .enumerate()
        .map(|(i, r)| {
            let f = |c: &str| field::<f64>(path, BURSTS_HEADER, r, i + 2, c);
            Ok(crate::analysis::crackling::BurstRecord {
                size: field::<usize>(path, BURSTS_HEADER, r, i + 2, "size")?,
                strain: f("strain")?,
                energy_j: f("energy_j")?,
                duration_s: f("duration_s")?,
                waiting_time_s: f("waiting_time_s")?,
                position: [f("x")?, f("y")?, f("z")?],
            })
        })
        .collect()
}

/// Reads the masses of `fragments.csv` (kg, in the file's order).
pub fn read_fragment_masses(path: &Path) -> Result<Vec<crate::analysis::crackling::FragmentSize>> {
    let rows = read_table(path, FRAGMENTS_HEADER)?;
    rows.iter()
        .enumerate()
        .map(|(i, r)| {
            Ok(crate::analysis::crackling::FragmentSize {
                mass_kg: field::<f64>(path, FRAGMENTS_HEADER, r, i + 2, "mass_kg")?,
                particles: field::<usize>(path, FRAGMENTS_HEADER, r, i + 2, "particles")?,
            })
        })
        .collect()
}

/// Reads what the ensemble's pooling needs of a finished run in `dir` (its `summary.json`,
/// `bursts.csv` and `fragments.csv`).
pub fn read_sample_data(dir: &Path) -> Result<crate::ensemble::SampleData> {
    let path = dir.join("summary.json");
    let v: serde_json::Value = super::read_json(&path, "valid JSON")?;
    let number = |key: &str| -> Result<f64> {
        match v.get(key) {
            Some(serde_json::Value::Null) => Ok(f64::NAN),
            Some(x) => x.as_f64().ok_or_else(|| Error::Format {
                path: path.clone(),
                message: format!("key `{key}`: expected a number"),
            }),
            None => Err(Error::Format {
                path: path.clone(),
                message: format!("key `{key}` missing"),
            }),
        }
    };
    Ok(crate::ensemble::SampleData {
        seed: number("seed")? as u64,
        bursts: read_bursts(&dir.join("bursts.csv"))?,
        fragments: read_fragment_masses(&dir.join("fragments.csv"))?,
        beams: number("beams")? as usize,
        diameter_m: number("diameter_m")?,
        peak_strain: number("peak_strain")?,
        peak_stress_pa: number("peak_stress_pa")?,
        youngs_modulus_pa: number("youngs_modulus_pa")?,
        xi_all: number("xi_all")?,
        band_angle_deg: number("band_angle_deg")?,
        scalars: {
            let opt = |key: &str| v.get(key).and_then(|x| x.as_f64()).unwrap_or(f64::NAN);
            let count = |key: &str| v.get(key).and_then(|x| x.as_u64()).unwrap_or(0) as usize;
            crate::ensemble::SampleScalars {
                particles: count("particles"),
                final_stress_pa: opt("final_stress_pa"),
                largest_fragment_mass_fraction: opt("largest_fragment_mass_fraction"),
                second_fragment_mass_fraction: opt("second_fragment_mass_fraction"),
                largest_fragment_bridge_beams: opt("largest_fragment_bridge_beams"),
                band_width_diameters: opt("band_width_diameters"),
                band_localization: opt("band_localization"),
                band_slab_mass_fraction: opt("band_slab_mass_fraction"),
                band_surface_angle_deg: opt("band_surface_angle_deg"),
                final_damage: opt("final_damage"),
                largest_burst: count("largest_burst"),
                largest_burst_strain: opt("largest_burst_strain"),
                nu_energy: opt("nu_energy"),
            }
        },
    })
}

/// Header of `aggregate_windows.csv` and `aggregate_strain_bins.csv`.
pub const POOLED_GROUPS_HEADER: &str = "index,samples,events,strain_ratio_lo,strain_ratio_hi,xi_pooled,xi_pooled_se,xi_mean,xi_se,mean_distance_d0,mean_distance_d0_se,mean_waiting_time_s,mean_waiting_time_s_se,d2_mean,d2_se,strain_ratio_mean";

/// `aggregate_windows.csv` / `aggregate_strain_bins.csv`: one row per pooled group.
pub fn pooled_groups_csv(groups: &[crate::ensemble::PooledGroup]) -> String {
    let mut s = format!("{POOLED_GROUPS_HEADER}\n");
    for g in groups {
        let cells = [
            num(g.strain_ratio_lo),
            num(g.strain_ratio_hi),
            num(g.xi_pooled),
            num(g.xi_pooled_se),
            num(g.xi.mean),
            num(g.xi.se),
            num(g.mean_distance_d0.mean),
            num(g.mean_distance_d0.se),
            num(g.mean_waiting_time_s.mean),
            num(g.mean_waiting_time_s.se),
            num(g.d2.mean),
            num(g.d2.se),
            num(g.strain_ratio.mean),
        ];
        s.push_str(&format!(
            "{},{},{},{}\n",
            g.index,
            g.samples,
            g.events,
            cells.join(",")
        ));
    }
    s
}
