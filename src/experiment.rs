//! The whole experiment as one library call: sample → bonds → compression → analysis
//! (model.md §6–§8). The command line's `crackle run` and the examples drive this; the tables
//! and the summary it returns are written by [`crate::io`].

use serde::Serialize;

use crate::Config;
use crate::analysis::bursts::{Burst, group_bursts};
use crate::analysis::crackling::{
    BurstRecord, CracklingStats, FragmentSize, StatsParams, StatsSummary, crackling_stats,
};
use crate::analysis::curve::{CurveReading, read_curve};
use crate::analysis::fragments::{Band, Fragments, damage_band, fragments};
use crate::compression::{Compression, Observer, RunRecord, StopReason};
use crate::engine::BeamBreak;
use crate::error::Error;
use crate::progress::Progress;
use crate::sample::Packing;

/// Everything a run produced, with its analysis.
#[derive(Debug, Clone)]
pub struct RunResult {
    /// The run's record (schedule, sample, curve and breaks).
    pub record: RunRecord,
    /// Bursts of the breaks.
    pub bursts: Vec<Burst>,
    /// Fragments at the end.
    pub fragments: Fragments,
    /// The damage band, if there are fragments outside the two residues.
    pub band: Option<Band>,
    /// The crackling-noise statistics.
    pub stats: CracklingStats,
    /// The numbers of `summary.json`.
    pub summary: Summary,
}

/// The run's key numbers (`summary.json`; meanings and units in docs/outputs.md).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Summary {
    /// crackle's version.
    pub crackle_version: &'static str,
    /// Seed of the run.
    pub seed: u64,
    /// Preset the configuration started from.
    pub preset: &'static str,
    /// Grains.
    pub particles: usize,
    /// Beams at the start.
    pub beams: usize,
    /// Grains in the bottom and top clamped layers.
    pub bottom_layer_particles: usize,
    /// See `bottom_layer_particles`.
    pub top_layer_particles: usize,
    /// Steps taken.
    pub steps: u64,
    /// Time step, s.
    pub dt_secs: f64,
    /// Strain per step `ε̇Δt`.
    pub strain_per_step: f64,
    /// Speed of the top layer, m/s.
    pub top_speed_m_s: f64,
    /// Steps of the top layer's ramp from rest to full speed.
    pub ramp_steps: u64,
    /// Wall-clock time of the compression and its analysis, s.
    pub wall_secs: f64,
    /// Why the run stopped.
    pub stop_reason: StopReason,
    /// Strain at the end.
    pub final_strain: f64,
    /// Stress at the end, Pa.
    pub final_stress_pa: f64,
    /// Strain of the first beam break `ε0` (NaN if none broke).
    pub first_break_strain: f64,
    /// Yield strain `ε_Y` (NaN if not found).
    pub yield_strain: f64,
    /// Yield stress `σ_Y`, Pa.
    pub yield_stress_pa: f64,
    /// Strain at the peak `ε_c`.
    pub peak_strain: f64,
    /// Peak stress `σ_c`, Pa.
    pub peak_stress_pa: f64,
    /// Young's modulus from the elastic slope, Pa.
    pub youngs_modulus_pa: f64,
    /// Beams broken.
    pub broken_beams: usize,
    /// Final damage (fraction of beams broken).
    pub final_damage: f64,
    /// Breaks whose criterion was dominated by stretching.
    pub stretching_breaks: usize,
    /// `t_c` used, in steps (see [`prepare`]).
    pub tc_steps: f64,
    /// Time for an elastic wave (speed `√(E/ρ_bulk)`) to cross `D0/2`, in steps.
    pub wave_crossing_steps: f64,
    /// Bursts.
    pub bursts: usize,
    /// Size of the largest burst (beams).
    pub largest_burst: usize,
    /// Strain of the largest burst.
    pub largest_burst_strain: f64,
    /// Sum of the broken beams' stored energies, J.
    pub released_energy_j: f64,
    /// Fraction of bursts (and of broken beams) before `σ` first reached `2/3 σ_c`.
    pub bursts_before_two_thirds_peak: f64,
    /// See `bursts_before_two_thirds_peak`.
    pub breaks_before_two_thirds_peak: f64,
    /// The damage band (flattened into the top level).
    #[serde(flatten)]
    pub band: BandSummary,
    /// Fragments (single grains included).
    pub fragments: usize,
    /// Single grains with no intact beam.
    pub single_grain_fragments: usize,
    /// Mass fraction of the largest and second largest fragments.
    pub largest_fragment_mass_fraction: f64,
    /// See `largest_fragment_mass_fraction`.
    pub second_fragment_mass_fraction: f64,
    /// When the largest fragment holds grains of both clamped layers: the fewest of its intact
    /// beams whose removal would part the layers (counted up to 1 000); `None` when it does
    /// not (the sample has split). 1 means two pieces tied by one beam.
    pub largest_fragment_bridge_beams: Option<usize>,
    /// Packing fraction of the sample in its cylinder.
    pub packing_fraction: f64,
    /// Rebuilds of the contact candidate list during the run.
    pub contact_rebuilds: u64,
    /// Sample diameter `D0`, m.
    pub diameter_m: f64,
    /// Sample height, m.
    pub height_m: f64,
    /// The crackling-noise statistics (flattened into the top level).
    #[serde(flatten)]
    pub stats: StatsSummary,
}

