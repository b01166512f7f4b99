//! Strain-controlled uniaxial compression between clamped layers (paper §III, model.md §6).
//!
//! The grains whose centres lie within `layer_thickness_rmax · R_max` of the bottom and of the
//! top of the sample (with `layer_rule = "equal_volume"`, the looser end's layer then grown
//! inward to the other's solid volume) form two rigid layers: the bottom one is held fixed,
//! the top one moves down at the constant speed `v0 = ε̇Δt · H0 / Δt`, so that each time step
//! adds `ε̇Δt` to the strain `ε = ΔH/H0` (paper Eq. 9), after a linear ramp from rest over
//! about one elastic wave transit of the sample (so that the start sends no shock through it);
//! neither layer rotates, the side surface is free and there is no gravity. The axial stress
//! is `σ = F_z / (π D0²/4)` (paper Eq. 10), `F_z` the vertical force the sample exerts on the
//! top layer (positive in compression); the damage `d(ε)` is the fraction of broken beams.
//!
//! Stop rule: once the stress has been positive and at least one beam has broken, the run
//! ends at the first step where `σ ≤ stop_stress_fraction · σ_c` with `σ_c` the largest
//! stress so far ("the force on the top layer drops to zero"), or once the strain has gone
//! `post_peak_strain` past that of the largest stress without a new maximum (residual,
//! frictional strength only), or when `ε` reaches `max_strain`, whichever comes first.
//!
//! Grains interact through their beams and, once unbonded, through damped Hertz contacts
//! with Cundall–Strack friction (model.md §4).

use nalgebra::Vector3;
use serde::{Deserialize, Serialize};

use crate::Config;
use crate::bonds::beam::{BreakThresholds, weibull_factors};
use crate::bonds::network::BeamNetwork;
use crate::contacts::ContactParams;
use crate::engine::{BeamBreak, Bodies, Engine, EngineParams};
use crate::error::Error;
use crate::progress::Progress;
use crate::sample::{GrainOrder, Packing};

mod record;
pub use record::{RunRecord, Schedule};

/// Which part of the loading a grain belongs to.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Role {
    /// Free to move.
    Free,
    /// In the fixed bottom layer.
    Bottom,
    /// In the moving top layer.
    Top,
}

/// How the two clamped layers are chosen (`compression.layer_rule`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum LayerRule {
    /// Each layer holds the grains whose centres lie within `layer_thickness_rmax · R_max` of
    /// its end of the sample.
    Thickness,
    /// As `Thickness`, then the layer of the smaller solid volume grows inward, grain by grain
    /// in order of centre height, until its solid volume reaches the other's: the two ends
    /// clamp the same amount of matter although the sediment's free surface is looser than its
    /// floor (docs/model-choices.md, Question 24). The same rule for a packing and its mirror
    /// image.
    EqualVolume,
}

/// The role of each grain of `packing` under `rule` with layers `thickness_rmax · R_max`
/// thick (the module's doc).
pub fn clamp_roles(packing: &Packing, thickness_rmax: f64, rule: LayerRule) -> Vec<Role> {
    let (pos, radii) = (&packing.positions, &packing.radii);
    let r_max = radii.iter().cloned().fold(0.0, f64::max);
    let (z_lo, z_hi) = extent(packing);
    let thickness = thickness_rmax * r_max;
    let mut roles: Vec<Role> = pos
        .iter()
        .map(|p| {
            if p.z < z_lo + thickness {
                Role::Bottom
            } else if p.z > z_hi - thickness {
                Role::Top
            } else {
                Role::Free
            }
        })
        .collect();
    if rule == LayerRule::EqualVolume {
        // Grains from the bottom up (ties by id, for the same bits on every machine); the
        // top layer's order is the reverse. Volumes as `r³`: only their ratio matters.
        let mut up: Vec<usize> = (0..pos.len()).collect();
        up.sort_by(|&a, &b| pos[a].z.total_cmp(&pos[b].z).then(a.cmp(&b)));
        let down: Vec<usize> = up.iter().rev().cloned().collect();
        let volume = |order: &[usize], role: Role| -> f64 {
            order
                .iter()
                .take_while(|&&i| roles[i] == role)
                .map(|&i| radii[i].powi(3))
                .sum()
        };
        let target = volume(&up, Role::Bottom).max(volume(&down, Role::Top));
        for (order, role) in [(&up, Role::Bottom), (&down, Role::Top)] {
            let mut v = 0.0;
            for &i in order.iter() {
                if v >= target || roles[i] == other(role) {
                    break;
                }
                roles[i] = role;
                v += radii[i].powi(3);
            }
        }
    }
    roles
}

/// The lowest grain bottom and the highest grain top of `packing`, m.
fn extent(packing: &Packing) -> (f64, f64) {
    let ends = packing.positions.iter().zip(&packing.radii);
    let z_lo = ends
        .clone()
        .map(|(p, r)| p.z - r)
        .fold(f64::INFINITY, f64::min);
    let z_hi = ends.map(|(p, r)| p.z + r).fold(f64::NEG_INFINITY, f64::max);
    (z_lo, z_hi)
}

/// The layer at the other end.
fn other(role: Role) -> Role {
    match role {
        Role::Bottom => Role::Top,
        Role::Top => Role::Bottom,
        Role::Free => Role::Free,
    }
}

