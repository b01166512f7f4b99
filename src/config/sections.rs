//! The configuration's sections, one struct per TOML table (`[sample]`, `[sedimentation]`,
//! `[material]`, `[bonds]`, `[compression]`, `[bursts]`), each field's unit, default and
//! allowed range in its doc (the ranges themselves are declared once, in `params.rs`).

use serde::{Deserialize, Serialize};

use super::{
    BendingAngle, BreakingScope, BrokenContact, SMALL_DIAMETER_RMIN, SMALL_HEIGHT_RMIN,
    TangentialLaw,
};

/// Grain-size distribution and container (model.md §1, paper Eq. 3).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SampleConfig {
    /// The smallest radius `R_min` in metres: the length unit of the model. Default `1e-5`.
    pub r_min_m: f64,
    /// `R_max / R_min`, dimensionless, > 1. Default 20 (the paper's).
    pub radius_ratio: f64,
    /// `R̄ / R_min`, the location of the log-normal, dimensionless. Default 5 (the paper's).
    pub mean_radius_rmin: f64,
    /// `σ_R`, the width of the log-normal in `ln R`, dimensionless. Default 0.70: the paper
    /// does not give it; 0.70 makes a paper-size cylinder hold ≈ 20 000 grains (see
    /// docs/sample.md for the calibration).
    pub sigma_r: f64,
    /// Cylinder diameter `D0` in units of `R_min`. Default 219.285 (`small`; the paper's,
    /// preset `paper`, is 438.57).
    pub diameter_rmin: f64,
    /// Cylinder height `H0` in units of `R_min`. Default 504.355 (`small`; the paper's is
    /// 1008.71).
    pub height_rmin: f64,
    /// Two grains count as touching in the packing statistics when the gap between their
    /// surfaces is below this fraction of the smaller radius. Dimensionless, default 0.05.
    pub contact_gap_tol: f64,
}

impl Default for SampleConfig {
    fn default() -> Self {
        SampleConfig {
            r_min_m: 1e-5,
            radius_ratio: 20.0,
            mean_radius_rmin: 5.0,
            sigma_r: 0.70,
            diameter_rmin: SMALL_DIAMETER_RMIN,
            height_rmin: SMALL_HEIGHT_RMIN,
            contact_gap_tol: 0.05,
        }
    }
}

/// Numerics of sequential sedimentation (paper §II.A). Sedimentation is a way to build a
/// packing, not part of the fracture experiment, so it runs in reduced units: lengths in
/// `R_min`, grain density 1, gravity 1, hence time in `τ = √(R_min/g)`. The grain stiffness
/// here is a numerical choice that keeps gravity overlaps small (they are removed afterwards).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SedimentationConfig {
    /// Grain Young's modulus in units of `ρ g R_min`. Default `3e5`: a resting `R_min`
    /// grain overlaps its support by ≈ 1e-3 `R_min`.
    pub stiffness: f64,
    /// Poisson ratio of the grains in the Hertz stiffness, dimensionless. Default 0.2.
    pub poisson: f64,
    /// Viscoelastic constant `A` of the damped Hertz law (paper Eq. 1) in units of `τ`.
    /// Default 0.02 (restitution ≈ 0.3 for a typical impact).
    pub damping: f64,
    /// Viscous drag on a grain while it touches anything, `F = −γ m v`, with `γ` in units of
    /// `1/τ`. Default 0.5. Without it a frictionless grain slides on the flat floor (or along
    /// a groove) for ever; it changes where a grain may come to rest only through its
    /// path, not the condition of rest (balanced forces).
    pub contact_drag: f64,
    /// Side-wall stiffness `k_w` per unit radius, in units of `ρ g R_min²`
    /// (`k_w,i = wall_stiffness · R_i`). Default `3e4`.
    pub wall_stiffness: f64,
    /// Damping ratio of the side-wall spring, dimensionless. Default 0.5.
    pub wall_damping_ratio: f64,
    /// A grain is at rest when its kinetic energy is below this fraction of `m g R`.
    /// Dimensionless, default `1e-6`.
    pub kinetic_threshold: f64,
    /// ... and the sum of forces on it is below this fraction of its weight `m g`.
    /// Dimensionless, default 0.05.
    pub force_threshold: f64,
    /// Time steps per Hertz contact time at the speed bound of the grain. Default 20.
    pub steps_per_contact: f64,
    /// A grain still moving after this many steps is stopped where it is (and counted).
    /// Default 200 000.
    pub max_steps_per_grain: u64,
    /// Grains are released this far above the point where they first touch the packing
    /// (the top of the packing below them), in units of the grain's radius. Default 1.
    pub release_height_radii: f64,
}

