//! Dynamics of the bonded network (model.md §3 and §5): grains as rigid spheres, beams as
//! co-rotational Euler–Bernoulli elements, the third-order Gear predictor–corrector for
//! translation and for rotation (unit quaternions), and beam breaking every step.
//!
//! One step, in this order:
//! 1. predict positions, velocities and angular velocities (Gear, Pascal's triangle); the
//!    predicted orientation turns the old one by the integral of the predictor's `ω(t)`;
//! 2. beam loads at the predicted state, in parallel, one buffer entry per beam
//!    (elastic, plus dashpots on the axial and relative angular velocity: a damping ratio
//!    and a Kelvin–Voigt time, both optional);
//! 3. breaking: every intact beam whose criterion (paper Eq. 8, with the run's
//!    [`BreakingScope`](crate::bonds::beam::BreakingScope) and the beam's thresholds) exceeds
//!    1 breaks in this step — it exerts nothing from this step on, and a [`BeamBreak`] event
//!    is handed out of the step;
//! 4. gather: each grain sums its beams' loads in a fixed order (no float atomics), so one
//!    and many threads give the same bits;
//! 5. correct (Gear), fixed grains excepted, with Cundall's local damping of the forces and
//!    moments when it is on; orientations turn by the mean of the forward
//!    (from the old state) and backward (from the corrected state) integrals of `ω(t)`.
//!
//! The stages are methods of the engine in `step.rs`, in this order; its settings are in
//! `params.rs`, the state a checkpoint keeps in `state.rs`. Steps 1 and 4–5 are one parallel
//! pass over the grains each (`grains.rs`), step 2 one over the beams (`loads.rs`); every
//! pass runs over fixed chunks, each a plain loop compiled for AVX2 where the CPU has it
//! (`wide.rs`), with the same bits as the baseline instructions. Where it has AVX2, the beam
//! pass computes four beams' kernel elements at once, one quantity of the four in each
//! register (`lanes.rs`), again with the same bits.
//!
//! [`Integrator::Verlet`] replaces 1 and 5 by the half kicks and the drift of velocity Verlet.
//!
//! Contacts between unbonded grains (see [`crate::contacts`]) join the gather; grains marked
//! `fixed` move as prescribed (the clamped layers of [`crate::compression`]).

use nalgebra::{Matrix3, UnitQuaternion, Vector3};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use crate::bonds::beam::{BreakThresholds, Dominant, Kernels, deformation, stored_energy};
use crate::bonds::network::BeamNetwork;
use crate::contacts::{
    BrokenContact, ContactList, TangentialLaw, cundall_strack, hertz_normal, hertz_stiffness,
    viscous_friction,
};
use crate::integrate::gear;

mod bodies;
mod grains;
mod lanes;
mod loads;
mod params;
mod state;
mod step;
pub mod timestep;
mod wide;

pub use bodies::{Bodies, Motion, grain_mass};
use loads::{EndLoads, beam_loads, contact_loads, dashpots, gather_chunk};
pub use params::{DEFAULT_DT_FRACTION, DtRule, EngineParams, Integrator};
pub use state::{EngineState, EngineStateView};
use step::GearScratch;

pub use wide::Simd;

/// Grains per parallel chunk of the per-grain loops (each chunk a plain loop).
const GRAIN_CHUNK: usize = 512;

/// A beam that broke, as handed out of the step that broke it.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct BeamBreak {
    /// Step at which it broke (the first whose criterion exceeded 1).
    pub step: u64,
    /// Beam id.
    pub beam: u32,
    /// Midpoint of the beam at breaking, m.
    pub midpoint: [f64; 3],
    /// Which term of the criterion was the larger.
    pub dominant: Dominant,
    /// Elastic energy the beam stored when it broke, J.
    pub energy_j: f64,
}

