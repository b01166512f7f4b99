//! The run's tables (docs/outputs.md): each header once, the writer beside it, and the readers
//! that `crackle analyze` and the ensembles use.

use std::path::Path;

use nalgebra::Vector3;

use super::rows::{
    BreakRow, BurstRow, BurstSeriesRow, CorrelationRow, FragmentRow, GrainEndRow, GrainRow,
    PooledGroupRow, StressStrainRow, WindowRow, read_rows, to_csv,
};
use super::{prepare_out_dir, write_atomic, write_json};
use crate::error::Result;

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
    to_csv(
        STRESS_STRAIN_HEADER,
        curve.iter().map(|p| StressStrainRow {
            step: p.step,
            time_s: p.time_s.into(),
            strain: p.strain.into(),
            stress_pa: p.stress_pa.into(),
            damage: p.damage.into(),
            broken_beams: p.broken_beams,
            kinetic_energy_j: p.kinetic_energy_j.into(),
            contact_pairs: p.contact_pairs,
        }),
    )
}

/// `breaks.csv`: one row per broken beam, in time order, with the burst it belongs to.
pub fn breaks_csv(run: &crate::experiment::RunResult) -> String {
    let r = &run.record;
    let breaks = &r.breaks;
    let mut burst_of = vec![0usize; breaks.len()];
    for b in &run.bursts {
        for slot in &mut burst_of[b.first_break..b.first_break + b.size] {
            *slot = b.id;
        }
    }
    to_csv(
        BREAKS_HEADER,
        breaks.iter().zip(burst_of).map(|(b, burst)| {
            let k = b.beam as usize;
            BreakRow {
                step: b.step,
                time_s: (b.step as f64 * r.dt_secs).into(),
                strain: r.strain_at(b.step as f64).into(),
                beam: b.beam,
                grain_a: r.original_ids[r.beam_a[k] as usize] as usize,
                grain_b: r.original_ids[r.beam_b[k] as usize] as usize,
                x: b.midpoint[0].into(),
                y: b.midpoint[1].into(),
                z: b.midpoint[2].into(),
                dominant: b.dominant,
                energy_j: b.energy_j.into(),
                burst,
            }
        }),
    )
}

/// `bursts.csv`.
pub fn bursts_csv(bursts: &[crate::analysis::bursts::Burst]) -> String {
    to_csv(
        BURSTS_HEADER,
        bursts.iter().map(|b| BurstRow {
            id: b.id,
            size: b.size,
            first_step: b.first_step,
            last_step: b.last_step,
            time_s: b.time_s.into(),
            duration_s: b.duration_s.into(),
            energy_j: b.energy_j.into(),
            waiting_time_s: b.waiting_time_s.into(),
            x: b.position[0].into(),
            y: b.position[1].into(),
            z: b.position[2].into(),
            strain: b.strain.into(),
        }),
    )
}

/// Header of `grains.csv`: one grain a row, at its position at the start of the loading.
pub const GRAINS_HEADER: &str = "id,x,y,z,radius,role,fragment";

/// The engine's index of each grain, by the grain's id in the sample: the per-grain tables
/// have a row per grain by its id, wherever the engine kept it.
fn engine_index_by_id(record: &crate::compression::RunRecord) -> impl Iterator<Item = usize> {
    let mut at = vec![0usize; record.original_ids.len()];
    for (i, &id) in record.original_ids.iter().enumerate() {
        at[id as usize] = i;
    }
    at.into_iter()
}

/// `grains.csv`: each grain's initial position and radius (m), its role in the loading
/// (`free`, `bottom`, `top`) and the fragment it belongs to at the end (the id of
/// `fragments.csv`): the reassembled sample of the paper's Fig. 4.
pub fn grains_csv(
    record: &crate::compression::RunRecord,
    fragments: &crate::analysis::fragments::Fragments,
) -> String {
    let (p, r) = (&record.initial_positions, &record.radius);
    to_csv(
        GRAINS_HEADER,
        engine_index_by_id(record)
            .enumerate()
            .map(|(id, i)| GrainRow {
                id,
                x: p[i].x.into(),
                y: p[i].y.into(),
                z: p[i].z.into(),
                radius: r[i].into(),
                role: record.roles[i],
                fragment: fragments.of_grain[i],
            }),
    )
}

/// Header of `grains_end.csv`: one grain a row, at its position when the run ended.
pub const GRAINS_END_HEADER: &str = "id,x,y,z";

