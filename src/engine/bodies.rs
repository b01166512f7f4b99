//! The grains, struct of arrays, in two parts: what a grain is — its mass, moment of inertia
//! (`2/5 m R²`), radius and whether it moves as prescribed, fixed once the sample is bonded —
//! and its [`Motion`]: positions and orientations with the scaled derivatives of the Gear
//! predictor–corrector (model.md §5), what each step changes and a checkpoint keeps.

use nalgebra::{UnitQuaternion, Vector3};
use rayon::prelude::*;

type V3 = Vector3<f64>;

/// The grains' motion: positions and orientations with the Gear scheme's scaled derivatives
/// (model.md §5), one entry per grain in each array.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Motion {
    /// Positions `r`, m.
    pub pos: Vec<V3>,
    /// `Δt ṙ`.
    pub x1: Vec<V3>,
    /// `Δt²/2 r̈`.
    pub x2: Vec<V3>,
    /// `Δt³/6 r⃛`.
    pub x3: Vec<V3>,
    /// Orientations, body → world.
    pub q: Vec<UnitQuaternion<f64>>,
    /// Angular velocity `ω`, rad/s.
    pub w0: Vec<V3>,
    /// `Δt ω̇`.
    pub w1: Vec<V3>,
    /// `Δt²/2 ω̈`.
    pub w2: Vec<V3>,
    /// `Δt³/6 ω⃛`.
    pub w3: Vec<V3>,
}

/// One chunk of consecutive grains of a [`Motion`], every array cut to the same grains.
#[derive(Debug)]
pub(crate) struct MotionChunk<'a> {
    pub pos: &'a mut [V3],
    pub x1: &'a mut [V3],
    pub x2: &'a mut [V3],
    pub x3: &'a mut [V3],
    pub q: &'a mut [UnitQuaternion<f64>],
    pub w0: &'a mut [V3],
    pub w1: &'a mut [V3],
    pub w2: &'a mut [V3],
    pub w3: &'a mut [V3],
}

impl Motion {
    /// Grains at rest at `pos`, unrotated.
    pub fn at_rest(pos: &[V3]) -> Self {
        let n = pos.len();
        let zero = vec![Vector3::zeros(); n];
        Motion {
            pos: pos.to_vec(),
            x1: zero.clone(),
            x2: zero.clone(),
            x3: zero.clone(),
            q: vec![UnitQuaternion::identity(); n],
            w0: zero.clone(),
            w1: zero.clone(),
            w2: zero.clone(),
            w3: zero,
        }
    }

    /// Number of grains.
    pub fn len(&self) -> usize {
        self.pos.len()
    }

    /// Whether there are no grains.
    pub fn is_empty(&self) -> bool {
        self.pos.is_empty()
    }

    /// The length of each array, in the order of the fields (they must all be the grains').
    pub fn lengths(&self) -> [usize; 9] {
        [
            self.pos.len(),
            self.x1.len(),
            self.x2.len(),
            self.x3.len(),
            self.q.len(),
            self.w0.len(),
            self.w1.len(),
            self.w2.len(),
            self.w3.len(),
        ]
    }

    /// The motion in chunks of `size` grains, in parallel.
    pub(crate) fn par_chunks_mut(
        &mut self,
        size: usize,
    ) -> impl IndexedParallelIterator<Item = MotionChunk<'_>> {
        (
            self.pos.par_chunks_mut(size),
            self.x1.par_chunks_mut(size),
            self.x2.par_chunks_mut(size),
            self.x3.par_chunks_mut(size),
            self.q.par_chunks_mut(size),
            self.w0.par_chunks_mut(size),
            self.w1.par_chunks_mut(size),
            self.w2.par_chunks_mut(size),
            self.w3.par_chunks_mut(size),
        )
            .into_par_iter()
            .map(|(pos, x1, x2, x3, q, w0, w1, w2, w3)| MotionChunk {
                pos,
                x1,
                x2,
                x3,
                q,
                w0,
                w1,
                w2,
                w3,
            })
    }
}

/// The grains: what each is, and its motion.
#[derive(Debug, Clone, PartialEq)]
pub struct Bodies {
    /// Positions, orientations and their derivatives.
    pub motion: Motion,
    /// Masses, kg.
    pub mass: Vec<f64>,
    /// Moments of inertia `2/5 m R²`, kg·m².
    pub inertia: Vec<f64>,
    /// Radii, m.
    pub radius: Vec<f64>,
    /// Grains whose motion is prescribed (they keep their velocity; forces on them are
    /// recorded but not applied).
    pub fixed: Vec<bool>,
}

/// A grain's mass, kg: a sphere of radius `r` (m) and `density` (kg/m³). The one expression
/// of it, so that `crackle analyze`, which rebuilds the masses from `grains.csv`, gets the
/// engine's bits (the band's mass fractions in summary.json are compared bit for bit).
pub fn grain_mass(density: f64, r: f64) -> f64 {
    density * 4.0 / 3.0 * std::f64::consts::PI * r * r * r
}

impl Bodies {
    /// Grains at rest at `pos` with radii `radius` and density `density` (kg/m³).
    pub fn at_rest(pos: &[V3], radius: &[f64], density: f64) -> Self {
        let n = pos.len();
        let mass: Vec<f64> = radius.iter().map(|&r| grain_mass(density, r)).collect();
        let inertia = mass
            .iter()
            .zip(radius)
            .map(|(m, r)| 0.4 * m * r * r)
            .collect();
        Bodies {
            motion: Motion::at_rest(pos),
            mass,
            inertia,
            radius: radius.to_vec(),
            fixed: vec![false; n],
        }
    }

    /// Number of grains.
    pub fn len(&self) -> usize {
        self.mass.len()
    }

    /// Whether there are no grains.
    pub fn is_empty(&self) -> bool {
        self.mass.is_empty()
    }
}