impl Default for SedimentationConfig {
    fn default() -> Self {
        SedimentationConfig {
            stiffness: 3e5,
            poisson: 0.2,
            damping: 0.02,
            contact_drag: 0.5,
            wall_stiffness: 3e4,
            wall_damping_ratio: 0.5,
            kinetic_threshold: 1e-6,
            force_threshold: 0.05,
            steps_per_contact: 20.0,
            max_steps_per_grain: 200_000,
            release_height_radii: 1.0,
        }
    }
}

/// Material constants (model.md §2, after Carmona et al., PRE 77, 051302, 2008).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct MaterialConfig {
    /// Young's modulus of the cementing beams `E_b` in Pa. Default `6e9`.
    pub beam_youngs_modulus_pa: f64,
    /// Poisson ratio of the beams `ν_b`, dimensionless. Default 0.2.
    pub beam_poisson: f64,
    /// Young's modulus of the grains `E_p` in Pa. Default `3e9`.
    pub particle_youngs_modulus_pa: f64,
    /// Poisson ratio of the grains `ν_p`, dimensionless. Default 0.2.
    pub particle_poisson: f64,
    /// Grain density `ρ` in kg/m³. Default 3000.
    pub density_kg_m3: f64,
    /// Coulomb friction coefficient `μ` between unbonded grains. Default 1.
    pub friction: f64,
    /// Rolling friction `μ_r` between unbonded grains in contact: their relative rolling is
    /// resisted by a moment of at most `μ_r R_eff F_n` (a common stand-in for the angularity
    /// of real grains; the paper's spheres have none). Dimensionless, [0, 1]; default 0.
    pub rolling_friction: f64,
}

impl Default for MaterialConfig {
    fn default() -> Self {
        MaterialConfig {
            beam_youngs_modulus_pa: 6e9,
            beam_poisson: 0.2,
            particle_youngs_modulus_pa: 3e9,
            particle_poisson: 0.2,
            density_kg_m3: 3000.0,
            friction: 1.0,
            rolling_friction: 0.0,
        }
    }
}