/// One row of the stress–strain curve.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct StressPoint {
    /// Steps taken.
    pub step: u64,
    /// Simulated time, s.
    pub time_s: f64,
    /// Axial strain `ε = ΔH/H0`, dimensionless.
    pub strain: f64,
    /// Axial stress `σ = F_z/(π D0²/4)`, Pa, positive in compression.
    pub stress_pa: f64,
    /// Damage: fraction of the beams broken, dimensionless.
    pub damage: f64,
    /// Beams broken so far.
    pub broken_beams: usize,
    /// Kinetic energy of the free grains, J.
    pub kinetic_energy_j: f64,
    /// Contact candidate pairs (unbonded pairs within reach).
    pub contact_pairs: usize,
}

/// Why a compression run ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum StopReason {
    /// The stress fell to `stop_stress_fraction · σ_c` after the peak.
    StressDropped,
    /// The strain went `post_peak_strain` past the peak without a new maximum.
    PastPeak,
    /// The strain reached `max_strain`.
    MaxStrain,
    /// The observer asked to stop.
    Interrupted,
    /// The numerics blew up (see [`Compression::divergence`]).
    Diverged,
}

/// Why and where a run's numerics blew up.
#[derive(Debug, Clone, PartialEq)]
pub struct Divergence {
    /// Step at which it was seen.
    pub step: u64,
    /// A grain concerned (the first non-finite one, or the fastest).
    pub particle: usize,
    /// What was seen.
    pub what: String,
    /// The likely cause and what to change.
    pub hint: String,
}

impl std::fmt::Display for Divergence {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "the run diverged at step {}: {} (grain {}); {}",
            self.step, self.what, self.particle, self.hint
        )
    }
}

/// The dynamic state of a compression run (what a checkpoint keeps besides the settings).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CompressionState {
    /// The engine's.
    pub engine: crate::engine::EngineState,
    /// Beams broken.
    pub broken: usize,
    /// Largest stress so far, Pa, and its step.
    pub peak: (f64, u64),
    /// Stress after the last step, Pa.
    pub stress: f64,
    /// Work done on the sample by the top layer, J.
    pub work_in: f64,
    /// The curve so far (rows on the `record_every` grid).
    pub curve: Vec<StressPoint>,
    /// Every break so far.
    pub breaks: Vec<BeamBreak>,
}

/// A [`CompressionState`] borrowed from the run (or from an owned state): the same bytes when
/// serialized, field for field, without a copy of the engine's state (see
/// [`crate::engine::EngineStateView`]).
#[derive(Debug, Clone, Serialize)]
pub struct CompressionStateView<'a> {
    /// The engine's.
    pub engine: crate::engine::EngineStateView<'a>,
    /// Beams broken.
    pub broken: usize,
    /// Largest stress so far, Pa, and its step.
    pub peak: (f64, u64),
    /// Stress after the last step, Pa.
    pub stress: f64,
    /// Work done on the sample by the top layer, J.
    pub work_in: f64,
    /// The curve so far (rows on the `record_every` grid).
    pub curve: std::borrow::Cow<'a, [StressPoint]>,
    /// Every break so far.
    pub breaks: &'a [BeamBreak],
}

impl CompressionState {
    /// This state, borrowed.
    pub fn view(&self) -> CompressionStateView<'_> {
        CompressionStateView {
            engine: self.engine.view(),
            broken: self.broken,
            peak: self.peak,
            stress: self.stress,
            work_in: self.work_in,
            curve: std::borrow::Cow::Borrowed(&self.curve),
            breaks: &self.breaks,
        }
    }
}

/// Sees the run as it goes (the telemetry's entry point). Every method has an empty default.
/// `Send`, so that the run can go on a worker of the thread pool. An error ends the run at
/// that step: [`Compression::run`] returns it, and the compression keeps its state up to
/// there ([`Compression::record`], [`Compression::state`]).
pub trait Observer: Send {
    /// After every step, with the beams that broke in it.
    fn step(&mut self, _run: &Compression, _breaks: &[BeamBreak]) -> Result<(), Error> {
        Ok(())
    }
    /// After every recorded row of the stress–strain curve.
    fn record(&mut self, _run: &Compression, _point: &StressPoint) -> Result<(), Error> {
        Ok(())
    }
    /// Whether the run should stop now (e.g. on a signal). Default: never.
    fn stop_requested(&mut self) -> bool {
        false
    }
}

/// Observes nothing.
#[derive(Debug, Default, Clone, Copy)]
pub struct NoObserver;

impl Observer for NoObserver {}