/// The bonded network in motion. Its fields are private: it caches what it derives from
/// them (the time step's Gear scaling, the dashpots, the kernels, the beams of each grain), and
/// the setters below keep those caches true.
#[derive(Debug, Clone)]
pub struct Engine {
    /// Grains.
    bodies: Bodies,
    /// Beams.
    net: BeamNetwork,
    /// Parameters.
    params: EngineParams,
    /// Time step, s (private: changing it must rescale the Gear derivatives, [`Engine::set_dt`]).
    dt: f64,
    /// Steps taken.
    step: u64,
    /// Force each grain felt in the last step (beams and contacts), N.
    force: Vec<Vector3<f64>>,
    /// Moment each grain felt in the last step, N·m.
    moment: Vec<Vector3<f64>>,
    loads: Vec<EndLoads>,
    /// Dashpot coefficients of each beam (see [`dashpots`]), for the settings `dashpot_key`.
    dashpot: Vec<[f64; 2]>,
    dashpot_key: (f64, f64, f64),
    /// Each beam's factors on `ε_th` and `Θ_th` (threshold disorder); empty: all beams have
    /// the thresholds of the parameters.
    threshold_factors: Vec<[f64; 2]>,
    /// Scratch: each grain's rotation matrix.
    rot: Vec<Matrix3<f64>>,
    /// The beams' kernels, if every beam has one (else none: the general element is used).
    kernels: Kernels,
    /// Whether the steps' working memory is freed ([`Engine::release_working_memory`]): the
    /// kernels may be empty by design (a beam with no kernel), so their length cannot say.
    released: bool,
    /// Per-grain buffers of the Gear step, kept between steps.
    scratch: GearScratch,
    /// Rebuilds of the contact candidate list so far.
    contact_rebuilds: u64,
    /// Scratch for the contacts' updated tangential histories.
    contact_history_scratch: Vec<Vector3<f64>>,
    /// For grain i, `incidence[offsets[i]..offsets[i+1]]` lists its beams with the end it
    /// holds (`true` for end a), in beam order.
    offsets: Vec<usize>,
    incidence: Vec<(u32, bool)>,
    /// Whether the Gear derivatives have been started from the current state.
    started: bool,
    /// Contact candidates.
    contact_list: ContactList,
    /// Force of each candidate pair on its first grain (the second feels the opposite).
    contact_force: Vec<Vector3<f64>>,
    /// Moments of each candidate pair's tangential force on its two grains.
    contact_moment: Vec<(Vector3<f64>, Vector3<f64>)>,
    /// With [`BrokenContact::RestLength`]: the beams whose rest length exceeds their grains'
    /// radii, `(a, b, l0, beam)`, sorted by the pair; empty otherwise.
    gapped_beams: Vec<(u32, u32, f64, u32)>,
    /// With [`BrokenContact::RestLength`]: the distance at which each candidate pair begins to
    /// touch (`l0` for a gapped broken beam, `R_i + R_j` else); derived from the list, rebuilt
    /// when `touch_stale`.
    contact_touch: Vec<f64>,
    touch_stale: bool,
}

/// Whether grains `a < b` are held by an intact beam (they feel no contact force): a look
/// through `a`'s few beams in the incidence index of `net` (no set of the pairs, which took
/// ≈ 20 bytes a beam).
fn held_by_a_beam(
    net: &BeamNetwork,
    offsets: &[usize],
    incidence: &[(u32, bool)],
    a: u32,
    b: u32,
) -> bool {
    incidence[offsets[a as usize]..offsets[a as usize + 1]]
        .iter()
        .any(|&(k, end_a)| {
            let k = k as usize;
            end_a && net.b[k] == b && net.intact[k]
        })
}

/// One contact's force on its first grain, its moments on the two grains, and its updated
/// tangential history.
type ContactResult = (Vector3<f64>, Vector3<f64>, Vector3<f64>, Vector3<f64>);

