//! The 3D Euler–Bernoulli (optionally Timoshenko) beam element that cements two grains
//! (paper §II.B, Eqs. 5–8; model.md §2–§3), co-rotational.
//!
//! Each beam end carries a frame fixed in its grain's body, aligned with the beam at bonding.
//! From the current chord `r_b − r_a` (length `L`, direction `x̂`) and the two grains'
//! orientations the element reads off
//! - the axial elongation `Δl = L − l0`;
//! - the bending rotation of each end relative to the chord, `θ_a = x̂ × a_x`,
//!   `θ_b = x̂ × b_x` (`a_x`, `b_x` the ends' beam axes; both vectors ⊥ `x̂`, two bending
//!   components each);
//! - the relative twist `φ = x̂ · ½ Σ_k a_k × b_k` of the two end frames about the chord.
//!
//! The section is circular, so both bending planes have the same `I` and the element can be
//! written without choosing transverse axes: with `EI/l0`, the moments on the grains are
//! `m_a = −(EI/l0)(4θ_a + 2θ_b) + (GJ/l0) φ x̂`, `m_b = −(EI/l0)(2θ_a + 4θ_b) − (GJ/l0) φ x̂`,
//! the shear forces `f_b = x̂ × (m_a + m_b)^{bend} / L = −f_a` (which makes the element's
//! torque balance exact, so angular momentum is conserved), and the axial force
//! `f_b = −k Δl x̂ = −f_a`, `k = E_b S / l0`. These are the standard 12-DOF stiffness terms
//! (`EA/L`; `12EI/L³, 6EI/L², 4EI/L, 2EI/L`; `GJ/L`) evaluated in the co-rotating frame, where
//! the transverse end displacements vanish by construction; [`stiffness_matrix`] gives the
//! same element linearised at the bonding configuration, for the implicit check.
//!
//! **Shear flexibility** (`bonds.shear_flexibility`, `Φ`; 1 in a run by default, 0 for a
//! network built from edges, [`crate::bonds::network::BeamNetwork::from_edges`]). The paper's own beam
//! (its Eq. 6) gives the shear force `Q = 3 E_b I (Θ_i + Θ_j)/l²`, half the `6EI/l²` of the
//! Euler–Bernoulli element above. The consistent element with that shear force is the
//! Timoshenko beam with `Φ = 12 EI/(κ G S l²) = 1`, whose bending block in the co-rotated
//! frame is `(EI/l0)/(1+Φ) [[4+Φ, 2−Φ], [2−Φ, 4+Φ]]` (shear `6EI/((1+Φ)L²)`, transverse
//! stiffness `12EI/((1+Φ)L³)`); a beam as thick as crackle's (radius `R/√2` over a length `2R`
//! for touching equal grains, `ν_b = 0.2`, `κ = 0.886`) has `Φ ≈ 1.02`. With `Φ = 0` every
//! coefficient below is exactly the Euler–Bernoulli one (same bits): `m_a = −(EI/l0)(c₁θ_a +
//! c₂θ_b)`, `c₁ = (4+Φ)/(1+Φ)`, `c₂ = (2−Φ)/(1+Φ)`.
//!
//! **Single-curvature stiffness** (`bonds.uniform_bending`, `ρ`; 0 in a run by default, 1 for
//! a network built from edges). The bending
//! block has two modes: ends turned alike (`θ_a = θ_b`, double curvature, the mode that
//! carries the shear force, stiffness `c₁ + c₂ = 6/(1+Φ)`) and ends turned against each other
//! (`θ_a = −θ_b`, single curvature, a pure moment, `c₁ − c₂ = 2` for both elements above).
//! The paper's Eqs. 6–7 give the shear force and both moments of a beam as functions of
//! `Θ_i + Θ_j` alone: read literally its beam has no stiffness in single curvature. `ρ`
//! scales that mode: `c₁ = 3/(1+Φ) + ρ`, `c₂ = 3/(1+Φ) − ρ`; `ρ = 1` is the element above (the
//! same bits), `ρ = 0` with `Φ = 1` the energy-consistent reading of the paper's Eqs. 6–7
//! (`m_a = m_b = −(3EI/2l0)(θ_a + θ_b)`, `Q = 3EI(θ_a + θ_b)/l0²`). The shear force does not
//! depend on `ρ`.
//!
//! The stored energy `½ uᵀ K u` of the co-rotated deformation is
//! `½ k Δl² + (EI/l0)(½c₁|θ_a|² + c₂ θ_a·θ_b + ½c₁|θ_b|²) + ½ (GJ/l0) φ²`
//! (`2|θ_a|² + 2 θ_a·θ_b + 2|θ_b|²` for `Φ = 0`).
//!
//! Breaking (paper Eq. 8): `(ε/ε_th)² + max(|θ_a|, |θ_b|)/Θ_th > 1`, `ε = Δl/l0`, applied by
//! the [`BreakingScope`] of the run: to elongated beams only, with the stretch term in tension
//! only and the bending term for every beam, or with both terms for every beam. The paper's
//! "generalized bending angle" of an end is read by the [`BendingAngle`] of the run: the
//! bending rotation `|θ|` alone, or the end's whole rotation relative to the beam's mid-frame,
//! `√(|θ|² + (φ/2)²)`, half the relative twist counted at each end.