/// The compression experiment on a bonded sample.
#[derive(Debug, Clone)]
pub struct Compression {
    /// The bonded dynamics.
    pub engine: Engine,
    /// Role of each grain.
    pub roles: Vec<Role>,
    /// Grains of the bottom layer.
    pub bottom: Vec<u32>,
    /// Grains of the top layer.
    pub top: Vec<u32>,
    /// Sample height `H0`, m.
    pub height_m: f64,
    /// Sample diameter `D0`, m.
    pub diameter_m: f64,
    /// The top layer's schedule (`ε̇Δt`, `v0`, the ramp).
    pub schedule: Schedule,
    /// The resolved settings it was set up with.
    config: Config,
    /// `t_c` of the burst grouping, in steps (`bursts.tc_steps` unless set up otherwise).
    tc_steps: f64,
    /// Height of the top layer's grains at the start, m (for `ΔH`).
    top_z0: f64,
    /// Positions at the start of loading, m (for the reassembled sample).
    pub initial_positions: Vec<Vector3<f64>>,
    /// Each grain's index in the packing it was set up from (the identity unless renumbered).
    pub original_ids: Vec<u32>,
    /// Beams broken so far.
    pub broken: usize,
    /// Largest stress so far, Pa, and the step it was reached at.
    pub peak: (f64, u64),
    stop_fraction: f64,
    /// Local damping `α` of the configuration, and the fraction of `σ_c` below which it is
    /// off (`compression.local_damping_cutoff`).
    local_damping: (f64, f64),
    /// The top layer's mass, kg, when it slides sideways (`compression.top_layer_slides`).
    top_sliding_mass: Option<f64>,
    /// Whether each layer grain slides sideways on its own (`compression.frictionless_platens`).
    frictionless_platens: bool,
    /// The platens' Coulomb friction on the sliding layer grains (`compression.platen_friction`).
    platen_friction: f64,
    /// Whether the layer grains on frictionless platens turn freely
    /// (`compression.platen_grains_turn`).
    platen_grains_turn: bool,
    /// Whether the top layer turns as one rigid body (`compression.top_layer_tilts`).
    top_tilts: bool,
    post_peak_strain: f64,
    max_strain: f64,
    record_every: u64,
    stress: f64,
    /// Work done on the sample by the top layer so far, J (`Σ F_z v Δt`).
    work_in: f64,
    /// The stress–strain curve so far.
    pub curve: Vec<StressPoint>,
    /// Every break so far.
    pub breaks: Vec<BeamBreak>,
    /// Set when the numerics blew up.
    pub divergence: Option<Divergence>,
}

/// One symplectic Euler step of a grain of mass `m` (kg) sliding sideways on a platen with
/// Coulomb friction `μ` under the horizontal force `f` (N), pressed on the platen with `n ≥ 0`
/// (N): the velocity `u` (m/s) the force alone would give, `u + f Δt/m`, is held at zero if
/// the friction impulse `μ n Δt` can stop it (the grain sticks), else reduced by that impulse
/// along itself (the grain slides against the friction force). Returns the new velocity.
pub fn coulomb_slide(u: [f64; 2], f: [f64; 2], n: f64, mu: f64, m: f64, dt: f64) -> (f64, f64) {
    let trial = [u[0] + f[0] / m * dt, u[1] + f[1] / m * dt];
    let speed = trial[0].hypot(trial[1]);
    let stop = mu * n / m * dt;
    if speed <= stop {
        (0.0, 0.0)
    } else {
        let k = 1.0 - stop / speed;
        (trial[0] * k, trial[1] * k)
    }
}

impl Compression {
    /// Bonds `packing` on its Delaunay edges and sets up the loading of `config`.
    /// With `compression.grain_order = "morton"` the grains are renumbered first
    /// ([`crate::sample::order`]); [`Compression::original_ids`] maps them back.
    pub fn new(packing: &Packing, config: &Config) -> Result<Self, Error> {
        match config.compression.grain_order {
            GrainOrder::Sedimentation => {
                let net = BeamNetwork::for_packing(packing, &config.material, &config.bonds)?;
                Self::with_network(packing, net, config)
            }
            GrainOrder::Morton => {
                let order = crate::sample::morton_order(&packing.positions);
                let renumbered = packing.permuted(&order);
                let net = BeamNetwork::for_packing(&renumbered, &config.material, &config.bonds)?;
                let mut c = Self::with_network(&renumbered, net, config)?;
                c.original_ids = order;
                Ok(c)
            }
        }
    }