impl Engine {
    /// Contact forces of the candidate pairs at positions `pos` and velocities `vel`, one
    /// entry per pair (rebuilding the candidates first if they are stale).
    fn update_contacts(
        &mut self,
        pos: &[Vector3<f64>],
        vel: &[Vector3<f64>],
        w: &[Vector3<f64>],
        commit: bool,
        stale: Option<bool>,
    ) {
        let Some(cp) = self.params.contacts else {
            return;
        };
        if stale.unwrap_or_else(|| self.contact_list.stale(pos, cp.skin)) {
            // Broken gapped beams whose rest length is within a skin: candidates too, however
            // far their spheres are apart (none unless the contact begins at the rest length).
            let extra: Vec<(u32, u32)> = self
                .gapped_beams
                .iter()
                .filter(|&&(a, b, l0, k)| {
                    let reach = l0 + cp.skin;
                    !self.net.intact[k as usize]
                        && (pos[a as usize] - pos[b as usize]).norm_squared() < reach * reach
                })
                .map(|&(a, b, _, _)| (a, b))
                .collect();
            let (net, offsets, incidence) = (&self.net, &self.offsets, &self.incidence);
            self.contact_list.rebuild(
                pos,
                &self.bodies.radius,
                cp.skin,
                |a, b| held_by_a_beam(net, offsets, incidence, a, b),
                &extra,
            );
            self.contact_rebuilds += 1;
            self.touch_stale = true;
        }
        if self.params.broken_contact == BrokenContact::RestLength
            && (self.touch_stale || self.contact_touch.len() != self.contact_list.pairs.len())
        {
            let (gapped, radius) = (&self.gapped_beams, &self.bodies.radius);
            self.contact_touch = self
                .contact_list
                .pairs
                .iter()
                .map(|&(a, b)| {
                    let spheres = radius[a as usize] + radius[b as usize];
                    match gapped.binary_search_by(|g| (g.0, g.1).cmp(&(a, b))) {
                        Ok(g) => gapped[g].2.max(spheres),
                        Err(_) => spheres,
                    }
                })
                .collect();
            self.touch_stale = false;
        }
        // Written in place into buffers kept between steps.
        let pairs = self.contact_list.pairs.len();
        let zero = Vector3::zeros();
        let mut force = std::mem::take(&mut self.contact_force);
        let mut moment = std::mem::take(&mut self.contact_moment);
        let mut history_out = std::mem::take(&mut self.contact_history_scratch);
        force.resize(pairs, zero);
        moment.resize(pairs, (zero, zero));
        history_out.resize(pairs, zero);
        let radius = &self.bodies.radius;
        let mass = &self.bodies.mass;
        let inertia = &self.bodies.inertia;
        let dt = self.dt;
        let cl = &self.contact_list;
        let touch = &self.contact_touch;
        let contact = |k: usize, &(i, j): &(u32, u32), &history: &Vector3<f64>| -> ContactResult {
            let zero = Vector3::zeros();
            let (i, j) = (i as usize, j as usize);
            let d = pos[i] - pos[j];
            let dist = d.norm();
            let xi = if touch.is_empty() {
                radius[i] + radius[j] - dist
            } else {
                touch[k] - dist
            };
            if xi <= 0.0 {
                return (zero, zero, zero, zero);
            }
            let n = d / dist;
            let xi_dot = -(vel[i] - vel[j]).dot(&n);
            let k = hertz_stiffness(cp.youngs, cp.poisson, radius[i], radius[j]);
            let f_n = hertz_normal(k, cp.damping, xi, xi_dot);
            // Rolling resistance on the rolling part of the relative spin (the twist about the
            // normal is left free), capped at `μ_r R_eff F_n`.
            let rolling = if cp.rolling_friction > 0.0 {
                let w_rel = w[i] - w[j];
                let w_roll = w_rel - n * n.dot(&w_rel);
                let i_red = inertia[i] * inertia[j] / (inertia[i] + inertia[j]);
                let r_eff = radius[i] * radius[j] / (radius[i] + radius[j]);
                let gamma = cp.rolling_viscosity * i_red / dt;
                viscous_friction(&w_roll, gamma, cp.rolling_friction * r_eff, f_n)
            } else {
                zero
            };
            if cp.friction <= 0.0 {
                return (n * f_n, rolling, -rolling, zero);
            }
            // Velocities of the two grains' material at the contact point.
            let v_rel =
                (vel[i] + w[i].cross(&(-n * radius[i]))) - (vel[j] + w[j].cross(&(n * radius[j])));
            let v_t = v_rel - n * n.dot(&v_rel);
            let mut h = history;
            let f_t = match cp.tangential_law {
                TangentialLaw::Spring => {
                    let k_t = cp.tangential_ratio * 1.5 * k * xi.sqrt();
                    cundall_strack(&mut h, &n, &v_t, dt, k_t, cp.friction, f_n)
                }
                TangentialLaw::Viscous => {
                    let m_red = mass[i] * mass[j] / (mass[i] + mass[j]);
                    let gamma = cp.tangential_viscosity * m_red / dt;
                    viscous_friction(&v_t, gamma, cp.friction, f_n)
                }
            };
            let m_i = (-n * radius[i]).cross(&f_t) + rolling;
            let m_j = (n * radius[j]).cross(&(-f_t)) - rolling;
            (n * f_n + f_t, m_i, m_j, h)
        };
        force
            .par_iter_mut()
            .zip(moment.par_iter_mut())
            .zip(history_out.par_iter_mut())
            .zip(cl.pairs.par_iter().zip(cl.history.par_iter()))
            .enumerate()
            // Split only a long list: a thousand contacts take less time than handing half
            // of them to another thread (before the peak there are about that many).
            .with_min_len(4096)
            .for_each(|(k, (((f, m), h), (pair, history)))| {
                let (fc, m_i, m_j, h_new) = contact(k, pair, history);
                *f = fc;
                *m = (m_i, m_j);
                *h = h_new;
            });
        self.contact_force = force;
        self.contact_moment = moment;
        if commit {
            std::mem::swap(&mut self.contact_list.history, &mut history_out);
        }
        self.contact_history_scratch = history_out;
    }

