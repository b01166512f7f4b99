//! The engine's settings: the integrator, the time step's rule and fraction, the beam
//! dashpots, local damping, the breaking thresholds, the contacts and the SIMD dispatch.

use super::Simd;
use crate::bonds::beam::BreakThresholds;
use crate::contacts::{BrokenContact, ContactParams};

/// The time integrator.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Integrator {
    /// Third-order Gear predictor–corrector (Allen & Tildesley), as in the paper. Default.
    #[default]
    Gear,
    /// Velocity Verlet (kick–drift–kick; orientations turned by the half-step angular
    /// velocity), for comparison: symplectic for the translations.
    Verlet,
}

/// The engine's own default time step as a fraction of `2/ω_max` of the stiffest single
/// beam ([`EngineParams::default`], for an engine built by hand): conservative for any
/// network (docs/performance.md, "What sets the time step", says what it buys). The
/// compression experiment's step is its own parameter, `compression.dt_fraction` with
/// `compression.dt_rule` (a fraction of the whole network's bound by default).
pub const DEFAULT_DT_FRACTION: f64 = 0.1;

/// What the time step is a fraction of (`compression.dt_rule`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum DtRule {
    /// `2/ω_max` with `ω_max` the fastest single beam against a fixed other end
    /// ([`timestep::max_frequency`]): the default.
    Beam,
    /// `2/ω_net` with `ω_net` a bound on the highest frequency of the assembled network
    /// ([`timestep::gershgorin_frequency`]), which sees a grain held by many beams at once.
    Network,
}

/// Parameters of the bonded dynamics.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EngineParams {
    /// Time step as a fraction of `2/ω_max`, the stability limit of the stiffest beam
    /// channel over its lightest grain (with the `network` step rule, of `2/ω_net`, the bound
    /// on the assembled network's highest frequency). Default 0.1.
    pub dt_fraction: f64,
    /// What `dt_fraction` is a fraction of. Default [`DtRule::Beam`].
    pub dt_rule: DtRule,
    /// Damping ratio of the beam dashpots (axial and relative rotation). Default 0.
    pub beam_damping_ratio: f64,
    /// Whether the beam dashpots act on the relative rotation of the ends too (else on the
    /// elongation rate only, as the paper's "added to the axial force"). Default true.
    pub beam_damping_rotation: bool,
    /// Kelvin–Voigt time of the beams in units of the time step: a dashpot of `k A_b` on
    /// the elongation rate (and `(EI/l0) A_b` on the relative angular velocity, with
    /// `beam_damping_rotation`), added to those of `beam_damping_ratio`. Default 0.
    pub beam_viscosity_dt: f64,
    /// Cundall's local damping `α` of the free grains: each component of a grain's force
    /// (moment) is reduced by `α` times its magnitude against the sign of the grain's
    /// velocity (angular velocity). Default 0.
    pub local_damping: f64,
    /// Breaking thresholds. Default `ε_th = 0.003`, `Θ_th = 2°`.
    pub thresholds: BreakThresholds,
    /// Whether beams break at all. Default true.
    pub breaking: bool,
    /// Damped Hertz contacts between unbonded grains; `None` (the default) for none.
    pub contacts: Option<ContactParams>,
    /// Where a pair whose beam broke begins to touch: at `R_i + R_j` (the default) or at the
    /// beam's rest length where that is longer ([`BrokenContact`]).
    pub broken_contact: BrokenContact,
    /// Time integrator. Default Gear.
    pub integrator: Integrator,
    /// Which instances of the hot loops run (same bits either way). Default
    /// [`Simd::best`].
    pub simd: Simd,
}

impl Default for EngineParams {
    fn default() -> Self {
        EngineParams {
            dt_fraction: DEFAULT_DT_FRACTION,
            dt_rule: DtRule::Beam,
            beam_damping_ratio: 0.0,
            beam_damping_rotation: true,
            beam_viscosity_dt: 0.0,
            local_damping: 0.0,
            thresholds: BreakThresholds::default(),
            breaking: true,
            contacts: None,
            broken_contact: BrokenContact::Spheres,
            integrator: Integrator::Gear,
            simd: Simd::best(),
        }
    }
}