    /// Sets up the loading of `config` for `packing` bonded by `net`.
    pub fn with_network(
        packing: &Packing,
        net: BeamNetwork,
        config: &Config,
    ) -> Result<Self, Error> {
        let m = &config.material;
        let c = &config.compression;
        let mut bodies = Bodies::at_rest(&packing.positions, &packing.radii, m.density_kg_m3);
        if c.rotational_inertia_scaling {
            crate::engine::timestep::scale_rotational_inertia(&mut bodies, &net);
        }
        let roles = clamp_roles(packing, c.layer_thickness_rmax, c.layer_rule);
        let of = |role: Role| -> Vec<u32> {
            (0..roles.len() as u32)
                .filter(|&i| roles[i as usize] == role)
                .collect()
        };
        let (bottom, top) = (of(Role::Bottom), of(Role::Top));
        if bottom.is_empty() || top.is_empty() || bottom.len() + top.len() == roles.len() {
            return Err(Error::Setup(format!(
                "the clamped layers ({} bottom, {} top grains of {}) leave nothing to compress; \
                 check compression.layer_thickness_rmax and compression.layer_rule",
                bottom.len(),
                top.len(),
                roles.len()
            )));
        }
        let contacts = ContactParams {
            youngs: m.particle_youngs_modulus_pa,
            poisson: m.particle_poisson,
            // Set from the time step below.
            damping: 0.0,
            skin: c.skin_rmin * packing.r_min_m,
            friction: m.friction,
            tangential_ratio: c.tangential_ratio,
            tangential_law: c.tangential_law,
            tangential_viscosity: c.tangential_viscosity,
            rolling_friction: m.rolling_friction,
            rolling_viscosity: c.rolling_viscosity,
        };
        let b = &config.bonds;
        let params = EngineParams {
            dt_fraction: c.dt_fraction,
            dt_rule: c.dt_rule,
            beam_damping_ratio: c.beam_damping_ratio,
            beam_damping_rotation: c.beam_damping_rotation,
            beam_viscosity_dt: c.beam_viscosity_dt,
            local_damping: c.local_damping,
            thresholds: BreakThresholds {
                strain: b.strain_threshold,
                angle: b.bending_threshold_deg.to_radians(),
                scope: b.breaking,
                bending_angle: b.bending_angle,
                compression_strengthening: b.compression_strengthening,
            },
            contacts: Some(contacts),
            broken_contact: b.broken_contact,
            ..Default::default()
        };
        let beams = net.len();
        let mut engine = Engine::new(bodies, net, params);
        if b.weibull_shape > 0.0 {
            engine.set_threshold_factors(weibull_factors(beams, b.weibull_shape, config.seed));
        }
        let dt = engine.dt();
        engine.set_contact_damping(c.contact_damping_dt * dt);
        let (z_lo, z_hi) = extent(packing);
        let height_m = z_hi - z_lo;
        let v0 = c.strain_per_step * height_m / dt;
        let wave_speed = (m.beam_youngs_modulus_pa / m.density_kg_m3).sqrt();
        let ramp_steps = (c.ramp_transits * height_m / wave_speed / dt).round() as u64;
        for (i, role) in roles.iter().enumerate() {
            if *role != Role::Free {
                engine.set_fixed(i, true);
            }
        }
        let top_z0 = top
            .iter()
            .map(|&i| packing.positions[i as usize].z)
            .sum::<f64>()
            / top.len() as f64;
        let top_sliding_mass = c
            .top_layer_slides
            .then(|| top.iter().map(|&i| engine.bodies().mass[i as usize]).sum());
        Ok(Compression {
            initial_positions: packing.positions.clone(),
            original_ids: (0..packing.len() as u32).collect(),
            engine,
            roles,
            bottom,
            top,
            height_m,
            diameter_m: packing.diameter_m,
            schedule: Schedule {
                strain_per_step: c.strain_per_step,
                v0,
                ramp_steps,
            },
            config: config.clone(),
            tc_steps: config.bursts.tc_steps,
            top_z0,
            broken: 0,
            peak: (0.0, 0),
            stop_fraction: c.stop_stress_fraction,
            local_damping: (c.local_damping, c.local_damping_cutoff),
            top_sliding_mass,
            frictionless_platens: c.frictionless_platens,
            platen_friction: c.platen_friction,
            platen_grains_turn: c.platen_grains_turn,
            top_tilts: c.top_layer_tilts,
            post_peak_strain: c.post_peak_strain,
            max_strain: c.max_strain,
            record_every: c.record_every,
            stress: 0.0,
            work_in: 0.0,
            curve: Vec::new(),
            breaks: Vec::new(),
            divergence: None,
        })
    }

    /// The resolved settings it was set up with.
    pub fn config(&self) -> &Config {
        &self.config
    }

    /// `t_c` of the burst grouping, in steps: what the recording numbers its bursts by live
    /// and the analysis groups the break log by.
    pub fn tc_steps(&self) -> f64 {
        self.tc_steps
    }

    /// Sets `t_c` (in steps) before the run: the wave-crossing rule of
    /// [`crate::experiment::prepare`].
    pub fn set_tc_steps(&mut self, tc_steps: f64) {
        self.tc_steps = tc_steps;
    }

    /// Cross-section `π D0²/4`, m².
    pub fn area_m2(&self) -> f64 {
        0.25 * std::f64::consts::PI * self.diameter_m * self.diameter_m
    }

    /// Steps taken.
    pub fn step_count(&self) -> u64 {
        self.engine.steps()
    }

    /// The strain now, `ε = ΔH/H0`.
    pub fn strain(&self) -> f64 {
        self.strain_at(self.engine.steps() as f64)
    }

    /// The strain after `step` steps (see [`Schedule::strain_at`]).
    pub fn strain_at(&self, step: f64) -> f64 {
        self.schedule.strain_at(step)
    }

    /// The top layer's mean height now minus at the start, over `H0`: the strain measured
    /// from the positions (equal to [`Compression::strain`] to round-off).
    pub fn measured_strain(&self) -> f64 {
        let b = self.engine.bodies();
        let z = self
            .top
            .iter()
            .map(|&i| b.motion.pos[i as usize].z)
            .sum::<f64>()
            / self.top.len() as f64;
        (self.top_z0 - z) / self.height_m
    }

    /// The axial stress after the last step, Pa.
    pub fn stress(&self) -> f64 {
        self.stress
    }

    /// Fraction of the beams broken.
    pub fn damage(&self) -> f64 {
        self.broken as f64 / self.engine.net().len().max(1) as f64
    }

    /// The vertical force the sample exerts on the top layer after the last step, N.
    fn top_force(&self) -> f64 {
        // Summed in grain order: the same bits for any thread count.
        self.top
            .iter()
            .map(|&i| self.engine.forces()[i as usize].z)
            .sum()
    }

