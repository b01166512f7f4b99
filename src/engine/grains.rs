//! The per-grain halves of the Gear step (model.md §5) over one chunk of grains, each a
//! plain loop compiled for AVX2 where the CPU has it (see [`super::wide`]). Every grain's
//! arithmetic is its own, so the chunking changes no bit.

use nalgebra::{Matrix3, UnitQuaternion, Vector3};

use super::bodies::MotionChunk;
use super::wide::wide_fn;
use crate::integrate::gear::{self, GEAR_C, GEAR_C_FIRST_ORDER};

type V3 = Vector3<f64>;

wide_fn! {
    /// The predictor of every grain of a chunk, in one pass over its state: positions and
    /// scaled derivatives by Pascal's triangle, the velocities `x1/Δt`; the angular-velocity
    /// derivatives by Pascal's triangle from `w_old` (the angular velocities at the start of
    /// the step) into `w0`; the orientation `q_old` turned by the rotation over the step from
    /// the Taylor series of ω at its start (the integral of the predictor's polynomial),
    /// `Δt (y0 + y1/2 + y2/3 + y3/4)`, kept in `forward` for the corrector, into `q`, and
    /// its rotation matrix into `rot`. `first` is the chunk's first grain; returns whether
    /// some grain is now farther than `√reach2` from where the contact list was built
    /// (`built_at`, all grains; empty: not asked).
    pub(super) fn predict(
        simd: Simd,
        first: usize,
        built_at: &[V3],
        reach2: f64,
        dt: f64,
        m: MotionChunk<'_>,
        vel: &mut [V3],
        q_old: &[UnitQuaternion<f64>],
        w_old: &[V3],
        forward: &mut [V3],
        rot: &mut [Matrix3<f64>],
    ) -> bool {
        // Every slice cut to the chunk's length, so that the loop carries no bounds checks.
        let n = m.pos.len();
        let (p, x1, x2, x3, vel) = (m.pos, &mut m.x1[..n], &mut m.x2[..n], &m.x3[..n], &mut vel[..n]);
        let (q, q_old, w0, w_old) = (&mut m.q[..n], &q_old[..n], &mut m.w0[..n], &w_old[..n]);
        let (w1, w2, w3) = (&mut m.w1[..n], &mut m.w2[..n], &m.w3[..n]);
        let (forward, rot) = (&mut forward[..n], &mut rot[..n]);
        let built_at = if built_at.is_empty() {
            built_at
        } else {
            &built_at[first..first + n]
        };
        let mut moved = false;
        for i in 0..n {
            gear::predict(&mut p[i], &mut x1[i], &mut x2[i], &x3[i]);
            vel[i] = x1[i] / dt;
            let f = (w_old[i] + w1[i] / 2.0 + w2[i] / 3.0 + w3[i] / 4.0) * dt;
            forward[i] = f;
            w0[i] = w_old[i];
            gear::predict(&mut w0[i], &mut w1[i], &mut w2[i], &w3[i]);
            q[i] = UnitQuaternion::from_scaled_axis(f) * q_old[i];
            rot[i] = q[i].to_rotation_matrix().into_inner();
        }
        // The contact list's staleness test, while the new positions are at hand.
        for (p, q) in p.iter().zip(built_at) {
            moved |= (p - q).norm_squared() > reach2;
        }
        moved
    }
}

/// Cundall's non-viscous local damping of a force `f` on a body moving with velocity `v`
/// (or a moment and an angular velocity): each component reduced by `α |f_k|` against the
/// sign of `v_k` (nothing where `v_k = 0`). It removes the fraction `α` of the work per cycle
/// of an oscillation, whatever its frequency, and leaves a body at rest or in steady motion
/// under balanced forces alone.
#[inline(always)]
pub(crate) fn damped(f: V3, v: &V3, alpha: f64) -> V3 {
    let mut out = f;
    for k in 0..3 {
        let s = if v[k] > 0.0 {
            1.0
        } else if v[k] < 0.0 {
            -1.0
        } else {
            0.0
        };
        out[k] -= alpha * f[k].abs() * s;
    }
    out
}

wide_fn! {
    /// Each grain's orientation as a rotation matrix.
    pub(super) fn rotation_matrices(simd: Simd, rot: &mut [Matrix3<f64>], q: &[UnitQuaternion<f64>]) {
        for (r, q) in rot.iter_mut().zip(q) {
            *r = q.to_rotation_matrix().into_inner();
        }
    }
}

wide_fn! {
    /// The corrector of every grain of a chunk, in one pass: translation for forces `f` on
    /// masses `m`, rotation for moments `tq` on moments of inertia `inertia` from the
    /// orientations `q_old` and angular velocities `w_old` at the start of the step and the
    /// predictor's `forward` rotations. A fixed grain keeps its prescribed velocity and
    /// angular velocity.
    pub(super) fn correct(
        simd: Simd,
        dt: f64,
        local_damping: f64,
        mo: MotionChunk<'_>,
        fixed: &[bool],
        m: &[f64],
        inertia: &[f64],
        f: &[V3],
        tq: &[V3],
        q_old: &[UnitQuaternion<f64>],
        w_old: &[V3],
        forward: &[V3],
    ) {
        // Every slice cut to the chunk's length, so that the loop carries no bounds checks.
        let n = mo.pos.len();
        let (p, x1, x2, x3) = (mo.pos, &mut mo.x1[..n], &mut mo.x2[..n], &mut mo.x3[..n]);
        let (fixed, f, m) = (&fixed[..n], &f[..n], &m[..n]);
        let (q, w0, w1, w2, w3) =
            (&mut mo.q[..n], &mut mo.w0[..n], &mut mo.w1[..n], &mut mo.w2[..n], &mut mo.w3[..n]);
        let (tq, inertia, q_old, w_old, forward) =
            (&tq[..n], &inertia[..n], &q_old[..n], &w_old[..n], &forward[..n]);
        for i in 0..n {
            if fixed[i] {
                // Prescribed motion: undo the prediction's change of velocity.
                x1[i] -= 2.0 * x2[i] + 3.0 * x3[i];
                x2[i] = Vector3::zeros();
                x3[i] = Vector3::zeros();
                w1[i] = Vector3::zeros();
                w2[i] = Vector3::zeros();
                w3[i] = Vector3::zeros();
                w0[i] = w_old[i];
                q[i] = UnitQuaternion::from_scaled_axis(w_old[i] * dt) * q_old[i];
                continue;
            }
            // Cundall's local damping against the predicted velocities (signs only).
            let (force, torque) = if local_damping > 0.0 {
                (
                    damped(f[i], &x1[i], local_damping),
                    damped(tq[i], &w0[i], local_damping),
                )
            } else {
                (f[i], tq[i])
            };
            let delta = force / m[i] * (0.5 * dt * dt) - x2[i];
            gear::correct([&mut p[i], &mut x1[i], &mut x2[i], &mut x3[i]], &GEAR_C, delta);
            let delta = torque / inertia[i] * dt - w1[i];
            gear::correct(
                [&mut w0[i], &mut w1[i], &mut w2[i], &mut w3[i]],
                &GEAR_C_FIRST_ORDER,
                delta,
            );
            // The mean of the forward series from the start and the backward series from the
            // corrected end of the step: fourth order in Δt.
            let backward = (w0[i] - w1[i] / 2.0 + w2[i] / 3.0 - w3[i] / 4.0) * dt;
            q[i] = UnitQuaternion::from_scaled_axis((forward[i] + backward) * 0.5) * q_old[i];
        }
    }
}
