//! Live telemetry of a compression run to a Rerun recording: the outer ring, the only module
//! that knows Rerun. It watches the run through [`Observer`] and logs as the run goes, on the
//! timelines `step`, `time` (simulated seconds) and `microstrain` (the strain ε × 10⁶,
//! rounded, so that every series can be read against the strain):
//!
//! - `sample/particles`: grain centres with their radii (radii and colours logged once,
//!   static; positions every `frame_every` steps), the clamped layers in gold;
//! - `sample/breaks`: the midpoints of the beams broken at each step, at that step, in their
//!   burst's colour (bursts numbered live with the `t_c` rule of the burst table); one entity
//!   for the whole run, which the layout shows with a visible time range from the start to
//!   the time cursor, so that the 3D view keeps every break up to the cursor;
//! - `sample/burst_centres`: every closed burst's centre, radius growing as `Δ^{1/3}`,
//!   coloured by its strain (blue early, yellow late);
//! - `curves/stress_mpa`, `curves/damage`, `curves/strain`, `curves/kinetic_energy_j`: the
//!   stress–strain curve's columns; `curves/implicit_stress_mpa`: the implicit quasi-static
//!   line `E_implicit ε` (while it is within 1.5× the largest stress so far);
//!   `curves/final/stress_over_peak`: at the end, σ/σ_c for every row (Fig. 3's axis);
//!   `curves/markers/first_break`, `…/yield`, `…/peak`: at the end, the curve's point at ε0,
//!   the yield point and the peak, drawn as markers (Fig. 3);
//! - `bursts/size`, `bursts/moving_average_size`: each burst's size Δ when it closes, and the
//!   mean over the last `bursts.moving_average` (50);
//! - `stats/xi_window`, `stats/b_window`, `stats/mean_distance_d0`,
//!   `stats/mean_waiting_time_s`, `stats/d2_window`: the statistics of each window of
//!   `bursts.window` (200) consecutive bursts as it closes (ξ by maximum likelihood as a pure
//!   power law: the pooled cutoff is only known at the end; `windows.csv` has the final
//!   values), and `stats/correlation_integral`: that window's `C(r)` as a line in
//!   (log10 r/D0, log10 C); at the end `stats/xi_all`, ξ of all events (final fit), and, sent
//!   as columns in one go, the final `stats/final/xi_window`, `stats/final/b_window` (with the
//!   pooled cutoff, as windows.csv), `stats/final/xi_strain_bin` (ξ per strain bin, as
//!   strain_bins.csv), `stats/final/xi_all_line` (ξ_all across the windows) and `bursts/final/size`, `bursts/final/energy_j`,
//!   `bursts/final/duration_s` (the burst table's bursts, whichever `t_c` it used);
//! - `elastic_check/implicit_displacement`, `elastic_check/explicit_displacement`: the
//!   displacement fields of the elastic check at its strain, as magnified arrows;
//! - `log`: notable moments (start, implicit check, first break, and at the end yield, peak
//!   and failure at their steps) as text entries;
//! - at the end: `fragments/reassembled` (the grains at their initial positions coloured by
//!   the size of their fragment), `fragments/mass_distribution` (fragments per logarithmic
//!   mass bin) and `summary` (the run's and the packing's key numbers as a document).
//!
//! The default blueprint ([`blueprint`]) lays these out. docs/telemetry.md lists the entities
//! and their units.

pub mod aggregate;
pub mod blueprint;
pub mod compare;
pub mod entities;
pub mod read;

use nalgebra::Vector3;
use rerun::RecordingStream;

use crate::Config;
use crate::analysis::crackling::{BurstRecord, StatsParams, correlation_radii, window_stats};
use crate::analysis::powerlaw::Cutoff;
use crate::analysis::spatial::correlation_integral;
use crate::compression::{Compression, Observer, Role, StressPoint};
use crate::engine::BeamBreak;
use crate::experiment::{RunResult, stats_params};
use crate::implicit::{ElasticCheck, ImplicitCheck};

/// Errors of the recording (a sink that cannot be written).
pub type TelemetryError = rerun::RecordingStreamError;

/// The recording's timelines: steps taken, simulated time (s), strain × 10⁶.
pub const TIMELINES: [&str; 3] = ["step", "time", "microstrain"];

/// The scale of [`entities::SCENE_ROOTS`]: scene units are millimetres.
const MILLIMETRES_PER_METRE: f32 = 1000.0;

/// The colour of burst `id`: a fixed, well-spread sequence of hues.
fn burst_colour(id: u64) -> [u8; 3] {
    // Golden-angle hue steps, full saturation.
    let h = (id as f64 * 0.618_033_988_75).fract() * 6.0;
    let x = 1.0 - (h % 2.0 - 1.0).abs();
    let (r, g, b) = match h as u32 {
        0 => (1.0, x, 0.0),
        1 => (x, 1.0, 0.0),
        2 => (0.0, 1.0, x),
        3 => (0.0, x, 1.0),
        4 => (x, 0.0, 1.0),
        _ => (1.0, 0.0, x),
    };
    [(r * 255.0) as u8, (g * 255.0) as u8, (b * 255.0) as u8]
}