    /// Each grain's force and moment from its beams' current loads and its contacts, summed in
    /// a fixed order.
    fn gather(&self) -> (Vec<Vector3<f64>>, Vec<Vector3<f64>>) {
        let n = self.bodies.len();
        let (mut force, mut moment) = (vec![Vector3::zeros(); n], vec![Vector3::zeros(); n]);
        self.gather_into(&mut force, &mut moment);
        (force, moment)
    }

    /// [`Engine::gather`] into `force` and `moment` (one entry per grain).
    fn gather_into(&self, force: &mut [Vector3<f64>], moment: &mut [Vector3<f64>]) {
        let contacts = contact_loads(
            &self.params,
            &self.contact_list,
            &self.contact_force,
            &self.contact_moment,
        );
        force
            .par_chunks_mut(GRAIN_CHUNK)
            .zip(moment.par_chunks_mut(GRAIN_CHUNK))
            .enumerate()
            .for_each(|(c, (force, moment))| {
                gather_chunk(
                    self.params.simd,
                    c * GRAIN_CHUNK,
                    force,
                    moment,
                    &self.loads,
                    &self.offsets,
                    &self.incidence,
                    contacts,
                )
            });
    }

    /// Recomputes the beams' dashpot coefficients if the damping settings or the time step
    /// changed.
    fn refresh_dashpots(&mut self) {
        let p = &self.params;
        let key = (p.beam_damping_ratio, p.beam_viscosity_dt, self.dt);
        if self.dashpot_key != key {
            self.dashpot = dashpots(
                &self.net,
                &self.bodies,
                p.beam_damping_ratio,
                p.beam_viscosity_dt * self.dt,
            );
            self.dashpot_key = key;
        }
    }

    /// Gives each beam its own thresholds: beam `k`'s `ε_th` and `Θ_th` are those of the
    /// parameters times `factors[k]` (the threshold disorder); an empty list restores the
    /// same thresholds for all. Panics if the list is neither empty nor one pair per beam.
    pub fn set_threshold_factors(&mut self, factors: Vec<[f64; 2]>) {
        assert!(
            factors.is_empty() || factors.len() == self.net.len(),
            "{} threshold factors for {} beams",
            factors.len(),
            self.net.len()
        );
        self.threshold_factors = factors;
    }

