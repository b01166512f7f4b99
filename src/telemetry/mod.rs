//! Live telemetry of a compression run to a Rerun recording: the outer ring, the only module
//! that knows Rerun. It watches the run through [`Observer`] and logs as the run goes:
//!
//! - `sample/particles`: grain centres with their radii (radii and colours logged once,
//!   static; positions every `frame_every` steps), the clamped layers in gold;
//! - `sample/breaks`: each broken beam's midpoint at its break step, coloured by its burst
//!   (bursts are numbered live with the same `t_c` rule as the burst table);
//! - `curves/stress_mpa`, `curves/damage`, `curves/kinetic_energy_j`: the stress–strain
//!   curve's columns, on the timelines `step` and `time` (simulated seconds), with the
//!   strain logged as `curves/strain` so every series can be read against it;
//! - `curves/implicit_stress_mpa`: the implicit quasi-static line `E_implicit ε` (while it
//!   is within 1.5× the largest stress so far);
//! - `elastic_check/implicit_displacement`, `elastic_check/explicit_displacement`: the
//!   displacement fields of the elastic check at its strain, as magnified arrows;
//! - `log`: notable moments (start, first break, peak, end) as text entries;
//! - at the end, `fragments/reassembled`: the grains at their initial positions coloured by
//!   the size of the fragment they belong to.
//!
//! docs/telemetry.md lists the entities and their units.

pub mod blueprint;
pub mod read;

use rerun::RecordingStream;

use crate::compression::{Compression, Observer, Role, StressPoint};
use crate::engine::BeamBreak;
use crate::experiment::RunResult;
use crate::implicit::{ElasticCheck, ImplicitCheck};

/// Errors of the recording (a sink that cannot be written).
pub type TelemetryError = rerun::RecordingStreamError;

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

/// Streams a compression run to a recording.
pub struct Telemetry {
    rec: RecordingStream,
    frame_every: u64,
    tc_steps: f64,
    burst: u64,
    last_break_step: Option<u64>,
    first_break_logged: bool,
    break_radius: f32,
    implicit_modulus: Option<f64>,
    max_stress: f64,
    arrow_scale: f64,
}

impl Telemetry {
    /// Starts the recording of `run`: logs the static data (radii, layer colours) and the
    /// first frame. `frames` is about how many particle frames a run to `max_strain` has.
    pub fn new(
        rec: RecordingStream,
        run: &Compression,
        frames: u64,
        tc_steps: f64,
        max_strain: f64,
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
        rec.log_static(
            "sample/particles",
            &rerun::Points3D::update_fields()
                .with_radii(b.radius.iter().map(|&r| r as f32))
                .with_colors(colours),
        )?;
        let total_steps = (max_strain / run.strain_per_step).ceil() as u64;
        let t = Telemetry {
            rec,
            frame_every: (total_steps / frames.max(1)).max(1),
            tc_steps,
            burst: 0,
            last_break_step: None,
            first_break_logged: false,
            break_radius: 2.0 * b.radius.iter().cloned().fold(f64::INFINITY, f64::min) as f32,
            implicit_modulus: None,
            max_stress: 0.0,
            arrow_scale: 1.0,
        };
        t.set_time(run);
        t.rec.log(
            "log",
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

    fn set_time(&self, run: &Compression) {
        self.rec.set_time_sequence("step", run.step_count() as i64);
        self.rec
            .set_duration_secs("time", run.step_count() as f64 * run.engine.dt);
    }

    fn log_particles(&self, run: &Compression) -> Result<(), TelemetryError> {
        let pos = run
            .engine
            .bodies
            .pos
            .iter()
            .map(|p| [p.x as f32, p.y as f32, p.z as f32]);
        self.rec.log(
            "sample/particles",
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
            "elastic_check/implicit_displacement",
            &sol.displacement,
            [80, 160, 255],
        )?;
        self.rec.log(
            "log",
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
            self.log_arrows(
                run,
                "elastic_check/explicit_displacement",
                u,
                [255, 140, 60],
            )?;
        }
        self.rec.log(
            "log",
            &rerun::TextLog::new(format!(
                "elastic check: E implicit {:.3} GPa vs explicit {:.3} GPa ({:+.2} %), displacement L2 {:.2} %, first break predicted {:.6} vs {:.6}",
                check.implicit_modulus_pa * 1e-9,
                check.explicit_modulus_pa * 1e-9,
                100.0 * (check.explicit_modulus_pa / check.implicit_modulus_pa - 1.0),
                100.0 * check.displacement_rel_l2,
                check.predicted_first_break_strain,
                check.explicit_first_break_strain
            )),
        )
    }

    /// Logs the end of the run: the notable moments and the reassembled sample coloured by
    /// fragment size; then flushes.
    pub fn finish(&self, run: &Compression, result: &RunResult) -> Result<(), TelemetryError> {
        self.set_time(run);
        self.log_particles(run)?;
        let s = &result.summary;
        self.rec.log(
            "log",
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
            "fragments/reassembled",
            &rerun::Points3D::new(pos)
                .with_radii(run.engine.bodies.radius.iter().map(|&r| r as f32))
                .with_colors(colours),
        )?;
        // A flush that fails leaves what was written so far; the tables are already complete.
        let _ = self.rec.flush_blocking();
        Ok(())
    }
}

impl Observer for Telemetry {
    fn step(&mut self, run: &Compression, breaks: &[BeamBreak]) {
        let step = run.step_count();
        if !breaks.is_empty() {
            self.set_time(run);
            // The same rule as the burst table: a gap of t_c or more starts a new burst.
            if let Some(last) = self.last_break_step
                && (step - last) as f64 >= self.tc_steps
            {
                self.burst += 1;
            }
            self.last_break_step = Some(step);
            let c = burst_colour(self.burst);
            let points = breaks.iter().map(|b| b.midpoint.map(|x| x as f32));
            let _ = self.rec.log(
                "sample/breaks",
                &rerun::Points3D::new(points)
                    .with_radii([self.break_radius])
                    .with_colors([rerun::Color::from_rgb(c[0], c[1], c[2])]),
            );
            if !self.first_break_logged {
                self.first_break_logged = true;
                let _ = self.rec.log(
                    "log",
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
                "curves/implicit_stress_mpa",
                &rerun::Scalars::new([e * p.strain * 1e-6]),
            );
        }
        let _ = self.rec.log(
            "curves/stress_mpa",
            &rerun::Scalars::new([p.stress_pa * 1e-6]),
        );
        let _ = self
            .rec
            .log("curves/damage", &rerun::Scalars::new([p.damage]));
        let _ = self
            .rec
            .log("curves/strain", &rerun::Scalars::new([p.strain]));
        let _ = self.rec.log(
            "curves/kinetic_energy_j",
            &rerun::Scalars::new([p.kinetic_energy_j]),
        );
    }
}