/// A burst still collecting breaks.
struct OpenBurst {
    id: u64,
    first: u64,
    last: u64,
    energy_j: f64,
    centre_sum: Vector3<f64>,
    /// Beams broken in it so far.
    size: usize,
}

/// Streams a compression run to a recording.
pub struct Telemetry {
    rec: RecordingStream,
    /// Set when the final flush did not complete (the file writer failed, e.g. on a full
    /// disk): the stream is then left to the process's exit instead of being joined.
    writer_stuck: bool,
    frame_every: u64,
    tc_steps: f64,
    params: StatsParams,
    max_strain: f64,
    dt: f64,
    open: Option<OpenBurst>,
    next_burst: u64,
    /// The closed bursts, in order (the last one's waiting time is set when the next starts).
    closed: Vec<BurstRecord>,
    last_closed_step: Option<u64>,
    /// Of the closed bursts: centres (m), radii and colours as logged.
    centres: Vec<[f32; 3]>,
    centre_radii: Vec<f32>,
    centre_colours: Vec<rerun::Color>,
    first_break_logged: bool,
    break_radius: f32,
    implicit_modulus: Option<f64>,
    max_stress: f64,
    arrow_scale: f64,
}

impl Telemetry {
    /// Starts the recording of `run` with the settings of `config`: logs the static data
    /// (radii, layer colours) and the first frame. `frames` is about how many particle frames
    /// a run to `max_strain` has.
    pub fn new(
        rec: RecordingStream,
        run: &Compression,
        frames: u64,
        config: &Config,
    ) -> Result<Self, TelemetryError> {
        let b = &run.engine.bodies;
        let colours: Vec<rerun::Color> = run
            .roles
            .iter()
            .map(|r| match r {
                Role::Free => rerun::Color::from_rgb(150, 150, 160),
                _ => rerun::Color::from_rgb(212, 175, 55),
            })
            .collect();
        for root in entities::SCENE_ROOTS {
            rec.log_static(root, &rerun::Transform3D::from_scale(MILLIMETRES_PER_METRE))?;
        }
        rec.log_static(
            entities::PARTICLES,
            &rerun::Points3D::update_fields()
                .with_radii(b.radius.iter().map(|&r| r as f32))
                .with_colors(colours),
        )?;
        let max_strain = config.compression.max_strain;
        let total_steps = (max_strain / run.strain_per_step).ceil() as u64;
        let t = Telemetry {
            rec,
            writer_stuck: false,
            frame_every: (total_steps / frames.max(1)).max(1),
            tc_steps: config.bursts.tc_steps,
            params: stats_params(config, run.engine.net.len(), run.diameter_m),
            max_strain,
            dt: run.engine.dt,
            open: None,
            next_burst: 0,
            closed: Vec::new(),
            last_closed_step: None,
            centres: Vec::new(),
            centre_radii: Vec::new(),
            centre_colours: Vec::new(),
            first_break_logged: false,
            break_radius: 2.0 * b.radius.iter().cloned().fold(f64::INFINITY, f64::min) as f32,
            implicit_modulus: None,
            max_stress: 0.0,
            arrow_scale: 1.0,
        };
        t.set_time(run);
        t.rec.log(
            entities::LOG,
            &rerun::TextLog::new(format!(
                "start: {} grains, {} beams, dt = {:.3e} s, top layer at {:.3} m/s",
                b.len(),
                run.engine.net.len(),
                run.engine.dt,
                run.v0
            )),
        )?;
        t.log_particles(run)?;
        Ok(t)
    }

    /// Sets the timelines to step `step` of `run`.
    fn set_time_at(&self, run: &Compression, step: u64) {
        self.rec.set_time_sequence("step", step as i64);
        self.rec
            .set_duration_secs("time", step as f64 * run.engine.dt);
        self.rec.set_time_sequence(
            "microstrain",
            (run.strain_at(step as f64) * 1e6).round() as i64,
        );
    }

    fn set_time(&self, run: &Compression) {
        self.set_time_at(run, run.step_count());
    }

    /// The colour of a strain: from blue (start) to yellow (`max_strain`).
    fn strain_colour(&self, strain: f64) -> rerun::Color {
        let t = (strain / self.max_strain).clamp(0.0, 1.0);
        rerun::Color::from_rgb(
            (40.0 + 215.0 * t) as u8,
            (60.0 + 170.0 * t) as u8,
            (200.0 * (1.0 - t) + 30.0) as u8,
        )
    }