use nalgebra::{Matrix3, SMatrix, UnitQuaternion, Vector3};
use serde::{Deserialize, Serialize};

/// The shear modulus `G_b = E_b / (2(1+ν_b))` of a beam of Young's modulus `youngs` (Pa) and
/// Poisson ratio `poisson`, Pa.
pub fn shear_modulus(youngs: f64, poisson: f64) -> f64 {
    youngs / (2.0 * (1.0 + poisson))
}

/// Cross-section and stiffness of one beam (model.md §2).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BeamSection {
    /// Length at bonding, m.
    pub l0: f64,
    /// Cross-section `S`, `1/S = 1/(πR_a²) + 1/(πR_b²)`, m².
    pub area: f64,
    /// Second moment of area `I = S²/(4π)`, m⁴.
    pub inertia: f64,
    /// Polar moment `J = 2I`, m⁴.
    pub polar: f64,
    /// Young's modulus `E_b`, Pa.
    pub youngs: f64,
    /// Shear modulus `G_b = E_b / (2(1+ν_b))`, Pa.
    pub shear: f64,
    /// Shear-flexibility parameter `Φ` of the Timoshenko element, dimensionless; 0 is the
    /// Euler–Bernoulli element (module docs).
    pub shear_flexibility: f64,
    /// Stiffness `ρ` of the single-curvature mode relative to the Euler–Bernoulli element's,
    /// dimensionless; 1 is that element (module docs).
    pub uniform_bending: f64,
}

impl BeamSection {
    /// The section of a beam between grains of radii `r_a`, `r_b` whose centres are `l0`
    /// apart, of a material with Young's modulus `youngs` and Poisson ratio `poisson`.
    pub fn new(r_a: f64, r_b: f64, l0: f64, youngs: f64, poisson: f64) -> Self {
        let pi = std::f64::consts::PI;
        let area = 1.0 / (1.0 / (pi * r_a * r_a) + 1.0 / (pi * r_b * r_b));
        Self::of_area(l0, area, youngs, shear_modulus(youngs, poisson), 0.0)
    }

    /// The section of length `l0` and area `area` of a material with Young's modulus `youngs`,
    /// shear modulus `shear` (Pa) and shear flexibility `phi`: the moments follow from the
    /// circular area.
    pub fn of_area(l0: f64, area: f64, youngs: f64, shear: f64, phi: f64) -> Self {
        let inertia = area * area / (4.0 * std::f64::consts::PI);
        BeamSection {
            l0,
            area,
            inertia,
            polar: 2.0 * inertia,
            youngs,
            shear,
            shear_flexibility: phi,
            uniform_bending: 1.0,
        }
    }

    /// This section with the shear-flexibility parameter `Φ` (module docs).
    pub fn with_shear_flexibility(self, phi: f64) -> Self {
        BeamSection {
            shear_flexibility: phi,
            ..self
        }
    }

    /// This section with the single-curvature stiffness `ρ` (module docs).
    pub fn with_uniform_bending(self, rho: f64) -> Self {
        BeamSection {
            uniform_bending: rho,
            ..self
        }
    }

    /// The bending block's coefficients `(c₁, c₂) = ((4+Φ)/(1+Φ), (2−Φ)/(1+Φ))` of `EI/l0`
    /// (exactly `(4, 2)` for the Euler–Bernoulli element), or with `ρ ≠ 1` `(3/(1+Φ) + ρ,
    /// 3/(1+Φ) − ρ)`.
    pub fn bending_coefficients(&self) -> BendCoefficients {
        BendCoefficients::new(self.shear_flexibility, self.uniform_bending)
    }

    /// Axial stiffness `k = E_b S / l0`, N/m.
    pub fn axial_stiffness(&self) -> f64 {
        self.youngs * self.area / self.l0
    }

    /// Bending stiffness `E_b I / l0`, N·m.
    pub fn bending_stiffness(&self) -> f64 {
        self.youngs * self.inertia / self.l0
    }

    /// Torsional stiffness `G_b J / l0`, N·m.
    pub fn torsion_stiffness(&self) -> f64 {
        self.shear * self.polar / self.l0
    }
}

/// The coefficients `(c₁, c₂)` of `EI/l0` in the co-rotated bending moments,
/// `m_a = −(EI/l0)(c₁θ_a + c₂θ_b)`, `m_b = −(EI/l0)(c₂θ_a + c₁θ_b)` (module docs).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BendCoefficients {
    /// `c₁ = (4+Φ)/(1+Φ)`, on the end's own rotation.
    pub near: f64,
    /// `c₂ = (2−Φ)/(1+Φ)`, on the other end's.
    pub far: f64,
}