/// The cement: which Delaunay edges become beams and when a beam breaks (paper §II.B, Eq. 8;
/// model.md §2–§3).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct BondsConfig {
    /// Beams only on the Delaunay edges with `l0 ≤ max_length_ratio · (R_i + R_j)`; 0 keeps
    /// every edge (the paper's "along the edges of tetrahedrons"). Dimensionless, 0 or
    /// [1, 100]. The Delaunay tetrahedralization of a cylinder of grains has long slivers on
    /// its hull (edges up to the sample's height) that tie its skin together across cracks.
    /// Default 1.2: near neighbours only, the network with which the `paper` sample splits
    /// along an inclined band when its failure is quasi-static (docs/model-choices.md).
    pub max_length_ratio: f64,
    /// Which beams the breaking criterion applies to: `elongated`, `bending_always`,
    /// `any_strain` or `signed` (see [`BreakingScope`]). Default `bending_always`: with
    /// `elongated` no compressed beam ever breaks and the sample never fails
    /// (docs/model-choices.md).
    pub breaking: BreakingScope,
    /// What the "generalized bending angle" `Θ` of a beam end in the criterion is: `bending`,
    /// the end's bending rotation relative to the chord (the default, model.md §3), or
    /// `with_twist`, its whole rotation relative to the beam's mid-frame, half the relative
    /// twist counted at each end (see [`BendingAngle`]).
    pub bending_angle: BendingAngle,
    /// Strain threshold `ε_th` of the criterion, dimensionless. Default 0.003 (the paper's).
    pub strain_threshold: f64,
    /// Bending threshold `Θ_th` of the criterion, degrees. Default 2 (the paper's).
    pub bending_threshold_deg: f64,
    /// `κ`, dimensionless, [0, 100], only with `breaking = "bending_always"`: a compressed
    /// beam (`ε < 0`) breaks in bending at `Θ_th (1 + κ |ε|/ε_th)` instead of `Θ_th`, as a
    /// cemented contact pressed together resists shear the more, the harder it is pressed
    /// (Coulomb). Between the paper's literal scope (a compressed beam never breaks, `κ → ∞`)
    /// and `bending_always` (`κ = 0`, the default). A Coulomb friction `μ` on the shear force
    /// of a beam between touching equal grains is `κ ≈ 0.23 μ` (docs/model-choices.md,
    /// Question 20).
    pub compression_strengthening: f64,
    /// Shape `k` of Weibull-distributed thresholds: when > 0 each beam's `ε_th` and `Θ_th`
    /// are drawn independently from Weibull distributions of this shape whose scales are the
    /// two thresholds above (as in Carmona et al. 2008, shapes 3 and 10), from the run's seed.
    /// 0 (the default) gives every beam the same thresholds: the paper has only structural
    /// disorder. Dimensionless, 0 or [0.5, 100].
    pub weibull_shape: f64,
    /// Shear-flexibility parameter `Φ` of the beam element, dimensionless, [0, 4]. 0 is the
    /// Euler–Bernoulli element of model.md §3 (transverse stiffness `12EI/l³`); `Φ > 0` the
    /// Timoshenko element, whose transverse stiffness is `12EI/((1+Φ)l³)`. 1 (the default,
    /// with `uniform_bending = 0` the paper's Eqs. 6–7 read literally, docs/model-choices.md,
    /// Questions 31 and 33) gives the paper's own shear force (its Eq. 6, `Q = 3E_bI(Θ_i +
    /// Θ_j)/l²`, half the Euler–Bernoulli `6EI/l²`), and is the Timoshenko value of a
    /// beam of the paper's cross-section between touching equal grains (`Φ = 12EI/(κGSl²)`
    /// ≈ 1.02 with `ν_b = 0.2`). The beam dashpots and the `beam` step rule keep the
    /// Euler–Bernoulli stiffnesses (the dashpots' damping ratio that of the stiffer element);
    /// the `network` rule bounds the network of the element in use, so the paper's beam takes
    /// a step 1.38–1.60 times longer on `paper` (docs/model-choices.md, Question 33).
    pub shear_flexibility: f64,
    /// Stiffness `ρ` of the beam's single-curvature mode (ends turned against each other, a
    /// pure moment) relative to the Euler–Bernoulli element's `2EI/l`, dimensionless, [0, 4].
    /// 1 is the element of model.md §3; 0 (the default) reads the paper's Eqs. 6–7 literally,
    /// where the shear force and both moments depend on `Θ_i + Θ_j` alone (with
    /// `shear_flexibility = 1`, its shear force too). The shear force does not depend on it;
    /// the step as for `shear_flexibility` ([`crate::bonds::beam`]).
    pub uniform_bending: f64,
    /// What a pair whose beam broke feels when pressed together: `spheres`, the Hertz contact
    /// of the two spheres (the paper's words, the default), or `rest_length`, a Hertz contact
    /// from the beam's rest length where the grains never touched (`l0 > R_i + R_j`: the
    /// cracked cement still fills the gap, see [`BrokenContact`]).
    pub broken_contact: BrokenContact,
}