    /// Closes the open burst: its breaks stay visible as one entity, its centre joins the
    /// burst centres, its size the size series; a full window logs its statistics.
    fn close_burst(&mut self, run: &Compression) -> Result<(), TelemetryError> {
        let Some(b) = self.open.take() else {
            return Ok(());
        };
        self.set_time_at(run, b.last);
        let size = b.size;
        let mid = 0.5 * (b.first + b.last) as f64;
        let strain = run.strain_at(mid);
        let centre = b.centre_sum / size as f64;
        self.closed.push(BurstRecord {
            size,
            strain,
            energy_j: b.energy_j,
            duration_s: (b.last - b.first) as f64 * self.dt,
            waiting_time_s: f64::NAN,
            position: [centre.x, centre.y, centre.z],
        });
        self.last_closed_step = Some(b.last);
        self.centres
            .push([centre.x as f32, centre.y as f32, centre.z as f32]);
        self.centre_radii
            .push(self.break_radius * (size as f32).cbrt());
        self.centre_colours.push(self.strain_colour(strain));
        // The cumulative set, re-logged less often as it grows (≈ 64 times per doubling), so
        // that its cost stays linear in the number of bursts.
        let n = self.centres.len();
        if n.is_multiple_of(n.div_ceil(64)) {
            self.log_centres()?;
        }
        self.rec
            .log(entities::BURST_SIZE, &rerun::Scalars::new([size as f64]))?;
        let m = self.params.moving_average;
        if n >= m {
            let mean = self.closed[n - m..]
                .iter()
                .map(|b| b.size as f64)
                .sum::<f64>()
                / m as f64;
            self.rec
                .log(entities::MOVING_AVERAGE_SIZE, &rerun::Scalars::new([mean]))?;
        }
        let w = self.params.window;
        if n.is_multiple_of(w) {
            self.log_window(n / w - 1)?;
        }
        Ok(())
    }

    fn log_centres(&self) -> Result<(), TelemetryError> {
        self.rec.log(
            entities::BURST_CENTRES,
            &rerun::Points3D::new(self.centres.iter().copied())
                .with_radii(self.centre_radii.iter().copied())
                .with_colors(self.centre_colours.iter().copied()),
        )
    }

    /// The statistics of window `k` of consecutive bursts, just closed.
    fn log_window(&self, k: usize) -> Result<(), TelemetryError> {
        let w = self.params.window;
        let group = &self.closed[k * w..(k + 1) * w];
        let range = (group[0].strain, group[w - 1].strain);
        let stats = window_stats(k, group, range, &self.params, Cutoff::None);
        for (path, v) in [
            (entities::XI_WINDOW, stats.xi),
            (entities::B_WINDOW, stats.b_value),
            (entities::MEAN_DISTANCE, stats.mean_distance_d0),
            (entities::MEAN_WAITING_TIME, stats.mean_waiting_time_s),
            (entities::D2_WINDOW, stats.d2),
        ] {
            if v.is_finite() {
                self.rec.log(path, &rerun::Scalars::new([v]))?;
            }
        }
        let d0 = self.params.diameter_m;
        let radii = correlation_radii(d0);
        let pos: Vec<Vector3<f64>> = group.iter().map(|b| Vector3::from(b.position)).collect();
        let line: Vec<[f32; 2]> = radii
            .iter()
            .zip(correlation_integral(&pos, &radii))
            .filter(|(_, c)| *c > 0.0)
            .map(|(r, c)| [(r / d0).log10() as f32, c.log10() as f32])
            .collect();
        self.rec.log(
            entities::CORRELATION,
            &rerun::LineStrips2D::new([line]).with_colors([rerun::Color::from_rgb(255, 170, 40)]),
        )
    }

    fn log_particles(&self, run: &Compression) -> Result<(), TelemetryError> {
        let pos = run
            .engine
            .bodies
            .pos
            .iter()
            .map(|p| [p.x as f32, p.y as f32, p.z as f32]);
        self.rec.log(
            entities::PARTICLES,
            &rerun::Points3D::update_fields().with_positions(pos),
        )
    }

    /// Logs the implicit elastic solution before the run: the displacement field at the
    /// check strain as arrows from the grains (magnified so that the longest is a tenth of
    /// the sample's diameter; the factor is in the log), and from then on the implicit line
    /// `σ = E_implicit ε` beside σ(ε).
    pub fn log_implicit(
        &mut self,
        run: &Compression,
        check: &ImplicitCheck,
    ) -> Result<(), TelemetryError> {
        let sol = &check.solution;
        self.implicit_modulus = Some(sol.modulus_pa);
        let longest = sol
            .displacement
            .iter()
            .map(|u| u.norm())
            .fold(0.0, f64::max);
        self.arrow_scale = if longest > 0.0 {
            0.1 * run.diameter_m / longest
        } else {
            1.0
        };
        self.log_arrows(
            run,
            entities::IMPLICIT_DISPLACEMENT,
            &sol.displacement,
            [80, 160, 255],
        )?;
        self.rec.log(
            entities::LOG,
            &rerun::TextLog::new(format!(
                "implicit check: E = {:.3} GPa, first break predicted at strain {:.6}; displacements at strain {:.6} drawn ×{:.0}",
                sol.modulus_pa * 1e-9,
                check.predicted.map_or(f64::NAN, |p| p.0),
                check.check_strain,
                self.arrow_scale
            )),
        )
    }