    /// Kinetic energy of the free grains, J.
    pub fn kinetic_energy(&self) -> f64 {
        let b = self.engine.bodies();
        let dt = self.engine.dt();
        (0..b.len())
            .filter(|&i| self.roles[i] == Role::Free)
            .map(|i| {
                0.5 * b.mass[i] * (b.motion.x1[i] / dt).norm_squared()
                    + 0.5 * b.inertia[i] * b.motion.w0[i].norm_squared()
            })
            .sum()
    }

    /// The current row of the stress–strain curve.
    pub fn point(&self) -> StressPoint {
        StressPoint {
            step: self.engine.steps(),
            time_s: self.engine.steps() as f64 * self.engine.dt(),
            strain: self.strain(),
            stress_pa: self.stress,
            damage: self.damage(),
            broken_beams: self.broken,
            kinetic_energy_j: self.kinetic_energy(),
            contact_pairs: self.engine.contact_pairs(),
        }
    }

    /// One time step; returns the beams that broke in it.
    pub fn step(&mut self) -> Vec<BeamBreak> {
        let v = self.schedule.top_speed(self.engine.steps() + 1);
        if self.top_tilts {
            if self.engine.steps() <= self.schedule.ramp_steps {
                self.move_top_body(v, false);
            }
        } else if self.engine.steps() <= self.schedule.ramp_steps {
            // The lateral velocity is each grain's own: zero when clamped, the layer's when it
            // slides as one body, the grain's when the platens are frictionless.
            for &i in &self.top {
                let lateral = self.engine.velocity(i as usize);
                self.engine
                    .set_prescribed_velocity(i as usize, Vector3::new(lateral.x, lateral.y, -v));
            }
        }
        // Local damping holds the loading quasi-static up to the failure; with a cutoff it lets
        // go once the stress has fallen below that fraction of the peak, so that the failure
        // itself runs dynamically. A function of the state alone: a resumed run does the same.
        let (alpha, cutoff) = self.local_damping;
        self.engine
            .set_local_damping(if cutoff == 0.0 || self.stress >= cutoff * self.peak.0 {
                alpha
            } else {
                0.0
            });
        let breaks = self.engine.step();
        self.broken += breaks.len();
        if self.top_tilts {
            self.move_top_body(v, true);
        } else if let Some(mass) = self.top_sliding_mass {
            self.slide_top_layer(mass, v);
        }
        if self.frictionless_platens {
            self.slide_layer_grains(v);
        }
        let force = self.top_force();
        self.stress = force / self.area_m2();
        self.work_in += force * v * self.engine.dt();
        if !self.stress.is_finite() && self.divergence.is_none() {
            self.divergence = Some(self.diagnose("the force on the top layer is not finite"));
        }
        if self.stress > self.peak.0 {
            self.peak = (self.stress, self.engine.steps());
        }
        breaks
    }

    /// Moves the sliding top layer on by one step of Newton's law for its horizontal motion,
    /// `M dv/dt = F_xy` (symplectic Euler: the force of this step sets the velocity of the
    /// next), the vertical speed staying `v`. The velocity lives in the grains' own state, so
    /// a checkpoint keeps it and a resumed run goes on bit for bit.
    fn slide_top_layer(&mut self, mass: f64, v: f64) {
        let (fx, fy) = self.top.iter().fold((0.0, 0.0), |(fx, fy), &i| {
            let f = self.engine.forces()[i as usize];
            (fx + f.x, fy + f.y)
        });
        let dt = self.engine.dt();
        let u = self.engine.velocity(self.top[0] as usize);
        let lateral = Vector3::new(u.x + fx / mass * dt, u.y + fy / mass * dt, -v);
        for &i in &self.top {
            self.engine.set_prescribed_velocity(i as usize, lateral);
        }
    }