impl Summary {
    /// The run in one line: steps, peak, modulus, breaks, bursts, fragments.
    pub fn line(&self) -> String {
        format!(
            "{} steps, peak {:.2} MPa at ε = {:.5}, E = {:.2} GPa, {} of {} beams broken in {} bursts (largest {}), {} fragments",
            self.steps,
            self.peak_stress_pa * 1e-6,
            self.peak_strain,
            self.youngs_modulus_pa * 1e-9,
            self.broken_beams,
            self.beams,
            self.bursts,
            self.largest_burst,
            self.fragments
        )
    }
}

/// The damage band's keys of `summary.json` (meanings in docs/outputs.md): the plane between
/// the two residues (see [`damage_band`]) and how much of the damage lies in its slab.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct BandSummary {
    /// Angle of the band's plane to the load axis, degrees (NaN if no band).
    pub band_angle_deg: f64,
    /// Width of the damage band in mean grain diameters (NaN if no band).
    pub band_width_diameters: f64,
    /// Unit normal of the band's plane (`n_z ≥ 0`; NaN if no band).
    pub band_normal: [f64; 3],
    /// A point of the band's mid-plane at the grains' initial positions, m (NaN if no band).
    pub band_centre: [f64; 3],
    /// Gap between the two residues across the band's plane, in mean grain diameters
    /// (negative where they interlock; NaN if no band).
    pub band_gap_diameters: f64,
    /// Mass fraction of the two residues on the wrong side of the band's mid-plane (0: a
    /// plane separates them cleanly; NaN if no band).
    pub band_misplaced_fraction: f64,
    /// Fraction of the broken beams whose midpoints (at the grains' initial positions) lie
    /// inside the band's slab (NaN if no band).
    pub band_localization: f64,
    /// Fraction of the sample's mass inside the band's slab: what `band_localization` would
    /// be for damage spread uniformly (NaN if no band).
    pub band_slab_mass_fraction: f64,
    /// Median local angle of the band's mid-surface to the load axis, degrees: the flanks'
    /// angle where the band is curved (a cone), the plane's where it is flat (NaN if no band,
    /// or too few columns).
    pub band_surface_angle_deg: f64,
    /// Angles of the residues' own faces to the load axis, degrees, the upper residue's first
    /// (least-squares planes of the grains facing the band; NaN if no band, or a face too
    /// small).
    pub band_face_angles_deg: [f64; 2],
    /// The mean of the two faces' angles, degrees: the band's orientation read by its faces
    /// (NaN if no band, or a face too small).
    pub band_faces_angle_deg: f64,
}

impl BandSummary {
    /// The keys of `band` for grains at initial positions `pos` with masses `mass`, whose
    /// broken beams joined the grains `broken` (pairs of indices).
    pub fn of(
        band: Option<&Band>,
        pos: &[nalgebra::Vector3<f64>],
        mass: &[f64],
        broken: &[(usize, usize)],
    ) -> BandSummary {
        let nan = f64::NAN;
        let Some(b) = band else {
            return BandSummary {
                band_angle_deg: nan,
                band_width_diameters: nan,
                band_normal: [nan; 3],
                band_centre: [nan; 3],
                band_gap_diameters: nan,
                band_misplaced_fraction: nan,
                band_localization: nan,
                band_slab_mass_fraction: nan,
                band_surface_angle_deg: nan,
                band_face_angles_deg: [nan; 2],
                band_faces_angle_deg: nan,
            };
        };
        let (localization, slab) = if b.width_m > 0.0 {
            let inside = broken
                .iter()
                .filter(|&&(i, j)| b.contains(&((pos[i] + pos[j]) * 0.5)))
                .count();
            let slab: f64 = (0..pos.len())
                .filter(|&i| b.contains(&pos[i]))
                .map(|i| mass[i])
                .sum();
            (
                if broken.is_empty() {
                    nan
                } else {
                    inside as f64 / broken.len() as f64
                },
                slab / mass.iter().sum::<f64>(),
            )
        } else {
            (0.0, 0.0)
        };
        BandSummary {
            band_angle_deg: b.angle_deg,
            band_width_diameters: b.width_diameters,
            band_normal: b.normal,
            band_centre: b.centre,
            band_gap_diameters: b.gap_diameters,
            band_misplaced_fraction: b.misplaced_fraction,
            band_localization: localization,
            band_slab_mass_fraction: slab,
            band_surface_angle_deg: b.surface_angle_deg,
            band_face_angles_deg: b.face_angles_deg,
            band_faces_angle_deg: 0.5 * (b.face_angles_deg[0] + b.face_angles_deg[1]),
        }
    }
}