    /// Each beam's thresholds (the parameters' times the beam's disorder factors).
    pub fn beam_thresholds(&self, k: usize) -> BreakThresholds {
        match self.threshold_factors.get(k) {
            Some(&[fs, fa]) => self.params.thresholds.scaled(fs, fa),
            None => self.params.thresholds,
        }
    }

    /// Starts the Gear scheme from the current positions and velocities: the higher scaled
    /// derivatives are set from the forces (acceleration) and their central difference along
    /// the motion (jerk), instead of zero. Starting with a zero jerk leaves an energy error of
    /// order `Δt²` that never goes away.
    fn start(&mut self) {
        self.refresh_dashpots();
        let dt = self.dt;
        let b = &self.bodies;
        let n = b.len();
        let vel: Vec<Vector3<f64>> = b.motion.x1.iter().map(|x| x / dt).collect();
        let w = b.motion.w0.clone();
        let accelerations = |engine: &mut Engine, shift: f64| {
            let b = &engine.bodies;
            let pos: Vec<Vector3<f64>> = (0..n).map(|i| b.motion.pos[i] + vel[i] * shift).collect();
            let q: Vec<UnitQuaternion<f64>> = (0..n)
                .map(|i| UnitQuaternion::from_scaled_axis(w[i] * shift) * b.motion.q[i])
                .collect();
            beam_loads(
                &engine.net,
                &engine.params,
                &engine.dashpot,
                &engine.threshold_factors,
                &engine.kernels,
                &pos,
                &q,
                &vel,
                &w,
                &mut engine.rot,
                false,
                &mut engine.loads,
            );
            engine.update_contacts(&pos, &vel, &w, false, None);
            // The accelerations, in the gather's buffers (at 10⁶ grains each per-grain array
            // is 24 MB: the start keeps as few as it can).
            let (mut a, mut alpha) = engine.gather();
            let b = &engine.bodies;
            for i in 0..n {
                a[i] /= b.mass[i];
                alpha[i] /= b.inertia[i];
            }
            (a, alpha)
        };
        let (a0, al0) = accelerations(self, 0.0);
        // The forces now, for the first kick of velocity Verlet.
        self.force = (0..n).map(|i| a0[i] * self.bodies.mass[i]).collect();
        self.moment = (0..n).map(|i| al0[i] * self.bodies.inertia[i]).collect();
        // The derivatives that need the present accelerations only (the shifted evaluations
        // below read positions, orientations and velocities, not these).
        let b = &mut self.bodies;
        for i in (0..n).filter(|&i| !b.fixed[i]) {
            b.motion.x2[i] = a0[i] * (0.5 * dt * dt);
            b.motion.w1[i] = al0[i] * dt;
            b.motion.w3[i] = Vector3::zeros();
        }
        drop((a0, al0));
        let (ap, alp) = accelerations(self, dt);
        let (am, alm) = accelerations(self, -dt);
        let b = &mut self.bodies;
        for i in (0..n).filter(|&i| !b.fixed[i]) {
            let jerk = (ap[i] - am[i]) / (2.0 * dt);
            let alpha_dot = (alp[i] - alm[i]) / (2.0 * dt);
            b.motion.x3[i] = jerk * (dt * dt * dt / 6.0);
            b.motion.w2[i] = alpha_dot * (0.5 * dt * dt);
        }
        self.started = true;
    }