impl Default for BondsConfig {
    fn default() -> Self {
        BondsConfig {
            max_length_ratio: 1.2,
            breaking: BreakingScope::BendingAlways,
            bending_angle: BendingAngle::Bending,
            strain_threshold: 0.003,
            bending_threshold_deg: 2.0,
            compression_strengthening: 0.0,
            weibull_shape: 0.0,
            shear_flexibility: 1.0,
            uniform_bending: 0.0,
            broken_contact: BrokenContact::Spheres,
        }
    }
}

/// Strain-controlled uniaxial compression between clamped layers (paper §III, model.md §6).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct CompressionConfig {
    /// Strain added per time step, `ε̇ Δt`, dimensionless. Default `6.75e-8`: with the paper's
    /// beam at the default step (5.9–7.1 ns on `paper`), 9.6–11.5 /s, 2.45–2.85 times slower
    /// per wave crossing of `D0/2` than the Euler–Bernoulli defaults before 2026-12-24 at twice
    /// this value (docs/model-choices.md, Question 33). The paper's
    /// value per step is a rate in wave transits only with the paper's time step, which it
    /// does not give (its `t_c = 25 Δt` ≈ the crossing of `D0/2` says that step is longer than
    /// crackle's, i.e. its loading slower in transits); with the paper's beam, twice this
    /// value gives ≈ 1 200 bursts and ξ of all events ≈ 1.7 on `paper` instead of ≈ 2 000 and
    /// ≈ 2.0 (docs/model-choices.md, Questions 2, 9, 31 and 33).
    pub strain_per_step: f64,
    /// Thickness of each clamped layer in units of `R_max`: grains whose centre lies within
    /// it of the bottom (top) of the sample form the rigid bottom (top) layer. Default 2.
    pub layer_thickness_rmax: f64,
    /// How the clamped layers are chosen: `thickness` (each the grains within
    /// `layer_thickness_rmax · R_max` of its end) or `equal_volume` (then the layer of the
    /// smaller solid volume, on a sedimented packing the top one, grown inward to the other's:
    /// the free surface is looser than the floor). Default `thickness` (docs/model-choices.md,
    /// Question 24).
    pub layer_rule: crate::compression::LayerRule,
    /// Time step as a fraction of `2/ω_net`, the bound on the assembled bonded network's
    /// highest frequency (with the `beam` step rule, of `2/ω_max`, the stability limit of the
    /// stiffest beam channel over its lightest grain). Dimensionless, default 0.35: stable on
    /// every sample and network tried up to 0.5 (docs/performance.md, "A step rule for the
    /// whole network"); on `paper` it is ≈ 0.3 of the beam rule, 3× the step of the defaults
    /// before 2026-12-17 (`beam`, 0.1), and eight `paper` seeds at that step, with every time
    /// held in physical time, give the metrics of the shorter step within their spread across
    /// seeds (docs/model-choices.md, "The time step"). The defaults given per step
    /// (`strain_per_step`, `contact_damping_dt`, `record_every`, `bursts.tc_steps`) are those
    /// of the shorter step over three.
    pub dt_fraction: f64,
    /// What `dt_fraction` is a fraction of: `network` (the default), `2/ω_net` with `ω_net`
    /// the Gershgorin bound on the highest frequency of the assembled bonded network, which
    /// sees a grain held by many beams at once; or `beam`, `2/ω_max` of the fastest single
    /// beam against a fixed other end, whose margin depends on the sample (`crackle timestep`
    /// prints both; docs/performance.md, "A step rule for the whole network").
    pub dt_rule: crate::engine::DtRule,
    /// The top layer speeds up linearly from rest to `v0` over this many times the time an
    /// elastic wave of speed `√(E_b/ρ)` needs to cross the sample's height, instead of
    /// starting at `v0` with a shock. Dimensionless, default 1; 0 for a sudden start.
    pub ramp_transits: f64,
    /// Damping ratio `ζ` of the beam dashpots on the elongation rate and the relative angular
    /// velocity of the two ends, dimensionless. Default 0.05 (docs/model-choices.md).
    pub beam_damping_ratio: f64,
    /// Whether those dashpots also act on the relative angular velocity of the ends (`true`)
    /// or on the elongation rate only (`false`, the paper's "added to the axial force").
    /// Default true.
    pub beam_damping_rotation: bool,
    /// Kelvin–Voigt time `A_b` of the beams in units of the time step: the axial force becomes
    /// `k (Δl + A_b Δl̇)` — the form of the contacts' dissipation (paper: "a dissipative
    /// component … similar to the one used in the packing generation") — and, when
    /// `beam_damping_rotation`, the moments gain `(EI/l0) A_b` times the relative angular
    /// velocity of the ends. Adds to the dashpots of `beam_damping_ratio`. Dimensionless,
    /// [0, 100]; default 0. Equal to `contact_damping_dt`, the beams damp as the contacts do.
    pub beam_viscosity_dt: f64,
    /// Cundall's non-viscous local damping of the free grains' motion (as in PFC and Yade):
    /// each component of a grain's force and moment is reduced by `α |F|` against the sign
    /// of its velocity (angular velocity). Dimensionless, [0, 1); default 0 (off). It drains
    /// kinetic energy without a viscosity, so that a slowly loaded sample stays quasi-static.
    pub local_damping: f64,
    /// Local damping acts only while the stress is at least this fraction of the largest
    /// stress so far, `σ ≥ f σ_c`: with `f` near 1 it holds the loading quasi-static up to
    /// the peak and lets the failure after it run dynamically. Dimensionless, [0, 1];
    /// default 0 (local damping, if any, always on).
    pub local_damping_cutoff: f64,
    /// Whether the top layer, still rigid and moving down at `v0`, also translates sideways
    /// under the horizontal force the sample exerts on it, with the layer's mass (a platen on
    /// a lateral bearing): the two halves of a sample sheared along an inclined band can then
    /// slide apart. The layer does not rotate and its grains keep their places in it; the
    /// bottom layer stays fixed. Default false: both layers clamped, as in the paper
    /// (docs/model-choices.md, Question 4).
    pub top_layer_slides: bool,
    /// Whether every grain of both layers, still moving vertically as prescribed (the bottom
    /// at rest, the top down at `v0`) and not rotating, translates sideways on its own under
    /// the horizontal force on it, with its own mass (`m du/dt = F_xy`): frictionless platens.
    /// The layers then spread with the sample's lateral (Poisson) expansion instead of holding
    /// its ends, so the sample is loaded as uniformly along its height as its grains allow,
    /// without the barrel that rigid clamps make. Not with `top_layer_slides`. Default false:
    /// both layers clamped, as in the paper (docs/model-choices.md, Question 16).
    pub frictionless_platens: bool,
    /// Coulomb friction coefficient `μ_p` between the layer grains and their platens, when
    /// `frictionless_platens` lets the grains slide sideways: a layer grain stays put while
    /// the horizontal force on it can be held by `μ_p N` (`N` the vertical force with which
    /// the sample presses it on its platen; none when the sample pulls it away) and slides
    /// against `μ_p N` otherwise. Between the clamp (`μ_p → ∞`) and the shim (0): a platen
    /// of finite friction, as in a laboratory press. Dimensionless, ≥ 0; default 0
    /// (frictionless); above 0 only with `frictionless_platens` (docs/model-choices.md,
    /// Question 18).
    pub platen_friction: f64,
    /// Whether the layer grains on frictionless platens also turn freely under the moment the
    /// sample exerts on them (`I dω/dt = M`, each grain on its own), instead of keeping their
    /// orientation: a frictionless platen's force on a sphere passes through its centre and
    /// can hold no turn. Only with `frictionless_platens` and no `platen_friction`; the elastic
    /// check does not solve it. Default false: the layer grains do not rotate
    /// (docs/model-choices.md, Question 27).
    pub platen_grains_turn: bool,
    /// Whether the top layer, still rigid with its centre of mass moving down at `v0`, also
    /// turns as one body about its centre of mass under the moment the sample exerts on it
    /// (`I dω/dt = τ − ω × Iω`, about all three axes): a platen on a spherical seat, or the
    /// reading of the paper's "clamped rigidly to each other" in which only the layer's descent
    /// is prescribed. With `top_layer_slides` it slides sideways as well. Not with
    /// `frictionless_platens`. Default false: both layers clamped (docs/model-choices.md,
    /// Question 17).
    pub top_layer_tilts: bool,
    /// Whether to raise the moment of inertia of the grains whose rotation on a beam would be
    /// faster than the fastest translation of any beam, to the value that makes the two equal
    /// (scaled rotational inertia, a standard DEM device): under the `beam` step rule the time
    /// step is then set by the translational channels, ≈ 1.55× longer on `paper` (`crackle
    /// timestep`). It slows only the spin of the finest grains; every static state is
    /// unchanged. Default false (the
    /// fidelity study has not yet shown that the paper's metrics stay within their spread
    /// across seeds with it on).
    pub rotational_inertia_scaling: bool,
    /// How the engine numbers the grains: `sedimentation` (as they settled) or `morton`
    /// (along a Z-order curve, so that grains near in space are near in memory; the tables
    /// keep the sedimentation ids). A layout, not physics: it changes the order of the
    /// force sums, hence the last bits. Default `sedimentation`.
    pub grain_order: crate::sample::GrainOrder,
    /// Viscoelastic constant `A` of the Hertz contacts (paper Eq. 1) in units of the time
    /// step; a contact oscillating at `ω` has a damping ratio ≈ `A ω / 3`. Default 2/3: the
    /// damping time of 2 of the shorter steps (see `dt_fraction`).
    pub contact_damping_dt: f64,
    /// The tangential contact force: `spring` (Cundall–Strack, with `tangential_ratio`) or
    /// `viscous` (`−γ v_t`, with `tangential_viscosity`), both capped at `μ F_n`.
    /// Default `spring`.
    pub tangential_law: TangentialLaw,
    /// The viscous law's `γ` as a fraction of `m_red/Δt` (`m_red` the pair's reduced mass):
    /// `F_t = −tangential_viscosity · (m_red/Δt) · v_t`. Dimensionless, (0, 1]; default 0.1.
    pub tangential_viscosity: f64,
    /// The rolling resistance's `γ_r` (see `material.rolling_friction`) as a fraction of
    /// `I_red/Δt`: the moment is `−rolling_viscosity · (I_red/Δt) · ω_roll` up to its cap.
    /// Dimensionless, (0, 1]; default 0.1.
    pub rolling_viscosity: f64,
    /// Tangential (Cundall–Strack) stiffness as a fraction of the Hertz tangent stiffness
    /// `1.5 k_p √ξ`, dimensionless. Default 2/7.
    pub tangential_ratio: f64,
    /// Verlet skin of the contact candidates in units of `R_min`. Default 2 (fewer rebuilds
    /// after the peak, when grains fly; the forces do not depend on it).
    pub skin_rmin: f64,
    /// Stop rule: once the stress has peaked, the run ends when `σ` falls to this fraction of
    /// the peak stress `σ_c` ("the force on the top layer drops to zero"). Default 0.02.
    pub stop_stress_fraction: f64,
    /// ... or when the strain has gone this far past the strain of the largest stress so far
    /// without a new maximum (the peak is over and only residual, frictional strength is left).
    /// Default 0.005.
    pub post_peak_strain: f64,
    /// ... or when the strain reaches this value, whichever comes first. Default 0.03.
    pub max_strain: f64,
    /// A row of stress_strain.csv every this many steps. Default 7 (about the rows per strain
    /// of 20 of the shorter steps; see `dt_fraction`).
    pub record_every: u64,
    /// Young's modulus is the least-squares slope of `σ(ε)` on the rising branch between these
    /// fractions of the peak stress. Defaults 0.1 and 0.5.
    pub modulus_fit_low: f64,
    /// See `modulus_fit_low`.
    pub modulus_fit_high: f64,
    /// The yield point is where `σ(ε)` leaves the elastic line for good (up to the peak) by
    /// more than this fraction of the line. Dimensionless, default 0.02.
    pub yield_deviation: f64,
    /// Strain of the implicit elastic check (`crackle check-elastic`, and `crackle run`
    /// unless `--no-elastic-check`) as a fraction of the predicted first-break strain,
    /// dimensionless, in (0, 1). Default 0.5.
    pub elastic_check_fraction: f64,
    /// Steps between the checkpoints `crackle run` writes (DIR/checkpoint.bin, replaced
    /// each time); 0 = only when interrupted. Default 10 000.
    pub checkpoint_every: u64,
}