    /// Sets the top layer's grains moving as one rigid body (`compression.top_layer_tilts`):
    /// each at `V + ω × (r − C)` and turning at `ω`, `C` the layer's centre of mass, `V_z =
    /// −v`. With `newton`, first one step of the body's laws of motion under the force `F` and
    /// the moment `τ` about `C` that the sample exerted on it in the last step: `I dω/dt = τ −
    /// ω × Iω` (Euler's equations, `I` the layer's inertia tensor about `C` now) and, when the
    /// layer slides (`top_layer_slides`), `M dV_xy/dt = F_xy`; symplectic Euler, as
    /// [`Compression::slide_top_layer`]. Otherwise the body's lateral velocity stays zero. The
    /// body's state is read back from its grains' velocities, so a checkpoint keeps it.
    fn move_top_body(&mut self, v: f64, newton: bool) {
        let slides = self.top_sliding_mass.is_some();
        let b = self.engine.bodies();
        let (pos, mass, inertia) = (&b.motion.pos, &b.mass, &b.inertia);
        let dt = self.engine.dt();
        let (mut mtot, mut moment, mut momentum) = (0.0, Vector3::zeros(), Vector3::zeros());
        for &i in &self.top {
            let i = i as usize;
            mtot += mass[i];
            moment += mass[i] * pos[i];
            momentum += mass[i] * b.motion.x1[i] / dt;
        }
        let centre = moment / mtot;
        let mut velocity = if slides {
            Vector3::new(momentum.x / mtot, momentum.y / mtot, 0.0)
        } else {
            Vector3::zeros()
        };
        let mut omega = b.motion.w0[self.top[0] as usize];
        if newton {
            let (f, m) = (self.engine.forces(), self.engine.moments());
            let (mut force, mut torque) = (Vector3::zeros(), Vector3::zeros());
            let mut tensor = nalgebra::Matrix3::zeros();
            for &i in &self.top {
                let i = i as usize;
                let d = pos[i] - centre;
                force += f[i];
                torque += d.cross(&f[i]) + m[i];
                tensor += nalgebra::Matrix3::identity() * (inertia[i] + mass[i] * d.norm_squared())
                    - mass[i] * d * d.transpose();
            }
            // The tensor of a body of grains is positive definite (each grain's own inertia is).
            if let Some(inverse) = tensor.try_inverse() {
                omega += inverse * (torque - omega.cross(&(tensor * omega))) * dt;
            }
            if slides {
                velocity.x += force.x / mtot * dt;
                velocity.y += force.y / mtot * dt;
            }
        }
        velocity.z = -v;
        for k in 0..self.top.len() {
            let i = self.top[k] as usize;
            let d = self.engine.bodies().motion.pos[i] - centre;
            self.engine
                .set_prescribed_velocity(i, velocity + omega.cross(&d));
            self.engine.set_prescribed_angular_velocity(i, omega);
        }
    }

    /// Moves every layer grain on by one step of Newton's law for its own horizontal motion,
    /// `m du/dt = F_xy` (symplectic Euler, as [`Compression::slide_top_layer`]), the vertical
    /// speed staying the layer's (`-v` on top, 0 at the bottom): frictionless platens. With
    /// `compression.platen_friction`, the step of [`coulomb_slide`] instead. With
    /// `compression.platen_grains_turn` each grain also turns under the moment on it,
    /// `I dω/dt = M`.
    fn slide_layer_grains(&mut self, v: f64) {
        let dt = self.engine.dt();
        let mu = self.platen_friction;
        // The sample presses the bottom layer down on its platen and the top layer up on its.
        for (layer, vz, up) in [(&self.bottom, 0.0, -1.0), (&self.top, -v, 1.0)] {
            for &i in layer {
                let i = i as usize;
                let f = self.engine.forces()[i];
                let m = self.engine.bodies().mass[i];
                let u = self.engine.velocity(i);
                let (ux, uy) = if mu > 0.0 {
                    coulomb_slide([u.x, u.y], [f.x, f.y], (up * f.z).max(0.0), mu, m, dt)
                } else {
                    (u.x + f.x / m * dt, u.y + f.y / m * dt)
                };
                self.engine
                    .set_prescribed_velocity(i, Vector3::new(ux, uy, vz));
                if self.platen_grains_turn {
                    // No torque from a frictionless platen: the grain turns under the
                    // sample's moment alone (symplectic Euler, as its sliding).
                    let w = self.engine.bodies().motion.w0[i]
                        + self.engine.moments()[i] / self.engine.bodies().inertia[i] * dt;
                    self.engine.set_prescribed_angular_velocity(i, w);
                }
            }
        }
    }

    /// A diagnostic of a blow-up seen as `what`: the first grain with a non-finite position
    /// or velocity, else the fastest.
    fn diagnose(&self, what: &str) -> Divergence {
        let b = self.engine.bodies();
        let bad = (0..b.len()).find(|&i| {
            !(b.motion.pos[i].iter().all(|x| x.is_finite())
                && b.motion.x1[i].iter().all(|x| x.is_finite()))
        });
        let (particle, what) = match bad {
            Some(i) => (
                i,
                format!("{what}; grain {i} has a non-finite position or velocity"),
            ),
            None => {
                let fastest = (0..b.len())
                    .max_by(|&i, &j| b.motion.x1[i].norm().total_cmp(&b.motion.x1[j].norm()))
                    .unwrap_or(0);
                (fastest, what.to_string())
            }
        };
        Divergence {
            step: self.engine.steps(),
            particle,
            what,
            hint: format!(
                "the time step ({:.3e} s) is probably too large for the stiffest beam or \
                 contact: lower compression.dt_fraction{}",
                self.engine.dt(),
                if self.config.compression.dt_rule == crate::engine::DtRule::Beam {
                    // The per-beam rule misses grains held by many beams at once.
                    ", or set compression.dt_rule = \"network\""
                } else {
                    ""
                }
            ),
        }
    }

    /// Checks the state for a blow-up (at the recorded steps): non-finite positions or
    /// velocities, or more kinetic energy than the loading has put in (a passive sample
    /// cannot make energy; a factor 2 and 1 nJ of slack cover the start-up).
    fn check_numerics(&mut self) {
        if self.divergence.is_some() {
            return;
        }
        let b = self.engine.bodies();
        let finite = b
            .motion
            .pos
            .iter()
            .zip(&b.motion.x1)
            .all(|(p, v)| p.iter().chain(v.iter()).all(|x| x.is_finite()));
        if !finite {
            self.divergence = Some(self.diagnose("non-finite positions or velocities"));
            return;
        }
        let kinetic = self.kinetic_energy();
        if kinetic > 2.0 * self.work_in.max(0.0) + 1e-9 {
            self.divergence = Some(self.diagnose(&format!(
                "the kinetic energy ({kinetic:.3e} J) exceeds twice the work the loading has \
                 done ({:.3e} J)",
                self.work_in
            )));
        }
    }