impl BendCoefficients {
    /// The coefficients for the shear-flexibility parameter `phi` (`Φ ≥ 0`).
    pub fn for_flexibility(phi: f64) -> Self {
        BendCoefficients {
            near: (4.0 + phi) / (1.0 + phi),
            far: (2.0 - phi) / (1.0 + phi),
        }
    }

    /// The coefficients for `Φ = phi` and the single-curvature stiffness `ρ = rho` (module
    /// docs): `ρ = 1` gives [`BendCoefficients::for_flexibility`]'s bits.
    pub fn new(phi: f64, rho: f64) -> Self {
        if rho == 1.0 {
            return Self::for_flexibility(phi);
        }
        let double = 3.0 / (1.0 + phi);
        BendCoefficients {
            near: double + rho,
            far: double - rho,
        }
    }
}

/// The beam's axes in the two grains' body frames, fixed at bonding.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BeamFrames {
    /// The beam frame (columns: axis along the beam from a to b, two transverse axes) in the
    /// body frame of grain a.
    pub body_a: Matrix3<f64>,
    /// The same frame in the body frame of grain b.
    pub body_b: Matrix3<f64>,
}

impl BeamFrames {
    /// Frames for a beam bonded with grains at `r_a`, `r_b` with orientations `q_a`, `q_b`
    /// (body → world).
    pub fn at_bonding(
        r_a: Vector3<f64>,
        r_b: Vector3<f64>,
        q_a: &UnitQuaternion<f64>,
        q_b: &UnitQuaternion<f64>,
    ) -> Self {
        Self::from_axis(&(r_b - r_a).normalize(), q_a, q_b)
    }

    /// Frames for a beam bonded along the unit vector `axis` (from a to b, world frame) with
    /// grains of orientations `q_a`, `q_b`: the same bits as [`BeamFrames::at_bonding`] of the
    /// positions whose normalized difference `axis` is.
    pub fn from_axis(
        axis: &Vector3<f64>,
        q_a: &UnitQuaternion<f64>,
        q_b: &UnitQuaternion<f64>,
    ) -> Self {
        let world = beam_basis(axis);
        BeamFrames {
            body_a: q_a.to_rotation_matrix().matrix().transpose() * world,
            body_b: q_b.to_rotation_matrix().matrix().transpose() * world,
        }
    }
}

/// An orthonormal frame with its first axis along `axis` (unit). Any transverse pair will do
/// (the section is circular); it is built from the world axis least aligned with the beam, so
/// it is well conditioned.
fn beam_basis(axis: &Vector3<f64>) -> Matrix3<f64> {
    let helper = if axis.x.abs() < 0.9 {
        Vector3::x()
    } else {
        Vector3::y()
    };
    let y = axis.cross(&helper).normalize();
    let z = axis.cross(&y);
    Matrix3::from_columns(&[*axis, y, z])
}

/// The co-rotated deformation of a beam.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Deformation {
    /// Current chord direction from a to b.
    pub axis: Vector3<f64>,
    /// Current chord length, m.
    pub length: f64,
    /// Elongation `Δl = L − l0`, m.
    pub elongation: f64,
    /// Bending rotation of end a relative to the chord (⊥ axis), rad.
    pub theta_a: Vector3<f64>,
    /// Bending rotation of end b relative to the chord (⊥ axis), rad.
    pub theta_b: Vector3<f64>,
    /// Twist of end b relative to end a about the chord, rad.
    pub twist: f64,
}

/// Forces and moments the beam exerts on its two grains, in the world frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BeamLoad {
    /// Force on grain a, N.
    pub force_a: Vector3<f64>,
    /// Moment on grain a, N·m.
    pub moment_a: Vector3<f64>,
    /// Force on grain b, N.
    pub force_b: Vector3<f64>,
    /// Moment on grain b, N·m.
    pub moment_b: Vector3<f64>,
}

/// Which term of the breaking criterion is the larger.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Dominant {
    /// `(ε/ε_th)²`.
    Stretching,
    /// `max|Θ|/Θ_th`.
    Bending,
}

/// Which terms of the breaking criterion (paper Eq. 8) apply to a beam, by the sign of its
/// axial strain. The paper says the criterion "is evaluated in each iteration step for
/// elongated beams", and also that its bending term "mainly captures the shearing of the
/// particle contacts"; the readings differ for a compressed beam (docs/model-choices.md).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum BreakingScope {
    /// Only elongated beams (`ε > 0`) can break, by both terms: a compressed beam never
    /// breaks, however much it is bent or sheared (the paper's sentence read literally).
    Elongated,
    /// The stretch term counts only in tension, `(max(ε, 0)/ε_th)²`, the bending term for
    /// every beam: compressed contacts fail in shear (the group's earlier model, Carmona et
    /// al. 2008, has no restriction on the bending term).
    BendingAlways,
    /// Both terms for every beam, `(ε/ε_th)²` in compression too: a beam crushed by `ε_th`
    /// breaks (the criterion as written, with no sign restriction).
    AnyStrain,
    /// Both terms for every beam, the stretch term signed, `sign(ε)(ε/ε_th)²`: compression
    /// strengthens a beam against bending, as friction strengthens a cemented contact in shear
    /// (the Mohr–Coulomb bonds of PFC and Yade); a beam compressed by `ε_th` breaks at
    /// `2 Θ_th`.
    Signed,
}