    fn log_arrows(
        &self,
        run: &Compression,
        path: &str,
        u: &[nalgebra::Vector3<f64>],
        colour: [u8; 3],
    ) -> Result<(), TelemetryError> {
        let k = self.arrow_scale;
        let origins = run
            .initial_positions
            .iter()
            .map(|p| [p.x as f32, p.y as f32, p.z as f32]);
        let vectors = u
            .iter()
            .map(|v| [(v.x * k) as f32, (v.y * k) as f32, (v.z * k) as f32]);
        self.rec.log_static(
            path,
            &rerun::Arrows3D::from_vectors(vectors)
                .with_origins(origins)
                .with_colors([rerun::Color::from_rgb(colour[0], colour[1], colour[2])]),
        )
    }

    /// Logs the outcome of the elastic check: the explicit displacement field at the check
    /// strain (scaled like the implicit one) and the figures of `elastic_check.json`.
    pub fn log_elastic_check(
        &self,
        run: &Compression,
        check: &ElasticCheck,
        at_check: Option<&(f64, Vec<nalgebra::Vector3<f64>>)>,
    ) -> Result<(), TelemetryError> {
        self.set_time(run);
        if let Some((_, u)) = at_check {
            self.log_arrows(run, entities::EXPLICIT_DISPLACEMENT, u, [255, 140, 60])?;
        }
        self.rec.log(
            entities::LOG,
            &rerun::TextLog::new(format!("elastic check: {}", check.line())),
        )
    }

    /// Sends `values` at the steps `steps` to `path` in one go, as columns (timelines `step`
    /// and `microstrain`); non-finite values are left out.
    fn send_series(
        &self,
        run: &Compression,
        path: &str,
        steps: &[u64],
        values: &[f64],
    ) -> Result<(), TelemetryError> {
        let (steps, values): (Vec<i64>, Vec<f64>) = steps
            .iter()
            .zip(values)
            .filter(|(_, v)| v.is_finite())
            .map(|(&t, &v)| (t as i64, v))
            .unzip();
        if values.is_empty() {
            return Ok(());
        }
        let micro: Vec<i64> = steps
            .iter()
            .map(|&t| (run.strain_at(t as f64) * 1e6).round() as i64)
            .collect();
        self.rec.send_columns(
            path,
            [
                rerun::TimeColumn::new_sequence("step", steps),
                rerun::TimeColumn::new_sequence("microstrain", micro),
            ],
            rerun::Scalars::new(values).columns_of_unit_batches()?,
        )
    }

    /// The final analysis' long series, sent as columns: each burst's energy and duration (at
    /// its last break) and each window's ξ and b with the pooled cutoff (at its last burst's
    /// last break), as in `bursts.csv` and `windows.csv`.
    fn log_final_series(
        &self,
        run: &Compression,
        result: &RunResult,
    ) -> Result<(), TelemetryError> {
        let steps: Vec<u64> = result.bursts.iter().map(|b| b.last_step).collect();
        let energy: Vec<f64> = result.bursts.iter().map(|b| b.energy_j).collect();
        let duration: Vec<f64> = result.bursts.iter().map(|b| b.duration_s).collect();
        // The live `bursts/size` closes bursts with `bursts.tc_steps`; the table may use the
        // wave-crossing `t_c` (`bursts.tc_crossing_fraction`), known only once the modulus is:
        // this series is the table's, burst for burst.
        let size: Vec<f64> = result.bursts.iter().map(|b| b.size as f64).collect();
        self.send_series(run, entities::FINAL_SIZE, &steps, &size)?;
        self.send_series(run, entities::FINAL_ENERGY, &steps, &energy)?;
        self.send_series(run, entities::FINAL_DURATION, &steps, &duration)?;
        let w = self.params.window.max(1);
        let window_steps: Vec<u64> = (0..result.stats.windows.len())
            .filter_map(|k| result.bursts.get((k + 1) * w - 1).map(|b| b.last_step))
            .collect();
        let xi: Vec<f64> = result.stats.windows.iter().map(|x| x.xi).collect();
        let b: Vec<f64> = result.stats.windows.iter().map(|x| x.b_value).collect();
        let n = window_steps.len();
        self.send_series(run, entities::FINAL_XI_WINDOW, &window_steps, &xi[..n])?;
        self.send_series(run, entities::FINAL_B_WINDOW, &window_steps, &b[..n])?;
        // Fig. 3 as the paper draws it: σ/σ_c, known only at the end.
        let peak = result.summary.peak_stress_pa;
        if peak > 0.0 {
            let curve = &result.record.curve;
            let curve_steps: Vec<u64> = curve.iter().map(|p| p.step).collect();
            let scaled: Vec<f64> = curve.iter().map(|p| p.stress_pa / peak).collect();
            self.send_series(run, entities::STRESS_OVER_PEAK, &curve_steps, &scaled)?;
        }
        // Fig. 8's other two readings: ξ per strain bin (as strain_bins.csv), at the step
        // where the curve reaches the bin's middle, and ξ of all events as a line across the
        // windows.
        let step_of = |strain: f64| {
            point_at(result, strain)
                .or(result.record.curve.last())
                .map_or(0, |p| p.step)
        };
        let bins = &result.stats.strain_bins;
        let bin_steps: Vec<u64> = bins
            .iter()
            .map(|x| step_of(0.5 * (x.strain_lo + x.strain_hi)))
            .collect();
        let bin_xi: Vec<f64> = bins.iter().map(|x| x.xi).collect();
        self.send_series(run, entities::FINAL_XI_STRAIN_BIN, &bin_steps, &bin_xi)?;
        let xi_all = result.summary.stats.xi_all;
        if let (Some(&first), Some(&last)) = (window_steps.first(), window_steps.last()) {
            self.send_series(
                run,
                entities::XI_ALL_LINE,
                &[first, last],
                &[xi_all, xi_all],
            )?;
        }
        Ok(())
    }