    /// The dynamic state, for a checkpoint.
    pub fn state(&self) -> CompressionState {
        let v = self.state_view();
        CompressionState {
            engine: v.engine.to_state(),
            broken: v.broken,
            peak: v.peak,
            stress: v.stress,
            work_in: v.work_in,
            curve: v.curve.into_owned(),
            breaks: v.breaks.to_vec(),
        }
    }

    /// The dynamic state, borrowed (what a checkpoint writes; [`Compression::state`] copies
    /// it): only the curve's rows on the `record_every` grid are copied.
    pub fn state_view(&self) -> CompressionStateView<'_> {
        CompressionStateView {
            engine: self.engine.state_view(),
            broken: self.broken,
            peak: self.peak,
            stress: self.stress,
            work_in: self.work_in,
            curve: self
                .curve
                .iter()
                .filter(|p| p.step.is_multiple_of(self.record_every))
                .copied()
                .collect(),
            breaks: &self.breaks,
        }
    }

    /// Continues from `state` (of a run of the same sample and settings).
    pub fn restore(&mut self, state: CompressionState) -> Result<(), Error> {
        self.engine
            .restore(state.engine)
            .map_err(|e| Error::Setup(format!("the checkpoint does not fit this sample: {e}")))?;
        self.broken = state.broken;
        self.peak = state.peak;
        self.stress = state.stress;
        self.work_in = state.work_in;
        self.curve = state.curve;
        self.breaks = state.breaks;
        self.divergence = None;
        Ok(())
    }

    /// Whether the stop rule says the run is over.
    pub fn stop_reason(&self) -> Option<StopReason> {
        if self.divergence.is_some() {
            return Some(StopReason::Diverged);
        }
        if self.broken > 0 && self.peak.0 > 0.0 && self.stress <= self.stop_fraction * self.peak.0 {
            Some(StopReason::StressDropped)
        } else if self.broken > 0
            && self.strain() - self.strain_at(self.peak.1 as f64) >= self.post_peak_strain
        {
            Some(StopReason::PastPeak)
        } else if self.strain() >= self.max_strain {
            Some(StopReason::MaxStrain)
        } else {
            None
        }
    }

    /// Runs until the stop rule ends it, reporting progress in strain (`max_strain` = 100 %)
    /// and handing every step to `observer`; ends early with the observer's first error.
    ///
    /// The steps run on a worker of the current thread pool, not on the calling thread: a
    /// step has several parallel loops, and each one started from outside the pool would
    /// hand its work to a sleeping worker and wait to be woken (≈ 10 % of a one-thread step).
    pub fn run(
        &mut self,
        progress: &mut dyn Progress,
        observer: &mut dyn Observer,
    ) -> Result<RunRecord, Error> {
        rayon::scope(|_| self.run_on_this_thread(progress, observer))
    }

    /// [`Compression::run`] on the calling thread.
    fn run_on_this_thread(
        &mut self,
        progress: &mut dyn Progress,
        observer: &mut dyn Observer,
    ) -> Result<RunRecord, Error> {
        let total = self.schedule.steps_to(self.max_strain);
        progress.start("compression", total);
        if self.curve.is_empty() {
            let p = self.point();
            self.curve.push(p);
            observer.record(self, &p)?;
        }
        let report_every = (total / 1000).max(1);
        let stop = loop {
            let new = self.step();
            if self.divergence.is_none() {
                self.breaks.extend_from_slice(&new);
            }
            // An observer's error ends the run once this step's own bookkeeping is done (its
            // row of the curve included), so that what is kept, and a checkpoint of it, is
            // the state after a whole step.
            let mut seen = observer.step(self, &new);
            let on_grid = self.engine.steps().is_multiple_of(self.record_every);
            if on_grid {
                self.check_numerics();
            }
            let stop = self.stop_reason().or_else(|| {
                (seen.is_err() || observer.stop_requested()).then_some(StopReason::Interrupted)
            });
            if (on_grid || stop.is_some()) && self.divergence.is_none() {
                // Kept first, so that an observer sees the curve with this row in it.
                let p = self.point();
                self.curve.push(p);
                if seen.is_ok() {
                    seen = observer.record(self, &p);
                }
            }
            if let Err(e) = seen {
                progress.finish();
                return Err(e);
            }
            if self.engine.steps().is_multiple_of(report_every) {
                progress.set(
                    self.engine.steps().min(total),
                    &format!(
                        "ε = {:.5}, σ = {:.1} MPa (peak {:.1}), {} beams broken",
                        self.strain(),
                        self.stress * 1e-6,
                        self.peak.0 * 1e-6,
                        self.broken
                    ),
                );
            }
            if let Some(stop) = stop {
                break stop;
            }
        };
        progress.finish();
        // The analysis of the record comes next: the steps' working memory need not sit
        // beside it (a later step rebuilds it).
        self.engine.release_working_memory();
        Ok(self.record(stop))
    }

    /// The record of the run so far, ended by `stop`.
    pub fn record(&self, stop: StopReason) -> RunRecord {
        let e = &self.engine;
        let intact = record::intact_after(e.net().len(), &self.breaks);
        // The break log is the network's history: only a diverged step breaks beams that the
        // log leaves out (its tables end before it).
        debug_assert!(self.divergence.is_some() || intact == e.net().intact);
        let b = e.bodies();
        RunRecord {
            config: self.config.clone(),
            tc_steps: self.tc_steps,
            schedule: self.schedule,
            dt_secs: e.dt(),
            height_m: self.height_m,
            diameter_m: self.diameter_m,
            beam_a: e.net().a.clone(),
            beam_b: e.net().b.clone(),
            intact,
            initial_positions: self.initial_positions.clone(),
            original_ids: self.original_ids.clone(),
            final_positions: b.motion.pos.clone(),
            mass: b.mass.clone(),
            radius: b.radius.clone(),
            roles: self.roles.clone(),
            bottom: self.bottom.clone(),
            top: self.top.clone(),
            steps: e.steps(),
            contact_rebuilds: e.contact_rebuilds(),
            curve: self.curve.clone(),
            breaks: self.breaks.clone(),
            stop,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::{LayerRule, Packing, Role, Vector3, clamp_roles, coulomb_slide, other};

    /// A block of mass `m` at rest, pushed by `f` against a friction `μ n`: it stays put while
    /// `f ≤ μ n`; above, it gains `(f − μ n) Δt / m` a step. Moving, the friction takes
    /// `μ n Δt / m` off its speed along its own direction until it stops (and then stays).
    #[test]
    fn a_block_on_a_rough_platen_sticks_and_slips_as_coulomb_says() {
        let (m, dt, n, mu) = (2.0, 0.1, 10.0, 0.5);
        assert_eq!(
            coulomb_slide([0.0, 0.0], [4.9, 0.0], n, mu, m, dt),
            (0.0, 0.0)
        );
        assert_eq!(
            coulomb_slide([0.0, 0.0], [3.0, 4.0], n, mu, m, dt),
            (0.0, 0.0)
        );
        let (ux, uy) = coulomb_slide([0.0, 0.0], [6.0, 8.0], n, mu, m, dt);
        // |f| = 10 > μ n = 5: the net force is 5 N along (0.6, 0.8).
        assert!((ux - 5.0 * 0.6 * dt / m).abs() < 1e-15 && (uy - 5.0 * 0.8 * dt / m).abs() < 1e-15);
        // Sliding at 1 m/s along −y with no push: each step takes μ n Δt/m = 0.25 m/s off.
        let mut u = (0.0, -1.0);
        for expected in [-0.75, -0.5, -0.25, 0.0, 0.0] {
            u = coulomb_slide([u.0, u.1], [0.0, 0.0], n, mu, m, dt);
            assert!(u.0 == 0.0 && (u.1 - expected).abs() < 1e-15, "{u:?}");
        }
        // Not pressed on its platen, nothing holds it: Newton's law alone.
        assert_eq!(
            coulomb_slide([0.5, 0.0], [1.0, -2.0], 0.0, mu, m, dt),
            (0.5 + 1.0 / m * dt, -2.0 / m * dt)
        );
    }

    /// A column: four grains of radius 1 on the floor, one at each height 3 … 8, one on top at
    /// 10 (the sample from 0 to 11, `R_max = 1`, layers 2 thick).
    fn column() -> Packing {
        let mut positions: Vec<Vector3<f64>> = (0..4)
            .map(|k| Vector3::new(2.0 * k as f64, 0.0, 1.0))
            .collect();
        positions.extend((3..=8).map(|z| Vector3::new(0.0, 0.0, z as f64)));
        positions.push(Vector3::new(0.0, 0.0, 10.0));
        let n = positions.len();
        Packing {
            positions,
            radii: vec![1.0; n],
            diameter_m: 8.0,
            height_m: 11.0,
            r_min_m: 1.0,
        }
    }

    #[test]
    fn the_looser_layer_grows_inward_to_the_other_solid_volume() {
        use Role::{Bottom as B, Free as F, Top as T};
        let p = column();
        // Thickness 2: centres below 2 and above 9.
        assert_eq!(
            clamp_roles(&p, 2.0, LayerRule::Thickness),
            [B, B, B, B, F, F, F, F, F, F, T]
        );
        // The bottom holds four grains: the top takes the three highest free ones.
        assert_eq!(
            clamp_roles(&p, 2.0, LayerRule::EqualVolume),
            [B, B, B, B, F, F, F, T, T, T, T]
        );
        // Mirrored in height, the same layers mirrored.
        let mut m = p.clone();
        for q in &mut m.positions {
            q.z = 11.0 - q.z;
        }
        let flip = |r: &Role| other(*r);
        assert_eq!(
            clamp_roles(&m, 2.0, LayerRule::EqualVolume),
            clamp_roles(&p, 2.0, LayerRule::EqualVolume)
                .iter()
                .map(flip)
                .collect::<Vec<_>>()
        );
        // A layer never takes the other's grains: thick layers leave nothing free.
        assert!(
            !clamp_roles(&p, 4.5, LayerRule::EqualVolume).contains(&F),
            "{:?}",
            clamp_roles(&p, 4.5, LayerRule::EqualVolume)
        );
    }
}