impl BreakingScope {
    /// The name as written in a config file.
    pub fn name(self) -> &'static str {
        match self {
            BreakingScope::Elongated => "elongated",
            BreakingScope::BendingAlways => "bending_always",
            BreakingScope::AnyStrain => "any_strain",
            BreakingScope::Signed => "signed",
        }
    }
}

/// What the "generalized bending angle" `Θ` of a beam end is in the breaking criterion
/// (paper Eq. 8). The paper names it without defining it; its beam (Eqs. 5–7) has bending
/// and torsion, and the rotation of an end relative to the beam includes both.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum BendingAngle {
    /// The end's bending rotation relative to the chord, `|θ|` (model.md §3).
    #[default]
    Bending,
    /// The end's whole rotation relative to the beam's mid-frame, `√(|θ|² + (φ/2)²)`, `φ`
    /// the relative twist of the two ends: a twisted contact fails as a bent one does.
    WithTwist,
}

impl BendingAngle {
    /// The name as written in a config file.
    pub fn name(self) -> &'static str {
        match self {
            BendingAngle::Bending => "bending",
            BendingAngle::WithTwist => "with_twist",
        }
    }

    /// The squared angle of an end whose bending rotation has squared norm `theta_sq`, on a
    /// beam twisted by `twist` (the twist's share is the same at both ends, so it may be
    /// added after the larger end is chosen).
    #[inline(always)]
    pub fn end_angle_sq(self, theta_sq: f64, twist: f64) -> f64 {
        match self {
            BendingAngle::Bending => theta_sq,
            BendingAngle::WithTwist => theta_sq + 0.25 * twist * twist,
        }
    }
}

/// Thresholds of the breaking criterion (paper Eq. 8) and the beams it applies to.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BreakThresholds {
    /// `ε_th`, dimensionless. Default 0.003.
    pub strain: f64,
    /// `Θ_th` in radians. Default 2°.
    pub angle: f64,
    /// Which beams the terms apply to. Default [`BreakingScope::BendingAlways`] (that of
    /// `bonds.breaking`).
    pub scope: BreakingScope,
    /// What an end's angle `Θ` is. Default [`BendingAngle::Bending`] (that of
    /// `bonds.bending_angle`).
    pub bending_angle: BendingAngle,
    /// `κ`, dimensionless: under [`BreakingScope::BendingAlways`] a compressed beam's bending
    /// threshold rises to `Θ_th (1 + κ |ε|/ε_th)`, a Coulomb-like strengthening of a pressed
    /// contact against shear (that of `bonds.compression_strengthening`); the other scopes
    /// ignore it. Default 0: the threshold is the same in compression.
    pub compression_strengthening: f64,
}

impl Default for BreakThresholds {
    fn default() -> Self {
        BreakThresholds {
            strain: 0.003,
            angle: 2f64.to_radians(),
            scope: BreakingScope::BendingAlways,
            bending_angle: BendingAngle::Bending,
            compression_strengthening: 0.0,
        }
    }
}

impl BreakThresholds {
    /// The criterion's value `(ε/ε_th)² + Θ/Θ_th` for a beam at axial strain `strain` whose
    /// larger end bending angle is `theta` (rad), with the term that dominates; `None` where
    /// the scope says the beam cannot break.
    #[inline(always)]
    pub fn criterion(&self, strain: f64, theta: f64) -> Option<(f64, Dominant)> {
        let stretch_strain = match self.scope {
            BreakingScope::Elongated if strain <= 0.0 => return None,
            BreakingScope::BendingAlways => strain.max(0.0),
            _ => strain,
        };
        let stretch = (stretch_strain / self.strain).powi(2);
        let stretch = if self.scope == BreakingScope::Signed && strain < 0.0 {
            -stretch
        } else {
            stretch
        };
        let mut bend = theta / self.angle;
        if strain < 0.0
            && self.compression_strengthening > 0.0
            && self.scope == BreakingScope::BendingAlways
        {
            bend /= 1.0 + self.compression_strengthening * (-strain) / self.strain;
        }
        let dominant = if stretch >= bend {
            Dominant::Stretching
        } else {
            Dominant::Bending
        };
        Some((stretch + bend, dominant))
    }

