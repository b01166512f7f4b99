//! Gear predictor–corrector (see the module above): the predictor and the corrector on the
//! four scaled values of one quantity, which the engine applies to every grain's translation
//! and rotation and [`GearState`] to one body's translation in the sedimentation.

use nalgebra::Vector3;

/// The predictor, Pascal's triangle on the scaled values `x0, x1, x2, x3` of one quantity
/// (`x3` stays): `x0 += x1 + x2 + x3`, `x1 += 2x2 + 3x3`, `x2 += 3x3`.
#[inline(always)]
pub fn predict(
    x0: &mut Vector3<f64>,
    x1: &mut Vector3<f64>,
    x2: &mut Vector3<f64>,
    x3: &Vector3<f64>,
) {
    *x0 += *x1 + *x2 + *x3;
    *x1 += 2.0 * *x2 + 3.0 * *x3;
    *x2 += 3.0 * *x3;
}

/// A new time step `f Δt`: the scaled derivatives `x1, x2, x3` (`Δt^k/k! d^k x/dt^k`) are
/// multiplied by `f, f², f³`.
#[inline(always)]
pub fn rescale(x: [&mut Vector3<f64>; 3], f: f64) {
    let [x1, x2, x3] = x;
    *x1 *= f;
    *x2 *= f * f;
    *x3 *= f * f * f;
}

/// The corrector: `x_k += c_k δ` with the weights `c` ([`GEAR_C`] or [`GEAR_C_FIRST_ORDER`])
/// and `δ` the misfit of the predicted derivative (`Δt²/2 a − x2`, or `Δt ω̇ − y1`).
#[inline(always)]
pub fn correct(x: [&mut Vector3<f64>; 4], c: &[f64; 4], delta: Vector3<f64>) {
    let [x0, x1, x2, x3] = x;
    *x0 += c[0] * delta;
    *x1 += c[1] * delta;
    *x2 += c[2] * delta;
    *x3 += c[3] * delta;
}

/// Corrector weights of the four-value Gear scheme for second-order equations.
pub const GEAR_C: [f64; 4] = [1.0 / 6.0, 5.0 / 6.0, 1.0, 1.0 / 3.0];

/// Corrector weights of the four-value Gear scheme for a first-order equation
/// (`ω̇ = M/I`, values `y0 = ω, y1 = Δt ω̇, …`), applied to `Δt ω̇_new − y1`.
pub const GEAR_C_FIRST_ORDER: [f64; 4] = [3.0 / 8.0, 1.0, 3.0 / 4.0, 1.0 / 6.0];

/// Scaled derivatives of a position.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GearState {
    /// Position `r`.
    pub x0: Vector3<f64>,
    /// `Δt ṙ`.
    pub x1: Vector3<f64>,
    /// `Δt²/2 r̈`.
    pub x2: Vector3<f64>,
    /// `Δt³/6 r⃛`.
    pub x3: Vector3<f64>,
}

impl GearState {
    /// A body at `r` moving with velocity `v` and acceleration `a`, for time step `dt`.
    pub fn new(r: Vector3<f64>, v: Vector3<f64>, a: Vector3<f64>, dt: f64) -> Self {
        GearState {
            x0: r,
            x1: v * dt,
            x2: a * (0.5 * dt * dt),
            x3: Vector3::zeros(),
        }
    }

    /// The predictor: a Taylor step of the scaled derivatives.
    #[inline]
    pub fn predict(&mut self) {
        predict(&mut self.x0, &mut self.x1, &mut self.x2, &self.x3);
    }

    /// The corrector, from the acceleration evaluated at the predicted state.
    #[inline]
    pub fn correct(&mut self, a_new: Vector3<f64>, dt: f64) {
        let delta = a_new * (0.5 * dt * dt) - self.x2;
        correct(
            [&mut self.x0, &mut self.x1, &mut self.x2, &mut self.x3],
            &GEAR_C,
            delta,
        );
    }

    /// Changes the time step by the factor `f` (`Δt → f Δt`): the scaled derivatives scale
    /// as `f^k`.
    pub fn rescale(&mut self, f: f64) {
        rescale([&mut self.x1, &mut self.x2, &mut self.x3], f);
    }

    /// Velocity `ṙ`.
    #[inline]
    pub fn velocity(&self, dt: f64) -> Vector3<f64> {
        self.x1 / dt
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Harmonic oscillator `ẍ = -ω² x`, `x(0) = 1`: after one period the Gear scheme with
    /// 200 steps per period returns to `x = 1` within 1e-6 and keeps the energy within 1e-6.
    #[test]
    fn harmonic_oscillator_period() {
        let omega = 2.0;
        let period = 2.0 * std::f64::consts::PI / omega;
        let n = 200;
        let dt = period / n as f64;
        let r0 = Vector3::new(1.0, 0.0, 0.0);
        let mut s = GearState::new(r0, Vector3::zeros(), -omega * omega * r0, dt);
        for _ in 0..n {
            s.predict();
            let a = -omega * omega * s.x0;
            s.correct(a, dt);
        }
        assert!((s.x0.x - 1.0).abs() < 1e-6, "x(T) = {}", s.x0.x);
        let v = s.velocity(dt).x;
        let e = 0.5 * v * v + 0.5 * omega * omega * s.x0.x * s.x0.x;
        assert!((e - 0.5 * omega * omega).abs() < 1e-6 * e);
    }

    /// Constant acceleration is integrated exactly: `x = a t²/2`.
    #[test]
    fn free_fall_is_exact() {
        let dt = 0.01;
        let g = Vector3::new(0.0, 0.0, -9.81);
        let mut s = GearState::new(Vector3::zeros(), Vector3::zeros(), g, dt);
        for _ in 0..100 {
            s.predict();
            s.correct(g, dt);
        }
        assert!((s.x0.z - 0.5 * -9.81).abs() < 1e-12);
        assert!((s.velocity(dt).z + 9.81).abs() < 1e-12);
    }
}