impl Default for CompressionConfig {
    fn default() -> Self {
        CompressionConfig {
            strain_per_step: 6.75e-8,
            layer_thickness_rmax: 2.0,
            layer_rule: crate::compression::LayerRule::Thickness,
            dt_fraction: 0.35,
            dt_rule: crate::engine::DtRule::Network,
            ramp_transits: 1.0,
            beam_damping_ratio: 0.05,
            beam_damping_rotation: true,
            beam_viscosity_dt: 0.0,
            local_damping: 0.0,
            local_damping_cutoff: 0.0,
            top_layer_slides: false,
            frictionless_platens: false,
            platen_friction: 0.0,
            platen_grains_turn: false,
            top_layer_tilts: false,
            rotational_inertia_scaling: false,
            grain_order: crate::sample::GrainOrder::Sedimentation,
            contact_damping_dt: 2.0 / 3.0,
            tangential_law: TangentialLaw::Spring,
            tangential_viscosity: 0.1,
            rolling_viscosity: 0.1,
            tangential_ratio: 2.0 / 7.0,
            skin_rmin: 2.0,
            stop_stress_fraction: 0.02,
            post_peak_strain: 0.005,
            max_strain: 0.03,
            record_every: 7,
            modulus_fit_low: 0.1,
            modulus_fit_high: 0.5,
            yield_deviation: 0.02,
            elastic_check_fraction: 0.5,
            checkpoint_every: 10_000,
        }
    }
}