    /// The criterion of a beam at axial strain `strain` whose ends' larger squared bending
    /// rotation is `theta_sq`, twisted by `twist`: the end's angle by [`BendingAngle`], then
    /// [`BreakThresholds::criterion`].
    #[inline(always)]
    pub fn criterion_at(&self, strain: f64, theta_sq: f64, twist: f64) -> Option<(f64, Dominant)> {
        self.criterion(
            strain,
            self.bending_angle.end_angle_sq(theta_sq, twist).sqrt(),
        )
    }

    /// `(ε_th, Θ_th)` when the criterion is exactly `(max(ε, 0)/ε_th)² + |θ|/Θ_th` (the
    /// bending term for every beam, the end's bending rotation alone, no strengthening: the
    /// defaults), the form the engine's four-beam kernel evaluates packed; `None` otherwise.
    pub fn plain_bending_always(&self) -> Option<(f64, f64)> {
        (self.scope == BreakingScope::BendingAlways
            && self.bending_angle == BendingAngle::Bending
            && self.compression_strengthening == 0.0)
            .then_some((self.strain, self.angle))
    }

    /// These thresholds with `ε_th` and `Θ_th` scaled by `strain` and `angle` (one beam's
    /// draw of the threshold disorder).
    pub fn scaled(&self, strain: f64, angle: f64) -> Self {
        BreakThresholds {
            strain: self.strain * strain,
            angle: self.angle * angle,
            ..*self
        }
    }
}

/// Per-beam factors `(ε_th, Θ_th)` of the threshold disorder: `n` independent pairs of
/// Weibull variates of shape `shape` and unit scale, from a stream of `seed` (the same draws
/// for any thread count; the beam order is the network's).
pub fn weibull_factors(n: usize, shape: f64, seed: u64) -> Vec<[f64; 2]> {
    use rand::SeedableRng;
    use rand_distr::{Distribution, Weibull};
    // A stream of its own, apart from the sedimentation's.
    let mut rng = rand_pcg::Pcg64::seed_from_u64(seed ^ 0x7468_7265_7368_6f6c);
    let w = Weibull::new(1.0, shape).expect("a validated Weibull shape");
    (0..n)
        .map(|_| [w.sample(&mut rng), w.sample(&mut rng)])
        .collect()
}

/// Reads the co-rotated deformation of a beam from the grains' positions and orientations.
pub fn deformation(
    section: &BeamSection,
    frames: &BeamFrames,
    r_a: Vector3<f64>,
    q_a: &UnitQuaternion<f64>,
    r_b: Vector3<f64>,
    q_b: &UnitQuaternion<f64>,
) -> Deformation {
    deformation_rotated(
        section,
        frames,
        r_a,
        q_a.to_rotation_matrix().matrix(),
        r_b,
        q_b.to_rotation_matrix().matrix(),
    )
}

/// [`deformation`] with the grains' orientations given as rotation matrices (body → world),
/// for callers that convert each grain's quaternion once rather than once per beam.
pub fn deformation_rotated(
    section: &BeamSection,
    frames: &BeamFrames,
    r_a: Vector3<f64>,
    rot_a: &Matrix3<f64>,
    r_b: Vector3<f64>,
    rot_b: &Matrix3<f64>,
) -> Deformation {
    let chord = r_b - r_a;
    let length = chord.norm();
    let axis = chord / length;
    let a = rot_a * frames.body_a;
    let b = rot_b * frames.body_b;
    let theta_a = axis.cross(&a.column(0).into_owned());
    let theta_b = axis.cross(&b.column(0).into_owned());
    let relative: Vector3<f64> = (0..3)
        .map(|k| a.column(k).cross(&b.column(k)))
        .sum::<Vector3<f64>>()
        * 0.5;
    Deformation {
        axis,
        length,
        elongation: length - section.l0,
        theta_a,
        theta_b,
        twist: axis.dot(&relative),
    }
}

/// The elastic forces and moments of the deformed beam on its grains.
pub fn elastic_load(section: &BeamSection, d: &Deformation) -> BeamLoad {
    element_load(
        [
            section.axial_stiffness(),
            section.bending_stiffness(),
            section.torsion_stiffness(),
        ],
        section.bending_coefficients(),
        d,
    )
}

/// The element itself (module docs), from the stiffnesses `[EA/l0, EI/l0, GJ/l0]` and the
/// bending coefficients: the one law that [`elastic_load`] and [`elastic_load_fast`] apply.
#[inline(always)]
fn element_load(
    [k_axial, k_bend, k_twist]: [f64; 3],
    bend: BendCoefficients,
    d: &Deformation,
) -> BeamLoad {
    let BendCoefficients { near, far } = bend;
    let bend_a = -(near * d.theta_a + far * d.theta_b) * k_bend;
    let bend_b = -(far * d.theta_a + near * d.theta_b) * k_bend;
    // Shear from the torque balance of the bending moments about the current chord.
    let shear_b = d.axis.cross(&(bend_a + bend_b)) / d.length;
    let axial_b = -d.axis * (k_axial * d.elongation);
    let torsion = d.axis * (k_twist * d.twist);
    BeamLoad {
        force_a: -(shear_b + axial_b),
        moment_a: bend_a + torsion,
        force_b: shear_b + axial_b,
        moment_b: bend_b - torsion,
    }
}