    /// An engine for `bodies` bonded by `net`.
    pub fn new(bodies: Bodies, net: BeamNetwork, params: EngineParams) -> Self {
        let n = bodies.len();
        let omega = match params.dt_rule {
            DtRule::Beam => timestep::max_frequency(&bodies, &net),
            DtRule::Network => timestep::gershgorin_frequency(&bodies, &net),
        };
        let dt = if omega > 0.0 {
            params.dt_fraction * 2.0 / omega
        } else {
            1e-9
        };
        let (offsets, incidence) =
            crate::contacts::incidence_index(n, net.len(), |k| (net.a[k], net.b[k]));
        let mut gapped_beams = Vec::new();
        if params.broken_contact == BrokenContact::RestLength {
            for k in 0..net.len() {
                let (a, b) = (net.a[k].min(net.b[k]), net.a[k].max(net.b[k]));
                if net.l0[k] > bodies.radius[a as usize] + bodies.radius[b as usize] {
                    gapped_beams.push((a, b, net.l0[k], k as u32));
                }
            }
            gapped_beams.sort_unstable_by_key(|g| (g.0, g.1));
        }
        let mut engine = Engine {
            bodies,
            net,
            params,
            dt,
            step: 0,
            force: vec![Vector3::zeros(); n],
            moment: vec![Vector3::zeros(); n],
            loads: Vec::new(),
            dashpot: Vec::new(),
            dashpot_key: (0.0, 0.0, f64::NAN),
            threshold_factors: Vec::new(),
            rot: Vec::new(),
            kernels: Kernels::default(),
            released: true,
            scratch: GearScratch::default(),
            contact_rebuilds: 0,
            contact_history_scratch: Vec::new(),
            offsets,
            incidence,
            started: false,
            contact_list: ContactList::default(),
            contact_force: Vec::new(),
            contact_moment: Vec::new(),
            gapped_beams,
            contact_touch: Vec::new(),
            touch_stale: true,
        };
        engine.rebuild_working_memory();
        engine.set_dt(dt);
        engine
    }

    /// The grains: their fixed properties and their motion.
    pub fn bodies(&self) -> &Bodies {
        &self.bodies
    }

    /// The grains' positions, orientations and their Gear derivatives.
    pub fn motion(&self) -> &Motion {
        &self.bodies.motion
    }

    /// The beams, with which are intact.
    pub fn net(&self) -> &BeamNetwork {
        &self.net
    }

    /// The parameters.
    pub fn params(&self) -> &EngineParams {
        &self.params
    }

    /// The force each grain felt in the last step (beams and contacts), N.
    pub fn forces(&self) -> &[Vector3<f64>] {
        &self.force
    }

    /// The moment each grain felt in the last step, N·m.
    pub fn moments(&self) -> &[Vector3<f64>] {
        &self.moment
    }

    /// Makes grain `i`'s motion prescribed (it keeps its velocity; the forces on it are
    /// recorded but not applied) or free again.
    pub fn set_fixed(&mut self, i: usize, fixed: bool) {
        self.bodies.fixed[i] = fixed;
    }

    /// Moves grain `i` to `p` (m); the integrator restarts from the new state.
    pub fn set_position(&mut self, i: usize, p: Vector3<f64>) {
        self.bodies.motion.pos[i] = p;
        self.started = false;
    }

    /// Which instances of the hot loops run (the same bits either way).
    pub fn set_simd(&mut self, simd: Simd) {
        self.params.simd = simd;
    }

    /// Cundall's local damping `α` from the next step on (0: none).
    pub fn set_local_damping(&mut self, alpha: f64) {
        self.params.local_damping = alpha;
    }

    /// The contacts' viscoelastic constant `A` (s) from the next step on; nothing without
    /// contacts.
    pub fn set_contact_damping(&mut self, a: f64) {
        if let Some(cp) = self.params.contacts.as_mut() {
            cp.damping = a;
        }
    }

    /// The time step, s.
    pub fn dt(&self) -> f64 {
        self.dt
    }

    /// Steps taken so far.
    pub fn steps(&self) -> u64 {
        self.step
    }

    /// Changes the time step, rescaling the Gear derivatives.
    pub fn set_dt(&mut self, dt: f64) {
        let f = dt / self.dt;
        let b = &mut self.bodies;
        for i in 0..b.len() {
            gear::rescale(
                [
                    &mut b.motion.x1[i],
                    &mut b.motion.x2[i],
                    &mut b.motion.x3[i],
                ],
                f,
            );
            gear::rescale(
                [
                    &mut b.motion.w1[i],
                    &mut b.motion.w2[i],
                    &mut b.motion.w3[i],
                ],
                f,
            );
        }
        self.dt = dt;
    }