/// Sets up the compression of `packing` (bonding it on its Delaunay edges). With
/// `bursts.tc_crossing_fraction > 0` it fixes `t_c` here, before the run, as that fraction of
/// the time an elastic wave crosses `D0/2` at the implicit modulus of the intact sample
/// ([`crate::implicit`]: the modulus the curve's elastic slope measures, without its noise),
/// so that the recording numbers its bursts live by the table's rule.
pub fn prepare(packing: &Packing, config: &Config) -> Result<Compression, Error> {
    let mut c = Compression::new(packing, config)?;
    let fraction = config.bursts.tc_crossing_fraction;
    if fraction > 0.0 {
        let modulus =
            crate::implicit::solve_compression(&c, config.bonds.strain_threshold)?.modulus_pa;
        let crossing = wave_crossing_steps(
            modulus,
            &packing.radii,
            c.diameter_m,
            c.height_m,
            config.material.density_kg_m3,
            c.engine.dt(),
        );
        if !(crossing.is_finite() && crossing > 0.0) {
            return Err(Error::Setup(format!(
                "bursts.tc_crossing_fraction: the implicit modulus of the sample ({modulus:.3e} Pa) \
                 gives no wave crossing time; set bursts.tc_steps instead"
            )));
        }
        c.set_tc_steps(fraction * crossing);
    }
    Ok(c)
}

/// The grains' volume over the cylinder's (`π D0²/4 · H0`).
pub fn packing_fraction(radii: &[f64], diameter_m: f64, height_m: f64) -> f64 {
    let volume = std::f64::consts::PI * 0.25 * diameter_m * diameter_m * height_m;
    let grains: f64 = radii
        .iter()
        .map(|r| 4.0 / 3.0 * std::f64::consts::PI * r * r * r)
        .sum();
    grains / volume
}

/// Steps (of `dt`) an elastic wave of speed `√(E/ρ_bulk)` needs to cross `D0/2`, with
/// `ρ_bulk` the grains' `density` times the packing fraction of `radii` in the cylinder.
pub fn wave_crossing_steps(
    modulus_pa: f64,
    radii: &[f64],
    diameter_m: f64,
    height_m: f64,
    density: f64,
    dt: f64,
) -> f64 {
    let rho_bulk = packing_fraction(radii, diameter_m, height_m) * density;
    let wave_speed = (modulus_pa.max(0.0) / rho_bulk).sqrt();
    0.5 * diameter_m / wave_speed / dt
}

/// Runs the compression and analyses it; an observer's error ends the run (see
/// [`Compression::run`]).
pub fn run(
    compression: &mut Compression,
    progress: &mut dyn Progress,
    observer: &mut dyn Observer,
) -> Result<RunResult, Error> {
    let started = std::time::Instant::now();
    let record = compression.run(progress, observer)?;
    Ok(analyze(record, started.elapsed().as_secs_f64()))
}

