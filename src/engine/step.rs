//! One time step in the documented order (module docs of [`crate::engine`]): `step()` is the
//! stage order itself, each stage a method; velocity Verlet beside it.

use nalgebra::{Matrix3, UnitQuaternion, Vector3};
use rayon::prelude::*;

use super::loads::{EndLoads, beam_loads, contact_loads, gather_chunk};
use super::{BeamBreak, Engine, GRAIN_CHUNK, Integrator, grains};
use crate::bonds::beam::{deformation, stored_energy};
use crate::contacts::ContactList;

/// Per-grain buffers of a Gear step (orientation and angular velocity before the step, the
/// forward rotation, the predicted velocities), kept so that a step allocates nothing.
#[derive(Debug, Clone, Default)]
pub(super) struct GearScratch {
    old_q: Vec<UnitQuaternion<f64>>,
    old_w: Vec<Vector3<f64>>,
    forward: Vec<Vector3<f64>>,
    velocity: Vec<Vector3<f64>>,
}

/// What [`Engine::evaluate`] may skip because its caller did it.
#[derive(Debug, Clone, Copy)]
struct Evaluation {
    /// `rot` holds the rotation matrices of the orientations evaluated at.
    rot_ready: bool,
    /// Gather the loads into `force` and `moment` (else the caller does).
    gather: bool,
    /// Whether the contact list is stale, if the caller knows.
    stale: Option<bool>,
}

impl Default for Evaluation {
    fn default() -> Self {
        Evaluation {
            rot_ready: false,
            gather: true,
            stale: None,
        }
    }
}

impl Engine {
    /// One velocity-Verlet step: half kick, drift (orientations turned by the half-step
    /// angular velocity), forces, half kick. Fixed grains keep their velocity.
    fn step_verlet(&mut self) -> Vec<BeamBreak> {
        let dt = self.dt;
        let b = &mut self.bodies;
        let n = b.len();
        let mut v: Vec<Vector3<f64>> = (0..n).map(|i| b.motion.x1[i] / dt).collect();
        let mut w = b.motion.w0.clone();
        for i in 0..n {
            if !b.fixed[i] {
                v[i] += self.force[i] / b.mass[i] * (0.5 * dt);
                w[i] += self.moment[i] / b.inertia[i] * (0.5 * dt);
            }
            b.motion.pos[i] += v[i] * dt;
            b.motion.q[i] = UnitQuaternion::from_scaled_axis(w[i] * dt) * b.motion.q[i];
        }
        let breaks = self.evaluate(&v, &w, Evaluation::default());
        let alpha = self.params.local_damping;
        let b = &mut self.bodies;
        for i in 0..n {
            if !b.fixed[i] {
                let (f, m) = if alpha > 0.0 {
                    (
                        grains::damped(self.force[i], &v[i], alpha),
                        grains::damped(self.moment[i], &w[i], alpha),
                    )
                } else {
                    (self.force[i], self.moment[i])
                };
                v[i] += f / b.mass[i] * (0.5 * dt);
                w[i] += m / b.inertia[i] * (0.5 * dt);
            }
            b.motion.x1[i] = v[i] * dt;
            b.motion.w0[i] = w[i];
        }
        self.step += 1;
        breaks
    }

    /// Steps 2–4 of a step at the current positions and orientations, with velocities
    /// `velocity` and angular velocities `spin`: beam loads, breaking, contacts, and the
    /// fixed-order gather into `force` and `moment`. Returns the beams that broke.
    fn evaluate(
        &mut self,
        velocity: &[Vector3<f64>],
        spin: &[Vector3<f64>],
        plan: Evaluation,
    ) -> Vec<BeamBreak> {
        // Beam loads, one entry per beam.
        let b = &self.bodies;
        let over = beam_loads(
            &self.net,
            &self.params,
            &self.dashpot,
            &self.threshold_factors,
            &self.kernels,
            &b.motion.pos,
            &b.motion.q,
            velocity,
            spin,
            &mut self.rot,
            plan.rot_ready,
            &mut self.loads,
        );

        // Breaking: the beam is gone from this step on.
        let mut breaks = Vec::new();
        let mut unbonded = Vec::new();
        for (k, dominant) in over {
            let b = &self.bodies;
            let (i, j) = (self.net.a[k] as usize, self.net.b[k] as usize);
            let s = &self.net.section(k);
            let d = deformation(
                s,
                &self.net.frames(k),
                b.motion.pos[i],
                &b.motion.q[i],
                b.motion.pos[j],
                &b.motion.q[j],
            );
            let mid = (b.motion.pos[i] + b.motion.pos[j]) * 0.5;
            breaks.push(BeamBreak {
                step: self.step + 1,
                beam: k as u32,
                midpoint: [mid.x, mid.y, mid.z],
                dominant,
                energy_j: stored_energy(s, &d),
            });
            self.net.intact[k] = false;
            self.loads[k] = EndLoads::default();
            // The pair becomes a contact candidate from this step on.
            let pair = (self.net.a[k], self.net.b[k]);
            unbonded.push(pair);
        }
        if !unbonded.is_empty() {
            self.contact_list.insert_pairs(&unbonded);
            self.touch_stale = true;
        }
        if self.params.contacts.is_some() {
            // Contacts see the same positions as the beams (breaking moves nothing).
            let positions = std::mem::take(&mut self.bodies.motion.pos);
            self.update_contacts(&positions, velocity, spin, true, plan.stale);
            self.bodies.motion.pos = positions;
        }

        // Gather per grain in a fixed order (unless the caller does it with its corrector).
        if plan.gather {
            let (mut force, mut moment) = (
                std::mem::take(&mut self.force),
                std::mem::take(&mut self.moment),
            );
            let n = self.bodies.len();
            force.resize(n, Vector3::zeros());
            moment.resize(n, Vector3::zeros());
            self.gather_into(&mut force, &mut moment);
            self.force = force;
            self.moment = moment;
        }
        breaks
    }