/// Elastic energy stored in the beam, J (`½ uᵀ K u` of the co-rotated deformation).
pub fn stored_energy(section: &BeamSection, d: &Deformation) -> f64 {
    let ta = d.theta_a;
    let tb = d.theta_b;
    let BendCoefficients { near, far } = section.bending_coefficients();
    let half_near = 0.5 * near;
    0.5 * section.axial_stiffness() * d.elongation * d.elongation
        + section.bending_stiffness()
            * (half_near * ta.norm_squared() + far * ta.dot(&tb) + half_near * tb.norm_squared())
        + 0.5 * section.torsion_stiffness() * d.twist * d.twist
}

/// The breaking criterion's value `(ε/ε_th)² + max(|Θ_a|, |Θ_b|)/Θ_th` and which term is the
/// larger; `None` for a beam that cannot break in its state (a compressed beam, when only
/// elongated beams break). `Θ` is the end's angle by the thresholds' [`BendingAngle`].
pub fn break_criterion(
    section: &BeamSection,
    d: &Deformation,
    thresholds: &BreakThresholds,
) -> Option<(f64, Dominant)> {
    let strain = d.elongation / section.l0;
    let theta_sq = d.theta_a.norm_squared().max(d.theta_b.norm_squared());
    thresholds.criterion_at(strain, theta_sq, d.twist)
}

/// The element's linear 12×12 stiffness matrix in the world frame, for a beam along `axis`
/// (unit, from a to b). Degrees of freedom: `[u_a, θ_a, u_b, θ_b]` (displacements and small
/// rotation vectors of the two grains); `K u` is the force the grains must feel from outside
/// to hold the deformation `u`, so the beam exerts `−K u`.
pub fn stiffness_matrix(section: &BeamSection, axis: &Vector3<f64>) -> SMatrix<f64, 12, 12> {
    let l = section.l0;
    let ea = section.youngs * section.area / l;
    let ei = section.youngs * section.inertia;
    let gj = section.shear * section.polar / l;
    let flex = 1.0 + section.shear_flexibility;
    let BendCoefficients { near, far } = section.bending_coefficients();
    let (b12, b6, b4, b2) = (
        12.0 * ei / l.powi(3) / flex,
        6.0 * ei / (l * l) / flex,
        near * ei / l,
        far * ei / l,
    );
    // Local frame: x along the beam, y and z transverse.
    let mut k = SMatrix::<f64, 12, 12>::zeros();
    let (ua, ta, ub, tb) = (0, 3, 6, 9);
    let mut set = |i: usize, j: usize, v: f64| {
        k[(i, j)] += v;
    };
    // Axial and torsion.
    for (i, j, v) in [(ua, ua, ea), (ua, ub, -ea), (ub, ua, -ea), (ub, ub, ea)] {
        set(i, j, v);
    }
    for (i, j, v) in [(ta, ta, gj), (ta, tb, -gj), (tb, ta, -gj), (tb, tb, gj)] {
        set(i, j, v);
    }
    // Bending in the x–y plane: deflection v (index 1), rotation θz (index 2).
    let (va, za, vb, zb) = (ua + 1, ta + 2, ub + 1, tb + 2);
    let xy = [
        [b12, b6, -b12, b6],
        [b6, b4, -b6, b2],
        [-b12, -b6, b12, -b6],
        [b6, b2, -b6, b4],
    ];
    let idx = [va, za, vb, zb];
    for r in 0..4 {
        for c in 0..4 {
            set(idx[r], idx[c], xy[r][c]);
        }
    }
    // Bending in the x–z plane: deflection w (index 2), rotation θy (index 1); a positive θy
    // turns the beam axis towards −z, hence the opposite signs of the coupling terms.
    let (wa, ya, wb, yb) = (ua + 2, ta + 1, ub + 2, tb + 1);
    let xz = [
        [b12, -b6, -b12, -b6],
        [-b6, b4, b6, b2],
        [-b12, b6, b12, b6],
        [-b6, b2, b6, b4],
    ];
    let idx = [wa, ya, wb, yb];
    for r in 0..4 {
        for c in 0..4 {
            set(idx[r], idx[c], xz[r][c]);
        }
    }
    // Rotate every 3×3 block to the world frame: K_world = T K_local Tᵀ.
    let q = beam_basis(axis);
    let mut t = SMatrix::<f64, 12, 12>::zeros();
    for b in 0..4 {
        t.fixed_view_mut::<3, 3>(3 * b, 3 * b).copy_from(&q);
    }
    t * k * t.transpose()
}