    /// Fig. 9b: the position of every burst of more than [`POSITION_MIN_SIZE`] beams (the mean
    /// of its broken beams' midpoints), radius `R_min Δ^{1/3} / 2`, coloured by its time in the
    /// run (blue first, yellow last), logged once at the end.
    fn log_burst_positions(&self, result: &RunResult) -> Result<(), TelemetryError> {
        let shown: Vec<_> = result
            .bursts
            .iter()
            .filter(|b| b.size > POSITION_MIN_SIZE)
            .collect();
        let last = result.bursts.len().max(2) - 1;
        self.rec.log(
            entities::BURST_POSITIONS,
            &rerun::Points3D::new(shown.iter().map(|b| b.position.map(|x| x as f32)))
                // Half a smallest radius per Δ^{1/3} (`break_radius` is two): the largest
                // bursts a few grains across, so that the many small ones stay in view.
                .with_radii(
                    shown
                        .iter()
                        .map(|b| 0.25 * self.break_radius * (b.size as f32).cbrt()),
                )
                .with_colors(shown.iter().map(|b| time_colour(b.id as f64 / last as f64))),
        )
    }

    /// Fig. 7: the size distribution `p(Δ)` of each window of `bursts.window` consecutive
    /// bursts, as a line in (log10 Δ, log10 p) per window, blue for the first window to yellow
    /// for the last: log-binned, [`SIZE_BINS_PER_DECADE`] bins per decade, `p` the bin's share
    /// of the window's bursts over the bin's width in Δ.
    fn log_size_distributions(&self, result: &RunResult) -> Result<(), TelemetryError> {
        let w = self.params.window.max(1);
        let windows: Vec<&[crate::analysis::bursts::Burst]> =
            result.bursts.chunks_exact(w).collect();
        if windows.is_empty() {
            return Ok(());
        }
        let lines: Vec<Vec<[f32; 2]>> = windows
            .iter()
            .map(|window| size_distribution(window.iter().map(|b| b.size)))
            .collect();
        let last = windows.len().max(2) - 1;
        self.rec.log(
            entities::SIZE_DISTRIBUTION,
            &rerun::LineStrips2D::new(lines)
                .with_colors((0..windows.len()).map(|k| time_colour(k as f64 / last as f64))),
        )
    }

    /// Fig. 3's markers on σ(ε): the first break ε0, the yield point σ_Y and the peak σ_c,
    /// each a point of the curve (MPa) at its own step under `curves/markers/`, drawn as a
    /// marker instead of a line.
    fn log_markers(&self, run: &Compression, result: &RunResult) -> Result<(), TelemetryError> {
        let s = &result.summary;
        for (name, strain) in [
            ("first_break", s.first_break_strain),
            ("yield", s.yield_strain),
            ("peak", s.peak_strain),
        ] {
            let Some(point) = strain
                .is_finite()
                .then(|| point_at(result, strain))
                .flatten()
            else {
                continue;
            };
            let path = format!("{}/{name}", entities::MARKERS);
            self.rec.log_static(
                path.as_str(),
                &rerun::SeriesPoints::new()
                    .with_names([name])
                    .with_marker_sizes([6.0]),
            )?;
            self.set_time_at(run, point.step);
            self.rec
                .log(path, &rerun::Scalars::new([point.stress_pa * 1e-6]))?;
        }
        Ok(())
    }