/// `grains_end.csv`: each grain's position (m) at the run's last step, a row per grain by its
/// id in the sample as in `grains.csv`: with it, the displacement field of the failed sample.
pub fn grains_end_csv(record: &crate::compression::RunRecord) -> String {
    let p = &record.final_positions;
    to_csv(
        GRAINS_END_HEADER,
        engine_index_by_id(record)
            .enumerate()
            .map(|(id, i)| GrainEndRow {
                id,
                x: p[i].x.into(),
                y: p[i].y.into(),
                z: p[i].z.into(),
            }),
    )
}

/// Reads `grains_end.csv`: each grain's position at the run's end (m), by grain id.
pub fn read_grains_end(path: &Path) -> Result<Vec<Vector3<f64>>> {
    let rows: Vec<GrainEndRow> = read_rows(path, GRAINS_END_HEADER)?;
    Ok(rows
        .iter()
        .map(|r| Vector3::new(r.x.0, r.y.0, r.z.0))
        .collect())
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
    let rows: Vec<GrainRow> = read_rows(path, GRAINS_HEADER)?;
    Ok(GrainTable {
        positions: rows
            .iter()
            .map(|r| Vector3::new(r.x.0, r.y.0, r.z.0))
            .collect(),
        radii: rows.iter().map(|r| r.radius.0).collect(),
        fragment: rows.iter().map(|r| r.fragment).collect(),
        role: rows.iter().map(|r| r.role).collect(),
    })
}

/// The grains `(grain_a, grain_b)` of every broken beam in `breaks.csv`.
pub fn read_broken_pairs(path: &Path) -> Result<Vec<(usize, usize)>> {
    let rows: Vec<BreakRow> = read_rows(path, BREAKS_HEADER)?;
    Ok(rows.iter().map(|r| (r.grain_a, r.grain_b)).collect())
}

