//! The grains' state, struct of arrays: positions and orientations with the scaled
//! derivatives of the Gear predictor–corrector (model.md §5), masses, moments of inertia
//! (`2/5 m R²`), radii and which grains move as prescribed.

use nalgebra::{UnitQuaternion, Vector3};

/// State of the grains, struct of arrays, with the Gear derivatives.
#[derive(Debug, Clone, PartialEq)]
pub struct Bodies {
    /// Positions `r`, m.
    pub pos: Vec<Vector3<f64>>,
    /// `Δt ṙ`.
    pub x1: Vec<Vector3<f64>>,
    /// `Δt²/2 r̈`.
    pub x2: Vec<Vector3<f64>>,
    /// `Δt³/6 r⃛`.
    pub x3: Vec<Vector3<f64>>,
    /// Orientations, body → world.
    pub q: Vec<UnitQuaternion<f64>>,
    /// Angular velocity `ω`, rad/s.
    pub w0: Vec<Vector3<f64>>,
    /// `Δt ω̇`.
    pub w1: Vec<Vector3<f64>>,
    /// `Δt²/2 ω̈`.
    pub w2: Vec<Vector3<f64>>,
    /// `Δt³/6 ω⃛`.
    pub w3: Vec<Vector3<f64>>,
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

impl Bodies {
    /// Grains at rest at `pos` with radii `radius` and density `density` (kg/m³).
    pub fn at_rest(pos: &[Vector3<f64>], radius: &[f64], density: f64) -> Self {
        let n = pos.len();
        let zero = vec![Vector3::zeros(); n];
        let mass: Vec<f64> = radius
            .iter()
            .map(|r| density * 4.0 / 3.0 * std::f64::consts::PI * r * r * r)
            .collect();
        let inertia = mass
            .iter()
            .zip(radius)
            .map(|(m, r)| 0.4 * m * r * r)
            .collect();
        Bodies {
            pos: pos.to_vec(),
            x1: zero.clone(),
            x2: zero.clone(),
            x3: zero.clone(),
            q: vec![UnitQuaternion::identity(); n],
            w0: zero.clone(),
            w1: zero.clone(),
            w2: zero.clone(),
            w3: zero,
            mass,
            inertia,
            radius: radius.to_vec(),
            fixed: vec![false; n],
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
}