    /// Logs the end of the run: the last burst, the notable moments at their steps, the
    /// reassembled sample coloured by fragment size, the fragment mass distribution and the
    /// summary; then flushes.
    pub fn finish(&mut self, run: &Compression, result: &RunResult) -> Result<(), TelemetryError> {
        self.close_burst(run)?;
        self.log_centres()?;
        let s = &result.summary;
        let step_of = |strain: f64| point_at(result, strain).map(|p| p.step);
        for (what, strain, stress) in [
            ("yield", s.yield_strain, s.yield_stress_pa),
            ("peak", s.peak_strain, s.peak_stress_pa),
        ] {
            if let Some(step) = strain.is_finite().then(|| step_of(strain)).flatten() {
                self.set_time_at(run, step);
                self.rec.log(
                    entities::LOG,
                    &rerun::TextLog::new(format!(
                        "{what}: strain {strain:.5}, stress {:.2} MPa",
                        stress * 1e-6
                    )),
                )?;
            }
        }
        self.log_markers(run, result)?;
        self.set_time(run);
        self.log_particles(run)?;
        self.rec.log(
            entities::LOG,
            &rerun::TextLog::new(format!(
                "end ({:?}): peak {:.2} MPa at strain {:.5}, {} beams broken in {} bursts, {} fragments",
                s.stop_reason,
                s.peak_stress_pa * 1e-6,
                s.peak_strain,
                s.broken_beams,
                s.bursts,
                s.fragments
            )),
        )?;
        if result.stats.windows.is_empty() {
            // The window panels stay empty: say why where the user looks.
            self.rec.log(
                entities::LOG,
                &rerun::TextLog::new(format!(
                    "no ξ per window, no <Δr>/D0, D2 or <t_w> per window: {} bursts, fewer than \
                     one window of {} (bursts.window)",
                    s.bursts, self.params.window
                ))
                .with_level(rerun::TextLogLevel::WARN),
            )?;
        }
        let n = run.engine.bodies.len() as f64;
        let colours: Vec<rerun::Color> = result
            .fragments
            .of_grain
            .iter()
            .map(|&f| {
                // Log scale from one grain (yellow) to the whole sample (dark red).
                let size = result.fragments.list[f].particles as f64;
                let t = (size.ln() / n.ln()).clamp(0.0, 1.0);
                rerun::Color::from_rgb(
                    (255.0 - 115.0 * t) as u8,
                    (230.0 * (1.0 - t)) as u8,
                    (60.0 * (1.0 - t)) as u8,
                )
            })
            .collect();
        let pos = run
            .initial_positions
            .iter()
            .map(|p| [p.x as f32, p.y as f32, p.z as f32]);
        self.rec.log(
            entities::REASSEMBLED,
            &rerun::Points3D::new(pos)
                .with_radii(run.engine.bodies.radius.iter().map(|&r| r as f32))
                .with_colors(colours),
        )?;
        // Fig. 4's band: the two largest fragments alone (red, blue), at the same positions.
        let residue = |rank: usize, colour: rerun::Color| {
            let grains: Vec<usize> = (0..result.fragments.of_grain.len())
                .filter(|&i| result.fragments.list[result.fragments.of_grain[i]].id == rank)
                .collect();
            let pos: Vec<[f32; 3]> = grains
                .iter()
                .map(|&i| {
                    let p = run.initial_positions[i];
                    [p.x as f32, p.y as f32, p.z as f32]
                })
                .collect();
            let radii: Vec<f32> = grains
                .iter()
                .map(|&i| run.engine.bodies.radius[i] as f32)
                .collect();
            (pos, radii, colour)
        };
        for (path, (pos, radii, colour)) in [
            (
                format!("{}/largest", entities::RESIDUES),
                residue(0, rerun::Color::from_rgb(210, 50, 40)),
            ),
            (
                format!("{}/second", entities::RESIDUES),
                residue(1, rerun::Color::from_rgb(50, 90, 210)),
            ),
        ] {
            self.rec.log(
                path,
                &rerun::Points3D::new(pos)
                    .with_radii(radii)
                    .with_colors([colour]),
            )?;
        }
        self.log_burst_positions(result)?;
        self.log_size_distributions(result)?;
        self.rec.log(
            entities::MASS_DISTRIBUTION,
            &rerun::BarChart::new(mass_histogram(
                result.fragments.list.iter().map(|f| f.mass_fraction),
            )),
        )?;
        self.log_final_series(run, result)?;
        if s.stats.xi_all.is_finite() {
            self.rec
                .log(entities::XI_ALL, &rerun::Scalars::new([s.stats.xi_all]))?;
        }
        self.rec.log(
            entities::SUMMARY,
            &rerun::TextDocument::from_markdown(summary_markdown(s)),
        )?;
        // A flush that fails leaves what was written so far; the tables are already complete
        // (and the run reads its recording back). Bounded: when the disk is full, Rerun's file
        // writer stops answering and an unbounded flush would wait for ever.
        // Only a timeout means a writer that will never end; a sink that failed outright (a
        // viewer closed under `--connect`) is still joined, so the file sink beside it closes
        // its recording properly.
        self.writer_stuck = matches!(
            self.rec.flush_with_timeout(FLUSH_TIMEOUT),
            Err(rerun::sink::SinkFlushError::Timeout)
        );
        Ok(())
    }
}

impl Drop for Telemetry {
    fn drop(&mut self) {
        if self.writer_stuck {
            // Rerun joins its writer threads when the last handle goes, and a file writer
            // that has failed never ends: leave this handle unjoined (the run reads its
            // recording back and reports it cut short).
            std::mem::forget(std::mem::replace(
                &mut self.rec,
                RecordingStream::disabled(),
            ));
        }
    }
}

/// The longest a recording's final flush may take (what is still queued at the end of a run
/// is written in well under a second; a writer that has failed never answers).
pub const FLUSH_TIMEOUT: std::time::Duration = std::time::Duration::from_secs(20);

/// The first row of the run's stress–strain curve at or past `strain`.
fn point_at(result: &RunResult, strain: f64) -> Option<&StressPoint> {
    result.record.curve.iter().find(|p| p.strain >= strain)
}

/// Fig. 9b shows the bursts of more than this many beams.
const POSITION_MIN_SIZE: usize = 5;