/// Bursts: consecutive beam breaks closer in time than `t_c` form one burst (paper §V,
/// model.md §7).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct BurstConfig {
    /// `t_c` in time steps. Default 25/3 = 8.33: the paper's `t_c = 25 Δt` at the shorter
    /// step of the defaults before 2026-12-17 (`beam`, 0.1), on which the study's burst counts
    /// were set, held in physical time at the default step (see
    /// `compression.dt_fraction`; docs/model-choices.md, "The time step").
    pub tc_steps: f64,
    /// When > 0, `t_c` is instead this multiple of the time an elastic wave needs to cross
    /// `D0/2` (speed `√(E/ρ_bulk)` with the implicit modulus of the intact sample, fixed before
    /// the run), and `tc_steps` is ignored.
    /// Dimensionless, default 0 (off).
    pub tc_crossing_fraction: f64,
    /// Bursts per window of the windowed exponents. Default 200 (the paper's).
    pub window: usize,
    /// Width of the strain bins of the binned exponents. Default 0.0005 (the paper's).
    pub strain_bin: f64,
    /// Bursts in the moving average of the burst size. Default 50 (the paper's).
    pub moving_average: usize,
    /// Fragments of at most this many grains are powder: the fragment-mass fit of the
    /// intermediate range leaves them out, with the two residues. Default 4 (the paper's
    /// powder is "a single particle or a few particles up to 3–4"). 0 fits every fragment
    /// but the residues.
    pub powder_grains: usize,
}

impl Default for BurstConfig {
    fn default() -> Self {
        BurstConfig {
            tc_steps: 25.0 / 3.0,
            tc_crossing_fraction: 0.0,
            window: 200,
            strain_bin: 0.0005,
            moving_average: 50,
            powder_grains: 4,
        }
    }
}