    /// Sets the velocity of grain `i` (m/s).
    pub fn set_velocity(&mut self, i: usize, v: Vector3<f64>) {
        self.bodies.motion.x1[i] = v * self.dt;
        self.started = false;
    }

    /// Changes the prescribed velocity of a fixed grain `i` (m/s) without restarting the
    /// integrator (its motion does not come from forces). For a free grain use
    /// [`Engine::set_velocity`].
    pub fn set_prescribed_velocity(&mut self, i: usize, v: Vector3<f64>) {
        debug_assert!(self.bodies.fixed[i], "grain {i} is not fixed");
        self.bodies.motion.x1[i] = v * self.dt;
    }

    /// Changes the prescribed angular velocity of a fixed grain `i` (rad/s) without
    /// restarting the integrator, as [`Engine::set_prescribed_velocity`] does its velocity.
    pub fn set_prescribed_angular_velocity(&mut self, i: usize, w: Vector3<f64>) {
        debug_assert!(self.bodies.fixed[i], "grain {i} is not fixed");
        self.bodies.motion.w0[i] = w;
    }

    /// Sets the angular velocity of grain `i` (rad/s).
    pub fn set_angular_velocity(&mut self, i: usize, w: Vector3<f64>) {
        self.bodies.motion.w0[i] = w;
        self.started = false;
    }

    /// Velocity of grain `i`, m/s.
    pub fn velocity(&self, i: usize) -> Vector3<f64> {
        self.bodies.motion.x1[i] / self.dt
    }

    /// Number of contact candidate pairs (unbonded pairs within reach at the last build).
    pub fn contact_pairs(&self) -> usize {
        self.contact_list.pairs.len()
    }

    /// Rebuilds of the contact candidate list so far.
    pub fn contact_rebuilds(&self) -> u64 {
        self.contact_rebuilds
    }

    /// Kinetic energy, translational and rotational, J.
    pub fn kinetic_energy(&self) -> f64 {
        let b = &self.bodies;
        (0..b.len())
            .map(|i| {
                0.5 * b.mass[i] * self.velocity(i).norm_squared()
                    + 0.5 * b.inertia[i] * b.motion.w0[i].norm_squared()
            })
            .sum()
    }

    /// Frees what the steps work in and the next step can rebuild: the beams' kernels (64
    /// bytes a beam) and end loads (72 bytes a beam; a broken beam's are zero, as rebuilt),
    /// and the predictor's scratch (three vectors a grain). The state — the motion, the
    /// network, the contacts with their springs, the forces — stays, so a step after it
    /// gives the same bits as one without it. For the end of a run, so that its analysis does
    /// not sit beside them (at 10⁶ grains, ≈ 0.5 GB).
    pub fn release_working_memory(&mut self) {
        self.kernels = Kernels::default();
        self.loads = Vec::new();
        self.scratch = GearScratch::default();
        self.contact_history_scratch = Vec::new();
        self.released = true;
    }

    /// Rebuilds what [`Engine::release_working_memory`] freed, if it was (and, once, what
    /// [`Engine::new`] starts without).
    fn rebuild_working_memory(&mut self) {
        if !self.released {
            return;
        }
        let beams = self.net.len();
        self.loads = vec![EndLoads::default(); beams];
        self.kernels = Kernels::new((0..beams).map(|k| (self.net.section(k), self.net.frames(k))));
        self.released = false;
    }

    /// Elastic energy stored in the intact beams, J.
    pub fn elastic_energy(&self) -> f64 {
        let b = &self.bodies;
        let net = &self.net;
        (0..net.len())
            .filter(|&k| net.intact[k])
            .map(|k| {
                let (i, j) = (net.a[k] as usize, net.b[k] as usize);
                let d = deformation(
                    &net.section(k),
                    &net.frames(k),
                    b.motion.pos[i],
                    &b.motion.q[i],
                    b.motion.pos[j],
                    &b.motion.q[j],
                );
                stored_energy(&net.section(k), &d)
            })
            .sum()
    }
}