/// A beam's constants in the form the time step needs, for a beam whose two end frames are
/// one and the same body-frame triad (true for grains bonded in their reference orientation,
/// as crackle bonds them). Then the twist needs no frame at all: with `A = R_a F`,
/// `B = R_b F` and `F` orthonormal, `Σ_k a_k × b_k` has the components `ε_ijl (R_a R_bᵀ)_jl`,
/// independent of `F`; and each end's beam axis is its grain's rotation of the bonding axis.
/// The stiffnesses are divided out once. [`deformation_fast`] gives the same deformation as
/// [`deformation_rotated`] to round-off (a unit test checks it).
///
/// `repr(C)`: eight `f64` in this order, which the engine's four-beam kernel reads as two rows
/// of four.
#[derive(Debug, Clone, Copy, PartialEq)]
#[repr(C)]
pub struct BeamKernel {
    /// The beam axis at bonding, in both grains' body frames.
    pub axis0: Vector3<f64>,
    /// `l0`, m.
    pub l0: f64,
    /// `1/l0`, 1/m.
    pub inv_l0: f64,
    /// `E_b S/l0`, N/m.
    pub k_axial: f64,
    /// `E_b I/l0`, N·m.
    pub k_bend: f64,
    /// `G_b J/l0`, N·m.
    pub k_twist: f64,
}

impl BeamKernel {
    /// The kernel of a beam, or `None` when its two end frames differ.
    pub fn new(section: &BeamSection, frames: &BeamFrames) -> Option<Self> {
        (frames.body_a == frames.body_b).then(|| BeamKernel {
            axis0: frames.body_a.column(0).into_owned(),
            l0: section.l0,
            inv_l0: 1.0 / section.l0,
            k_axial: section.axial_stiffness(),
            k_bend: section.bending_stiffness(),
            k_twist: section.torsion_stiffness(),
        })
    }
}

/// Every beam's [`BeamKernel`] and the bending coefficients they share, or no kernels (the
/// general element is used) when a beam has none or the beams' `Φ` differ.
#[derive(Debug, Clone, PartialEq)]
pub struct Kernels {
    /// One kernel per beam, or empty.
    pub beams: Vec<BeamKernel>,
    /// The bending coefficients of every beam.
    pub bend: BendCoefficients,
}

impl Default for Kernels {
    fn default() -> Self {
        Kernels {
            beams: Vec::new(),
            bend: BendCoefficients::for_flexibility(0.0),
        }
    }
}

impl Kernels {
    /// The kernels of the beams with these sections and frames.
    pub fn new(beams: impl ExactSizeIterator<Item = (BeamSection, BeamFrames)>) -> Self {
        // Sized once: a vector grown by doubling would hold up to twice the kernels' 64 bytes
        // a beam, and both its old and new blocks while it grows.
        let mut kernels = Vec::with_capacity(beams.len());
        let mut first = None;
        for (s, f) in beams {
            // One bending block for all: every beam must share the first one's Φ and ρ.
            let block = *first.get_or_insert((s.shear_flexibility, s.uniform_bending));
            match BeamKernel::new(&s, &f) {
                Some(k) if (s.shear_flexibility, s.uniform_bending) == block => kernels.push(k),
                _ => return Kernels::default(),
            }
        }
        match first {
            Some((phi, rho)) => Kernels {
                beams: kernels,
                bend: BendCoefficients::new(phi, rho),
            },
            None => Kernels::default(),
        }
    }
}

/// [`deformation_rotated`] for a beam described by its [`BeamKernel`].
#[inline(always)]
pub fn deformation_fast(
    kernel: &BeamKernel,
    r_a: Vector3<f64>,
    rot_a: &Matrix3<f64>,
    r_b: Vector3<f64>,
    rot_b: &Matrix3<f64>,
) -> Deformation {
    let chord = r_b - r_a;
    let length = chord.norm();
    let axis = chord / length;
    let a_x = rot_a * kernel.axis0;
    let b_x = rot_b * kernel.axis0;
    // (R_a R_bᵀ)_jl = row j of R_a · row l of R_b.
    let m = |j: usize, l: usize| {
        rot_a[(j, 0)] * rot_b[(l, 0)]
            + rot_a[(j, 1)] * rot_b[(l, 1)]
            + rot_a[(j, 2)] * rot_b[(l, 2)]
    };
    let relative = Vector3::new(m(1, 2) - m(2, 1), m(2, 0) - m(0, 2), m(0, 1) - m(1, 0)) * 0.5;
    Deformation {
        axis,
        length,
        elongation: length - kernel.l0,
        theta_a: axis.cross(&a_x),
        theta_b: axis.cross(&b_x),
        twist: axis.dot(&relative),
    }
}