/// Log bins per decade of Δ for Fig. 7's `p(Δ)`.
const SIZE_BINS_PER_DECADE: f64 = 5.0;

/// Blue at `t = 0` to yellow at `t = 1`: the order of bursts or windows in the run.
fn time_colour(t: f64) -> rerun::Color {
    let t = t.clamp(0.0, 1.0);
    rerun::Color::from_rgb(
        (40.0 + 215.0 * t) as u8,
        (90.0 + 140.0 * t) as u8,
        (220.0 * (1.0 - t) + 30.0 * t) as u8,
    )
}

/// `(log10 Δ, log10 p(Δ))` of the sizes, log-binned from Δ = 1 with
/// [`SIZE_BINS_PER_DECADE`] bins per decade (bin `k` holds `10^{k/n} ≤ Δ < 10^{(k+1)/n}`), `p`
/// the fraction of the sizes in the bin over the number of integers it holds; empty bins are
/// left out.
fn size_distribution(sizes: impl Iterator<Item = usize>) -> Vec<[f32; 2]> {
    let sizes: Vec<usize> = sizes.filter(|&s| s > 0).collect();
    let n = SIZE_BINS_PER_DECADE;
    let bin_of = |s: usize| ((s as f64).log10() * n + 1e-9).floor() as usize;
    let bins = sizes.iter().map(|&s| bin_of(s) + 1).max().unwrap_or(0);
    let mut counts = vec![0usize; bins];
    for &s in &sizes {
        counts[bin_of(s)] += 1;
    }
    let total = sizes.len() as f64;
    counts
        .iter()
        .enumerate()
        .filter(|(_, c)| **c > 0)
        .map(|(k, &c)| {
            // The integers Δ inside [10^{k/n}, 10^{(k+1)/n}).
            let lo = 10f64.powf(k as f64 / n).ceil();
            let hi = 10f64.powf((k + 1) as f64 / n).ceil();
            let width = (hi - lo).max(1.0);
            let centre = (lo * (hi - 1.0).max(lo)).sqrt();
            [
                centre.log10() as f32,
                (c as f64 / total / width).log10() as f32,
            ]
        })
        .collect()
}

/// Fragments per bin of `log10(m/M)`, 4 bins per decade from the smallest fragment to the
/// whole sample.
fn mass_histogram(fractions: impl Iterator<Item = f64>) -> Vec<f64> {
    let logs: Vec<f64> = fractions.filter(|f| *f > 0.0).map(f64::log10).collect();
    let lo = logs.iter().cloned().fold(0.0, f64::min);
    let bins = ((-lo * 4.0).ceil() as usize).max(1);
    let mut counts = vec![0.0; bins];
    for l in logs {
        let k = (((l - lo) * 4.0) as usize).min(bins - 1);
        counts[k] += 1.0;
    }
    counts
}

/// The summary document: the run's key numbers and the packing's.
fn summary_markdown(s: &crate::experiment::Summary) -> String {
    format!(
        "# crackle {version} — seed {seed}, preset {preset}\n\n\
         | quantity | value |\n|---|---|\n\
         | grains / beams | {particles} / {beams} (coordination {coord:.2}) |\n\
         | packing fraction | {phi:.3} |\n\
         | sample D0 × H0 | {d:.3} mm × {h:.3} mm |\n\
         | Young's modulus | {e:.2} GPa |\n\
         | first break ε0 | {e0:.5} |\n\
         | yield ε_Y, σ_Y | {ey:.5}, {sy:.2} MPa |\n\
         | peak ε_c, σ_c | {ec:.5}, {sc:.2} MPa |\n\
         | broken beams | {broken} ({damage:.1} %) |\n\
         | bursts (largest) | {bursts} ({largest}) |\n\
         | ξ all events | {xi:.3} ± {xise:.3} |\n\
         | fragments (single grains) | {frags} ({singles}) |\n\
         | largest fragments | {f1:.3}, {f2:.3} of the mass |\n\
         | band angle, width | {angle:.1}°, {width:.1} diameters |\n\
         | stop | {stop:?} at ε = {ef:.5} after {steps} steps |\n",
        version = s.crackle_version,
        seed = s.seed,
        preset = s.preset,
        particles = s.particles,
        beams = s.beams,
        coord = 2.0 * s.beams as f64 / s.particles.max(1) as f64,
        phi = s.packing_fraction,
        d = s.diameter_m * 1e3,
        h = s.height_m * 1e3,
        e = s.youngs_modulus_pa * 1e-9,
        e0 = s.first_break_strain,
        ey = s.yield_strain,
        sy = s.yield_stress_pa * 1e-6,
        ec = s.peak_strain,
        sc = s.peak_stress_pa * 1e-6,
        broken = s.broken_beams,
        damage = 100.0 * s.final_damage,
        bursts = s.bursts,
        largest = s.largest_burst,
        xi = s.stats.xi_all,
        xise = s.stats.xi_all_se,
        frags = s.fragments,
        singles = s.single_grain_fragments,
        f1 = s.largest_fragment_mass_fraction,
        f2 = s.second_fragment_mass_fraction,
        angle = s.band.band_angle_deg,
        width = s.band.band_width_diameters,
        stop = s.stop_reason,
        ef = s.final_strain,
        steps = s.steps,
    )
}