/// The analysis of a run's record (bursts, fragments, band, curve reading).
pub fn analyze(record: RunRecord, wall_secs: f64) -> RunResult {
    let c = &record;
    let config = &record.config;
    let cc = &config.compression;
    let strain: Vec<f64> = record.curve.iter().map(|p| p.strain).collect();
    let stress: Vec<f64> = record.curve.iter().map(|p| p.stress_pa).collect();
    let reading: CurveReading = read_curve(
        &strain,
        &stress,
        cc.modulus_fit_low,
        cc.modulus_fit_high,
        cc.yield_deviation,
    );
    let packing_fraction = packing_fraction(&c.radius, c.diameter_m, c.height_m);
    let wave_crossing_steps = wave_crossing_steps(
        reading.youngs_modulus_pa,
        &c.radius,
        c.diameter_m,
        c.height_m,
        config.material.density_kg_m3,
        c.dt_secs,
    );
    let tc_steps = c.tc_steps;
    let bursts = group_bursts(&record.breaks, tc_steps, c.dt_secs, |n| c.strain_at(n));
    let frags = fragments(c.links(), &c.mass, &c.initial_positions);
    let band = damage_band(&frags, &c.initial_positions, &c.mass, &c.radius);
    let frac = |n: usize, of: usize| {
        if of == 0 {
            f64::NAN
        } else {
            n as f64 / of as f64
        }
    };
    let band_summary = BandSummary::of(
        band.as_ref(),
        &c.initial_positions,
        &c.mass,
        &c.broken_pairs(),
    );
    let largest = bursts.iter().max_by_key(|b| (b.size, usize::MAX - b.id));
    // The first step at which σ reached 2/3 σ_c.
    let two_thirds_step = record
        .curve
        .iter()
        .find(|p| p.stress_pa >= 2.0 / 3.0 * reading.peak_stress_pa)
        .map_or(u64::MAX, |p| p.step);
    let records: Vec<BurstRecord> = bursts.iter().map(BurstRecord::from).collect();
    let masses: Vec<FragmentSize> = frags
        .list
        .iter()
        .map(|f| FragmentSize {
            mass_kg: f.mass_kg,
            particles: f.particles,
        })
        .collect();
    let stats = crackling_stats(
        &records,
        &masses,
        &stats_params(config, c.beams(), c.diameter_m),
    );
    let last = record.curve.last().copied();
    let summary = Summary {
        crackle_version: env!("CARGO_PKG_VERSION"),
        seed: config.seed,
        preset: config.preset.name(),
        particles: c.grains(),
        beams: c.beams(),
        bottom_layer_particles: c.bottom.len(),
        top_layer_particles: c.top.len(),
        steps: c.steps,
        dt_secs: c.dt_secs,
        strain_per_step: c.schedule.strain_per_step,
        top_speed_m_s: c.schedule.v0,
        ramp_steps: c.schedule.ramp_steps,
        wall_secs,
        stop_reason: record.stop,
        final_strain: last.map_or(0.0, |p| p.strain),
        final_stress_pa: last.map_or(0.0, |p| p.stress_pa),
        first_break_strain: record
            .breaks
            .first()
            .map_or(f64::NAN, |b| c.strain_at(b.step as f64)),
        yield_strain: reading.yield_strain,
        yield_stress_pa: reading.yield_stress_pa,
        peak_strain: reading.peak_strain,
        peak_stress_pa: reading.peak_stress_pa,
        youngs_modulus_pa: reading.youngs_modulus_pa,
        broken_beams: record.breaks.len(),
        final_damage: frac(record.breaks.len(), c.beams()),
        stretching_breaks: record
            .breaks
            .iter()
            .filter(|b| b.dominant == crate::bonds::beam::Dominant::Stretching)
            .count(),
        tc_steps,
        wave_crossing_steps,
        bursts: bursts.len(),
        largest_burst: largest.map_or(0, |b| b.size),
        largest_burst_strain: largest.map_or(f64::NAN, |b| b.strain),
        released_energy_j: record.breaks.iter().map(|b: &BeamBreak| b.energy_j).sum(),
        bursts_before_two_thirds_peak: frac(
            bursts
                .iter()
                .filter(|b| b.last_step < two_thirds_step)
                .count(),
            bursts.len(),
        ),
        breaks_before_two_thirds_peak: frac(
            record
                .breaks
                .iter()
                .filter(|b| b.step < two_thirds_step)
                .count(),
            record.breaks.len(),
        ),
        band: band_summary,
        fragments: frags.list.len(),
        single_grain_fragments: frags.list.iter().filter(|f| f.particles == 1).count(),
        largest_fragment_mass_fraction: frags.list.first().map_or(0.0, |f| f.mass_fraction),
        second_fragment_mass_fraction: frags.list.get(1).map_or(0.0, |f| f.mass_fraction),
        largest_fragment_bridge_beams: crate::analysis::fragments::bridge_beams(
            c.links(),
            &frags.of_grain,
            0,
            &c.top,
            &c.bottom,
            crate::analysis::fragments::BRIDGE_COUNT_CAP,
        ),
        packing_fraction,
        contact_rebuilds: c.contact_rebuilds,
        diameter_m: c.diameter_m,
        height_m: c.height_m,
        stats: stats.summary(),
    };
    RunResult {
        record,
        bursts,
        fragments: frags,
        band,
        stats,
        summary,
    }
}

/// The statistics' settings of `config` for a sample with `beams` beams and diameter
/// `diameter_m`.
pub fn stats_params(config: &Config, beams: usize, diameter_m: f64) -> StatsParams {
    StatsParams {
        window: config.bursts.window,
        strain_bin: config.bursts.strain_bin,
        moving_average: config.bursts.moving_average,
        beams,
        diameter_m,
        powder_grains: config.bursts.powder_grains,
    }
}

impl From<&Burst> for BurstRecord {
    fn from(b: &Burst) -> Self {
        BurstRecord {
            size: b.size,
            strain: b.strain,
            energy_j: b.energy_j,
            duration_s: b.duration_s,
            waiting_time_s: b.waiting_time_s,
            position: b.position,
        }
    }
}