/// [`elastic_load`] with the kernel's stiffnesses and the network's bending coefficients
/// (the same for every beam: `bonds.shear_flexibility` is one value per run).
#[inline(always)]
pub fn elastic_load_fast(kernel: &BeamKernel, bend: BendCoefficients, d: &Deformation) -> BeamLoad {
    element_load([kernel.k_axial, kernel.k_bend, kernel.k_twist], bend, d)
}

/// [`break_criterion`] with the kernel's `1/l0`.
#[inline(always)]
pub fn break_criterion_fast(
    kernel: &BeamKernel,
    d: &Deformation,
    thresholds: &BreakThresholds,
) -> Option<(f64, Dominant)> {
    if thresholds.scope == BreakingScope::Elongated && d.elongation <= 0.0 {
        return None;
    }
    let strain = d.elongation * kernel.inv_l0;
    let theta_sq = d.theta_a.norm_squared().max(d.theta_b.norm_squared());
    thresholds.criterion_at(strain, theta_sq, d.twist)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_fast_kernel_matches_the_general_element() {
        // The Euler–Bernoulli element and the paper's shear-flexible one.
        for phi in [0.0, 1.0] {
            fast_kernel_matches_general_element(phi);
        }
    }

    #[test]
    fn euler_bernoulli_coefficients_are_exact() {
        // Φ = 0 must give the Euler–Bernoulli element to the bit (the earlier defaults' bits).
        let eb = BendCoefficients::for_flexibility(0.0);
        assert_eq!((eb.near, eb.far), (4.0, 2.0));
        // The paper's Eq. 6: shear 3EI(θ_a+θ_b)/l², i.e. c₁ + c₂ = 3.
        let paper = BendCoefficients::for_flexibility(1.0);
        assert_eq!((paper.near, paper.far), (2.5, 0.5));
    }

    fn fast_kernel_matches_general_element(phi: f64) {
        // Grains bonded in the reference orientation, then moved and turned by finite amounts.
        let r_a = Vector3::new(0.1, -0.2, 0.3);
        let r_b = Vector3::new(1.0, 0.4, -0.1);
        let identity = UnitQuaternion::identity();
        let section =
            BeamSection::new(0.4, 0.6, (r_b - r_a).norm(), 6e9, 0.2).with_shear_flexibility(phi);
        let frames = BeamFrames::at_bonding(r_a, r_b, &identity, &identity);
        let kernel = BeamKernel::new(&section, &frames).unwrap();
        let q_a = UnitQuaternion::from_scaled_axis(Vector3::new(0.02, -0.01, 0.03));
        let q_b = UnitQuaternion::from_scaled_axis(Vector3::new(-0.015, 0.025, 0.01));
        // Stretched by ≈ 0.4 % and sheared.
        let ra = r_a + Vector3::new(0.003, 0.0, -0.002);
        let rb = r_b + (r_b - r_a) * 0.004 + Vector3::new(0.0, 0.004, 0.001);
        let rot_a = q_a.to_rotation_matrix().into_inner();
        let rot_b = q_b.to_rotation_matrix().into_inner();
        let slow = deformation_rotated(&section, &frames, ra, &rot_a, rb, &rot_b);
        let fast = deformation_fast(&kernel, ra, &rot_a, rb, &rot_b);
        let close = |x: f64, y: f64| (x - y).abs() <= 1e-13 * (1.0 + y.abs());
        assert!(close(fast.elongation, slow.elongation));
        assert!(
            close(fast.twist, slow.twist),
            "{} vs {}",
            fast.twist,
            slow.twist
        );
        assert!(slow.twist.abs() > 1e-3, "the case must twist");
        for k in 0..3 {
            assert!(close(fast.theta_a[k], slow.theta_a[k]));
            assert!(close(fast.theta_b[k], slow.theta_b[k]));
        }
        let (lf, ls) = (
            elastic_load_fast(&kernel, section.bending_coefficients(), &fast),
            elastic_load(&section, &slow),
        );
        for (f, s) in [
            (lf.force_a, ls.force_a),
            (lf.force_b, ls.force_b),
            (lf.moment_a, ls.moment_a),
            (lf.moment_b, ls.moment_b),
        ] {
            assert!((f - s).norm() <= 1e-12 * s.norm());
        }
        for bending_angle in [BendingAngle::Bending, BendingAngle::WithTwist] {
            let t = BreakThresholds {
                bending_angle,
                ..BreakThresholds::default()
            };
            let (cf, cs) = (
                break_criterion_fast(&kernel, &fast, &t).unwrap(),
                break_criterion(&section, &slow, &t).unwrap(),
            );
            assert!(close(cf.0, cs.0));
            assert_eq!(cf.1, cs.1);
        }
        // Frames that differ have no kernel.
        let turned = UnitQuaternion::from_scaled_axis(Vector3::new(0.0, 0.0, 0.5));
        let other = BeamFrames::at_bonding(r_a, r_b, &identity, &turned);
        assert!(BeamKernel::new(&section, &other).is_none());
    }
}