impl Observer for Telemetry {
    fn step(&mut self, run: &Compression, breaks: &[BeamBreak]) {
        let step = run.step_count();
        // The same rule as the burst table: a gap of t_c or more ends a burst.
        if self
            .open
            .as_ref()
            .is_some_and(|b| (step - b.last) as f64 >= self.tc_steps)
        {
            let _ = self.close_burst(run);
        }
        if !breaks.is_empty() {
            self.set_time(run);
            let open = match self.open.as_mut() {
                Some(b) => b,
                None => {
                    if let (Some(last), Some(prev)) =
                        (self.last_closed_step, self.closed.last_mut())
                    {
                        prev.waiting_time_s = (step - last) as f64 * self.dt;
                    }
                    self.next_burst += 1;
                    self.open.insert(OpenBurst {
                        id: self.next_burst - 1,
                        first: step,
                        last: step,
                        energy_j: 0.0,
                        centre_sum: Vector3::zeros(),
                        size: 0,
                    })
                }
            };
            open.last = step;
            let new: Vec<[f32; 3]> = breaks
                .iter()
                .map(|b| b.midpoint.map(|x| x as f32))
                .collect();
            for b in breaks {
                open.energy_j += b.energy_j;
                open.centre_sum += Vector3::from(b.midpoint);
            }
            open.size += new.len();
            let c = burst_colour(open.id);
            let _ = self.rec.log(
                entities::BREAKS,
                &rerun::Points3D::new(new)
                    .with_radii([self.break_radius])
                    .with_colors([rerun::Color::from_rgb(c[0], c[1], c[2])]),
            );
            if !self.first_break_logged {
                self.first_break_logged = true;
                let _ = self.rec.log(
                    entities::LOG,
                    &rerun::TextLog::new(format!(
                        "first break at strain {:.5}, stress {:.2} MPa",
                        run.strain(),
                        run.stress() * 1e-6
                    )),
                );
            }
        }
        if step.is_multiple_of(self.frame_every) {
            self.set_time(run);
            let _ = self.log_particles(run);
        }
    }

    fn record(&mut self, run: &Compression, p: &StressPoint) {
        self.set_time(run);
        self.max_stress = self.max_stress.max(p.stress_pa);
        // The implicit line while it is still comparable with the curve (it is linear; the
        // sample is not once it has softened).
        if let Some(e) = self.implicit_modulus
            && e * p.strain <= 1.5 * self.max_stress.max(0.0) + f64::MIN_POSITIVE
        {
            let _ = self.rec.log(
                entities::IMPLICIT_STRESS,
                &rerun::Scalars::new([e * p.strain * 1e-6]),
            );
        }
        let _ = self
            .rec
            .log(entities::STRESS, &rerun::Scalars::new([p.stress_pa * 1e-6]));
        let _ = self
            .rec
            .log(entities::DAMAGE, &rerun::Scalars::new([p.damage]));
        let _ = self
            .rec
            .log(entities::STRAIN, &rerun::Scalars::new([p.strain]));
        let _ = self.rec.log(
            entities::KINETIC_ENERGY,
            &rerun::Scalars::new([p.kinetic_energy_j]),
        );
    }
}

#[cfg(test)]
mod tests {
    use super::size_distribution;

    #[test]
    fn the_size_distribution_is_normalised_per_integer_size() {
        // Bins of 5 per decade hold Δ = 1, 2 and 3 each alone: p is the share of the sizes.
        let line = size_distribution([1, 1, 2, 3].into_iter());
        let p: Vec<f64> = line.iter().map(|q| 10f64.powf(q[1] as f64)).collect();
        assert_eq!(line.len(), 3);
        for (got, want) in p.iter().zip([0.5, 0.25, 0.25]) {
            assert!((got - want).abs() < 1e-6, "{p:?}");
        }
    }

    #[test]
    fn the_size_distribution_of_a_power_law_has_its_exponent() {
        // Counts ∝ Δ^-2 for Δ = 1..=2000: the log-binned p(Δ) falls with slope −2 (least
        // squares over the bins; the binning's centres are geometric, so the slope is exact
        // up to the rounding of counts).
        let sizes: Vec<usize> = (1..=2000usize)
            .flat_map(|d| std::iter::repeat_n(d, (4.0e6 / (d * d) as f64).round() as usize))
            .collect();
        let line = size_distribution(sizes.into_iter());
        let n = line.len() as f64;
        let (mx, my) = (
            line.iter().map(|q| q[0] as f64).sum::<f64>() / n,
            line.iter().map(|q| q[1] as f64).sum::<f64>() / n,
        );
        let slope = line
            .iter()
            .map(|q| (q[0] as f64 - mx) * (q[1] as f64 - my))
            .sum::<f64>()
            / line.iter().map(|q| (q[0] as f64 - mx).powi(2)).sum::<f64>();
        assert!((slope + 2.0).abs() < 0.05, "slope {slope}");
    }
}