/// `fragments.csv`, by decreasing mass.
pub fn fragments_csv(fragments: &crate::analysis::fragments::Fragments) -> String {
    to_csv(
        FRAGMENTS_HEADER,
        fragments.list.iter().map(|f| FragmentRow {
            id: f.id,
            particles: f.particles,
            mass_kg: f.mass_kg.into(),
            mass_fraction: f.mass_fraction.into(),
            x: f.centre[0].into(),
            y: f.centre[1].into(),
            z: f.centre[2].into(),
        }),
    )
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
    write_atomic(
        &dir.join("grains_end.csv"),
        grains_end_csv(&run.record).as_bytes(),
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
    to_csv(
        WINDOWS_HEADER,
        windows.iter().map(|w| WindowRow {
            index: w.index,
            events: w.events,
            mean_strain: w.mean_strain.into(),
            strain_lo: w.strain_lo.into(),
            strain_hi: w.strain_hi.into(),
            xi: w.xi.into(),
            xi_se: w.xi_se.into(),
            b_value: w.b_value.into(),
            mean_size: w.mean_size.into(),
            mean_waiting_time_s: w.mean_waiting_time_s.into(),
            mean_distance_d0: w.mean_distance_d0.into(),
            d2: w.d2.into(),
            d2_se: w.d2_se.into(),
        }),
    )
}

/// `burst_series.csv`: each burst's strain and size with the moving average of the size.
pub fn burst_series_csv(
    bursts: &[crate::analysis::crackling::BurstRecord],
    stats: &crate::analysis::crackling::CracklingStats,
) -> String {
    to_csv(
        BURST_SERIES_HEADER,
        bursts
            .iter()
            .zip(&stats.moving_average_size)
            .enumerate()
            .map(|(i, (b, m))| BurstSeriesRow {
                id: i,
                strain: b.strain.into(),
                size: b.size,
                moving_average_size: (*m).into(),
            }),
    )
}

/// `correlation.csv`: each window's correlation integral `C(r)`, a row per radius.
pub fn correlation_csv(stats: &crate::analysis::crackling::CracklingStats) -> String {
    to_csv(
        CORRELATION_HEADER,
        stats
            .windows
            .iter()
            .zip(&stats.correlation)
            .flat_map(|(w, values)| {
                stats
                    .correlation_radii
                    .iter()
                    .zip(values)
                    .map(move |(r, v)| CorrelationRow {
                        window: w.index,
                        mean_strain: w.mean_strain.into(),
                        r_m: (*r).into(),
                        c: (*v).into(),
                    })
            }),
    )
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
    write_atomic(
        &dir.join("correlation.csv"),
        correlation_csv(stats).as_bytes(),
    )?;
    write_atomic(
        &dir.join("burst_series.csv"),
        burst_series_csv(bursts, stats).as_bytes(),
    )
}

/// Reads `bursts.csv` back as the statistics' records.
pub fn read_bursts(path: &Path) -> Result<Vec<crate::analysis::crackling::BurstRecord>> {
    let rows: Vec<BurstRow> = read_rows(path, BURSTS_HEADER)?;
    Ok(rows
        .iter()
        .map(|r| crate::analysis::crackling::BurstRecord {
            size: r.size,
            strain: r.strain.0,
            energy_j: r.energy_j.0,
            duration_s: r.duration_s.0,
            waiting_time_s: r.waiting_time_s.0,
            position: [r.x.0, r.y.0, r.z.0],
        })
        .collect())
}

/// Reads the masses of `fragments.csv` (kg, in the file's order).
pub fn read_fragment_masses(path: &Path) -> Result<Vec<crate::analysis::crackling::FragmentSize>> {
    let rows: Vec<FragmentRow> = read_rows(path, FRAGMENTS_HEADER)?;
    Ok(rows
        .iter()
        .map(|r| crate::analysis::crackling::FragmentSize {
            mass_kg: r.mass_kg.0,
            particles: r.particles,
        })
        .collect())
}

/// What the ensemble's pooling reads of a run's `summary.json` (NaN where it holds `null`).
#[derive(serde::Deserialize)]
struct SampleSummary {
    seed: u64,
    beams: usize,
    #[serde(deserialize_with = "crate::ensemble::nan_if_null")]
    diameter_m: f64,
    #[serde(deserialize_with = "crate::ensemble::nan_if_null")]
    peak_strain: f64,
    #[serde(deserialize_with = "crate::ensemble::nan_if_null")]
    peak_stress_pa: f64,
    #[serde(deserialize_with = "crate::ensemble::nan_if_null")]
    youngs_modulus_pa: f64,
    #[serde(deserialize_with = "crate::ensemble::nan_if_null")]
    xi_all: f64,
    #[serde(deserialize_with = "crate::ensemble::nan_if_null")]
    band_angle_deg: f64,
    #[serde(flatten)]
    scalars: crate::ensemble::SampleScalars,
}

/// Reads what the ensemble's pooling needs of a finished run in `dir` (its `summary.json`,
/// `bursts.csv` and `fragments.csv`).
pub fn read_sample_data(dir: &Path) -> Result<crate::ensemble::SampleData> {
    let s: SampleSummary = super::read_json(&dir.join("summary.json"), "a run's summary")?;
    Ok(crate::ensemble::SampleData {
        seed: s.seed,
        bursts: read_bursts(&dir.join("bursts.csv"))?,
        fragments: read_fragment_masses(&dir.join("fragments.csv"))?,
        beams: s.beams,
        diameter_m: s.diameter_m,
        peak_strain: s.peak_strain,
        peak_stress_pa: s.peak_stress_pa,
        youngs_modulus_pa: s.youngs_modulus_pa,
        xi_all: s.xi_all,
        band_angle_deg: s.band_angle_deg,
        scalars: s.scalars,
    })
}

/// Header of `aggregate_windows.csv` and `aggregate_strain_bins.csv`.
pub const POOLED_GROUPS_HEADER: &str = "index,samples,events,strain_ratio_lo,strain_ratio_hi,xi_pooled,xi_pooled_se,xi_mean,xi_se,mean_distance_d0,mean_distance_d0_se,mean_waiting_time_s,mean_waiting_time_s_se,d2_mean,d2_se,strain_ratio_mean";

/// `aggregate_windows.csv` / `aggregate_strain_bins.csv`: one row per pooled group.
pub fn pooled_groups_csv(groups: &[crate::ensemble::PooledGroup]) -> String {
    to_csv(
        POOLED_GROUPS_HEADER,
        groups.iter().map(|g| PooledGroupRow {
            index: g.index,
            samples: g.samples,
            events: g.events,
            strain_ratio_lo: g.strain_ratio_lo.into(),
            strain_ratio_hi: g.strain_ratio_hi.into(),
            xi_pooled: g.xi_pooled.into(),
            xi_pooled_se: g.xi_pooled_se.into(),
            xi_mean: g.xi.mean.into(),
            xi_se: g.xi.se.into(),
            mean_distance_d0: g.mean_distance_d0.mean.into(),
            mean_distance_d0_se: g.mean_distance_d0.se.into(),
            mean_waiting_time_s: g.mean_waiting_time_s.mean.into(),
            mean_waiting_time_s_se: g.mean_waiting_time_s.se.into(),
            d2_mean: g.d2.mean.into(),
            d2_se: g.d2.se.into(),
            strain_ratio_mean: g.strain_ratio.mean.into(),
        }),
    )
}