    /// Advances one time step; returns the beams that broke in it, in beam order.
    pub fn step(&mut self) -> Vec<BeamBreak> {
        self.rebuild_working_memory();
        if !self.started {
            self.start();
        }
        self.refresh_dashpots();
        if self.params.integrator == Integrator::Verlet {
            return self.step_verlet();
        }
        let mut scratch = std::mem::take(&mut self.scratch);
        // 1. Predict.
        let stale = self.predict_stage(&mut scratch);
        // 2.–3. Loads and breaking at the predicted state.
        let breaks = self.load_stage(&scratch, stale);
        // 4.–5. Gather and correct.
        self.correct_stage(&scratch);
        self.scratch = scratch;
        self.step += 1;
        breaks
    }

    /// Stage 1: the predictor for every grain, in parallel chunks (each grain's arithmetic
    /// is the same whatever the thread). The state at the start of the step moves to the
    /// scratch buffers (the corrector needs it); the predicted orientations' rotation
    /// matrices are left in `rot`. Returns whether a grain has moved far enough to stale the
    /// contact list, when there is one to test.
    fn predict_stage(&mut self, scratch: &mut GearScratch) -> Option<bool> {
        let dt = self.dt;
        let simd = self.params.simd;
        let n = self.bodies.len();
        // The state at the start of the step moves to the scratch buffers (the corrector
        // needs it); the predictor writes the new orientations and angular velocities.
        let b = &mut self.bodies;
        scratch.old_q.resize(n, UnitQuaternion::identity());
        scratch.old_w.resize(n, Vector3::zeros());
        std::mem::swap(&mut b.motion.q, &mut scratch.old_q);
        std::mem::swap(&mut b.motion.w0, &mut scratch.old_w);
        scratch.forward.resize(n, Vector3::zeros());
        scratch.velocity.resize(n, Vector3::zeros());
        self.rot.resize(n, Matrix3::identity());
        let c = GRAIN_CHUNK;
        let (old_q, old_w) = (&scratch.old_q, &scratch.old_w);
        // The contact list's staleness is tested in the same pass.
        let cl = &self.contact_list;
        let skin = self.params.contacts.map(|cp| cp.skin);
        let built_at: &[Vector3<f64>] = match skin {
            Some(_) if cl.built_at.len() == n => &cl.built_at,
            _ => &[],
        };
        let reach2 = skin.map_or(0.0, ContactList::reach2);
        let moved = (
            b.motion.par_chunks_mut(c),
            scratch.velocity.par_chunks_mut(c),
            old_q.par_chunks(c),
            old_w.par_chunks(c),
            scratch.forward.par_chunks_mut(c),
            self.rot.par_chunks_mut(c),
        )
            .into_par_iter()
            .enumerate()
            .map(|(chunk, (m, vel, q_old, w_old, fwd, rot))| {
                let first = chunk * c;
                grains::predict(
                    simd, first, built_at, reach2, dt, m, vel, q_old, w_old, fwd, rot,
                )
            })
            .reduce(|| false, |a, b| a || b);
        (!built_at.is_empty()).then_some(moved)
    }

    /// Stages 2–3: the beams' and contacts' loads and the breaking, at the predicted state.
    fn load_stage(&mut self, scratch: &GearScratch, stale: Option<bool>) -> Vec<BeamBreak> {
        let spin = std::mem::take(&mut self.bodies.motion.w0);
        let plan = Evaluation {
            rot_ready: true,
            gather: false,
            stale,
        };
        let breaks = self.evaluate(&scratch.velocity, &spin, plan);
        self.bodies.motion.w0 = spin;
        breaks
    }

    /// Stages 4–5: each grain's loads gathered and the corrector applied, chunk by chunk in
    /// one parallel pass.
    fn correct_stage(&mut self, scratch: &GearScratch) {
        let dt = self.dt;
        let simd = self.params.simd;
        let n = self.bodies.len();
        let c = GRAIN_CHUNK;
        self.force.resize(n, Vector3::zeros());
        self.moment.resize(n, Vector3::zeros());
        let contacts = contact_loads(
            &self.params,
            &self.contact_list,
            &self.contact_force,
            &self.contact_moment,
        );
        let (loads, offsets, incidence) = (&self.loads, &self.offsets, &self.incidence);
        let local_damping = self.params.local_damping;
        let b = &mut self.bodies;
        let (force, moment) = (&mut self.force, &mut self.moment);
        let (old_q, old_w, forward) = (&scratch.old_q, &scratch.old_w, &scratch.forward);
        (
            b.motion.par_chunks_mut(c),
            (
                b.fixed.par_chunks(c),
                b.mass.par_chunks(c),
                b.inertia.par_chunks(c),
            ),
            (force.par_chunks_mut(c), moment.par_chunks_mut(c)),
            (
                old_q.par_chunks(c),
                old_w.par_chunks(c),
                forward.par_chunks(c),
            ),
        )
            .into_par_iter()
            .enumerate()
            .for_each(
                |(chunk, (m, (fixed, mass, inertia), (f, tq), (q_old, w_old, fwd)))| {
                    let first = chunk * c;
                    gather_chunk(simd, first, f, tq, loads, offsets, incidence, contacts);
                    grains::correct(
                        simd,
                        dt,
                        local_damping,
                        m,
                        fixed,
                        mass,
                        inertia,
                        f,
                        tq,
                        q_old,
                        w_old,
                        fwd,
                    )
                },
            );
    }
}
