//! Parameters of a crackle run, with their units and defaults, and the one place where they
//! are resolved and validated.
//!
//! Settings resolve as **command line > config file > preset > defaults**: a preset is a full
//! [`Config`]; a TOML config file is laid over it key by key (unknown keys are rejected); the
//! command line's `--seed` and `--threads` are laid over that. [`Config::validate`] then checks
//! every value once, so the physics modules can trust what they are handed.
//!
//! Lengths of the sample are given in units of the smallest radius `R_min` (as in the paper);
//! `sample.r_min_m` turns them into metres, and everything crackle writes is SI.

use serde::{Deserialize, Serialize};

pub use crate::bonds::beam::{BendingAngle, BreakingScope};
pub use crate::contacts::TangentialLaw;
use crate::error::ConfigError;

pub mod params;

/// The named starting points for a configuration.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "lowercase")]
pub enum Preset {
    /// A cylinder of the paper's aspect ratio and grain sizes, half its diameter and height
    /// (≈ 2 500 particles): the default, so that a full run stays short.
    Small,
    /// The paper's cylinder: `D0 = 438.57 R_min`, `H0 = 1008.71 R_min` (≈ 20 000 particles).
    Paper,
    /// The paper's grains in a cylinder scaled up ×3.684 (≈ 10⁶ particles), for the
    /// sedimentation benchmark.
    Million,
}

impl Preset {
    /// The full configuration this preset stands for.
    pub fn config(self) -> Config {
        let mut c = Config::default();
        match self {
            Preset::Small => {}
            Preset::Paper => {
                c.sample.diameter_rmin = PAPER_DIAMETER_RMIN;
                c.sample.height_rmin = PAPER_HEIGHT_RMIN;
            }
            Preset::Million => {
                // (10⁶ / 20 000)^(1/3) = 3.684: same aspect ratio, fifty times the volume.
                c.sample.diameter_rmin = PAPER_DIAMETER_RMIN * 3.684;
                c.sample.height_rmin = PAPER_HEIGHT_RMIN * 3.684;
            }
        }
        c.preset = self;
        c
    }

    /// The preset's name as written on the command line.
    pub fn name(self) -> &'static str {
        match self {
            Preset::Small => "small",
            Preset::Paper => "paper",
            Preset::Million => "million",
        }
    }
}

/// The largest seed: 2⁶³ − 1, the largest integer TOML can hold, so that every run's
/// `config.toml` reads back.
pub const MAX_SEED: u64 = i64::MAX as u64;

/// Cylinder diameter of the paper's samples, in units of `R_min`.
pub const PAPER_DIAMETER_RMIN: f64 = 438.57;
/// Cylinder height of the paper's samples, in units of `R_min`.
pub const PAPER_HEIGHT_RMIN: f64 = 1008.71;
/// Cylinder diameter of the `small` preset (the default): half the paper's, the same aspect
/// ratio and grain sizes, an eighth of the volume (≈ 2 500 grains).
pub const SMALL_DIAMETER_RMIN: f64 = PAPER_DIAMETER_RMIN / 2.0;
/// Cylinder height of the `small` preset.
pub const SMALL_HEIGHT_RMIN: f64 = PAPER_HEIGHT_RMIN / 2.0;

/// Every parameter of a run. Field docs give meaning, unit and default.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Config {
    /// The preset this configuration started from (informative; set by resolution).
    pub preset: Preset,
    /// Seed of every random stream of the run. Default 1.
    pub seed: u64,
    /// Worker threads; 0 means one per core. Default 0. Results do not depend on it.
    pub threads: usize,
    /// Grain sizes and container.
    pub sample: SampleConfig,
    /// Numerics of the sequential sedimentation that builds the sample.
    pub sedimentation: SedimentationConfig,
    /// Material constants of grains and cement (used from the bonding stage on).
    pub material: MaterialConfig,
    /// Which Delaunay edges become beams, and when a beam breaks.
    pub bonds: BondsConfig,
    /// The strain-controlled compression experiment.
    pub compression: CompressionConfig,
    /// Grouping of beam breaks into bursts.
    pub bursts: BurstConfig,
}

impl Default for Config {
    fn default() -> Self {
        Config {
            preset: Preset::Small,
            seed: 1,
            threads: 0,
            sample: SampleConfig::default(),
            sedimentation: SedimentationConfig::default(),
            material: MaterialConfig::default(),
            bonds: BondsConfig::default(),
            compression: CompressionConfig::default(),
            bursts: BurstConfig::default(),
        }
    }
}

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
    /// Shape `k` of Weibull-distributed thresholds: when > 0 each beam's `ε_th` and `Θ_th`
    /// are drawn independently from Weibull distributions of this shape whose scales are the
    /// two thresholds above (as in Carmona et al. 2008, shapes 3 and 10), from the run's seed.
    /// 0 (the default) gives every beam the same thresholds: the paper has only structural
    /// disorder. Dimensionless, 0 or [0.5, 100].
    pub weibull_shape: f64,
    /// Shear-flexibility parameter `Φ` of the beam element, dimensionless, [0, 4]. 0 (the
    /// default) is the Euler–Bernoulli element of model.md §3 (transverse stiffness
    /// `12EI/l³`); `Φ > 0` the Timoshenko element, whose transverse stiffness is
    /// `12EI/((1+Φ)l³)`. 1 gives the paper's own shear force (its Eq. 6, `Q = 3E_bI(Θ_i +
    /// Θ_j)/l²`, half the Euler–Bernoulli `6EI/l²`), and is the Timoshenko value of a
    /// beam of the paper's cross-section between touching equal grains (`Φ = 12EI/(κGSl²)`
    /// ≈ 1.02 with `ν_b = 0.2`). The time step and the beam dashpots keep the Euler–Bernoulli
    /// stiffnesses (the step a bound, the dashpots' damping ratio that of the stiffer element).
    pub shear_flexibility: f64,
}

impl Default for BondsConfig {
    fn default() -> Self {
        BondsConfig {
            max_length_ratio: 1.2,
            breaking: BreakingScope::BendingAlways,
            bending_angle: BendingAngle::Bending,
            strain_threshold: 0.003,
            bending_threshold_deg: 2.0,
            weibull_shape: 0.0,
            shear_flexibility: 0.0,
        }
    }
}

/// Strain-controlled uniaxial compression between clamped layers (paper §III, model.md §6).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct CompressionConfig {
    /// Strain added per time step, `ε̇ Δt`, dimensionless. Default `4.5e-8`, a quarter of the
    /// paper's `1.8e-7`: the paper's value per step is a rate in wave transits only with the
    /// paper's time step, which it does not give (its `t_c = 25 Δt` ≈ the crossing of `D0/2`
    /// says that step is longer than crackle's, i.e. its loading slower in transits), and at
    /// `1.8e-7` the `paper` sample fails in ≈ 400 bursts instead of ≈ 1 800
    /// (docs/model-choices.md).
    pub strain_per_step: f64,
    /// Thickness of each clamped layer in units of `R_max`: grains whose centre lies within
    /// it of the bottom (top) of the sample form the rigid bottom (top) layer. Default 2.
    pub layer_thickness_rmax: f64,
    /// Time step as a fraction of `2/ω_max`, the stability limit of the stiffest beam
    /// channel over its lightest grain (with the `network` step rule, of `2/ω_net`, the bound
    /// on the assembled network's highest frequency). Dimensionless, default 0.1.
    pub dt_fraction: f64,
    /// What `dt_fraction` is a fraction of: `beam` (the default), `2/ω_max` of the fastest
    /// single beam against a fixed other end; or `network`, `2/ω_net` with `ω_net` the
    /// Gershgorin bound on the highest frequency of the assembled bonded network, which sees
    /// a grain held by many beams at once (`crackle timestep` prints both; docs/performance.md,
    /// "A step rule for the whole network").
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
    /// Whether to raise the moment of inertia of the grains whose rotation on a beam would be
    /// faster than the fastest translation of any beam, to the value that makes the two equal
    /// (scaled rotational inertia, a standard DEM device): the time step is then set by the
    /// translational channels, ≈ 1.55× longer on `paper` (`crackle timestep`). It slows only
    /// the spin of the finest grains; every static state is unchanged. Default false (the
    /// fidelity study has not yet shown that the paper's metrics stay within their spread
    /// across seeds with it on).
    pub rotational_inertia_scaling: bool,
    /// Viscoelastic constant `A` of the Hertz contacts (paper Eq. 1) in units of the time
    /// step; a contact oscillating at `ω` has a damping ratio ≈ `A ω / 3`. Default 2.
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
    /// A row of stress_strain.csv every this many steps. Default 20.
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
            strain_per_step: 4.5e-8,
            layer_thickness_rmax: 2.0,
            dt_fraction: crate::engine::DEFAULT_DT_FRACTION,
            dt_rule: crate::engine::DtRule::Beam,
            ramp_transits: 1.0,
            beam_damping_ratio: 0.05,
            beam_damping_rotation: true,
            beam_viscosity_dt: 0.0,
            local_damping: 0.0,
            local_damping_cutoff: 0.0,
            top_layer_slides: false,
            rotational_inertia_scaling: false,
            contact_damping_dt: 2.0,
            tangential_law: TangentialLaw::Spring,
            tangential_viscosity: 0.1,
            rolling_viscosity: 0.1,
            tangential_ratio: 2.0 / 7.0,
            skin_rmin: 2.0,
            stop_stress_fraction: 0.02,
            post_peak_strain: 0.005,
            max_strain: 0.03,
            record_every: 20,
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
    /// `t_c` in time steps. Default 25 (the paper's).
    pub tc_steps: f64,
    /// When > 0, `t_c` is instead this multiple of the time an elastic wave needs to cross
    /// `D0/2` (speed `√(E/ρ_bulk)` with the measured modulus), and `tc_steps` is ignored.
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
            tc_steps: 25.0,
            tc_crossing_fraction: 0.0,
            window: 200,
            strain_bin: 0.0005,
            moving_average: 50,
            powder_grains: 4,
        }
    }
}

/// What the command line may lay over the preset and the config file.
#[derive(Debug, Clone, Default)]
pub struct Overrides {
    /// `--preset`: when absent, the config file's `preset` key, else `small`.
    pub preset: Option<Preset>,
    /// `--seed`.
    pub seed: Option<u64>,
    /// `--threads`.
    pub threads: Option<usize>,
}

impl Config {
    /// Resolves a configuration: command line > config file (TOML text, if any) > preset >
    /// defaults, then validates it. `source` names the file in error messages.
    pub fn resolve(file: Option<(&str, &str)>, cli: &Overrides) -> Result<Config, ConfigError> {
        let table: toml::Table = match file {
            Some((source, text)) => {
                text.parse()
                    .map_err(|e: toml::de::Error| ConfigError::Parse {
                        file: source.to_string(),
                        message: parse_message(&e, text),
                    })?
            }
            None => toml::Table::new(),
        };
        let file_preset = match table.get("preset") {
            Some(v) => Some(v.clone().try_into::<Preset>().map_err(|_| {
                ConfigError::Invalid {
                    param: "preset".into(),
                    value: v.to_string(),
                    allowed: params::param("preset")
                        .expect("preset is a parameter")
                        .allowed_text(),
                }
            })?),
            None => None,
        };
        let preset = cli.preset.or(file_preset).unwrap_or(Preset::Small);
        let source = file.map(|f| f.0).unwrap_or("defaults");
        let (mut config, given) = preset.config().laid_over(source, table)?;
        if let Some(seed) = cli.seed {
            config.seed = seed;
        }
        if let Some(threads) = cli.threads {
            config.threads = threads;
        }
        // A value out of range that the file gave: say which file.
        config
            .validate()
            .map_err(|e| in_file(e, file.map(|_| (source, &given))))?;
        Ok(config)
    }

    /// This configuration with the keys of `table` laid over it, not yet validated, and the
    /// keys given (for naming the file of a value out of range): unknown keys and wrong types
    /// rejected, naming `source`; the preset stays this one's.
    fn laid_over(
        &self,
        source: &str,
        table: toml::Table,
    ) -> Result<(Config, toml::Table), ConfigError> {
        let mut merged = match toml::Value::try_from(self) {
            Ok(toml::Value::Table(t)) => t,
            _ => unreachable!("a Config serialises to a TOML table"),
        };
        check_keys(source, "", &merged, &table)?;
        let given = table.clone();
        merge(&mut merged, table);
        let mut config: Config =
            toml::Value::Table(merged)
                .try_into()
                .map_err(|e: toml::de::Error| ConfigError::Parse {
                    file: source.to_string(),
                    message: one_line(e.message()),
                })?;
        config.preset = self.preset;
        Ok((config, given))
    }

    /// This configuration with the keys of `table` laid over it (unknown keys and wrong types
    /// rejected, naming `source`), validated. The preset stays this one's: a `preset` key in
    /// `table` must name it.
    pub fn with_table(&self, source: &str, table: toml::Table) -> Result<Config, ConfigError> {
        if let Some(v) = table.get("preset")
            && v.as_str() != Some(self.preset.name())
        {
            return Err(ConfigError::Invalid {
                param: "preset".into(),
                value: v.to_string(),
                allowed: format!(
                    "\"{}\" (the preset of the settings laid over)",
                    self.preset.name()
                ),
            });
        }
        let (config, given) = self.laid_over(source, table)?;
        config
            .validate()
            .map_err(|e| in_file(e, Some((source, &given))))?;
        Ok(config)
    }

    /// This configuration (e.g. a run's own `config.toml`) with a TOML file's text and the
    /// command line's seed and threads laid over it, validated.
    pub fn overlay(
        &self,
        file: Option<(&str, &str)>,
        cli: &Overrides,
    ) -> Result<Config, ConfigError> {
        let mut config = match file {
            Some((source, text)) => {
                let table: toml::Table =
                    text.parse()
                        .map_err(|e: toml::de::Error| ConfigError::Parse {
                            file: source.to_string(),
                            message: parse_message(&e, text),
                        })?;
                self.with_table(source, table)?
            }
            None => self.clone(),
        };
        if let Some(seed) = cli.seed {
            config.seed = seed;
        }
        if let Some(threads) = cli.threads {
            config.threads = threads;
        }
        config.validate()?;
        Ok(config)
    }

    /// This configuration with one parameter, named by its dotted key (`bonds.breaking`), set
    /// to `value`: TOML text (`0.5`, `true`, `"elongated"`), or a bare word taken as a string
    /// (`elongated`).
    pub fn with_value(&self, key: &str, value: &str) -> Result<Config, ConfigError> {
        let parsed: toml::Value = match format!("v = {value}").parse::<toml::Table>() {
            Ok(mut t) => t.remove("v").expect("the key just written"),
            Err(_) => toml::Value::String(value.to_string()),
        };
        let mut table = toml::Table::new();
        let parts: Vec<&str> = key.split('.').collect();
        let mut slot = &mut table;
        for part in &parts[..parts.len() - 1] {
            slot = slot
                .entry(part.to_string())
                .or_insert_with(|| toml::Value::Table(toml::Table::new()))
                .as_table_mut()
                .expect("a table just inserted");
        }
        slot.insert(parts[parts.len() - 1].to_string(), parsed);
        self.with_table(&format!("--set {key}={value}"), table)
    }

    /// Checks every value against its allowed values ([`params::PARAMS`]); the error names
    /// the parameter.
    pub fn validate(&self) -> Result<(), ConfigError> {
        // First: a larger seed has no TOML form, and the table reads the TOML form.
        if self.seed > MAX_SEED {
            return Err(ConfigError::Invalid {
                param: "seed".into(),
                value: self.seed.to_string(),
                allowed: params::param("seed")
                    .expect("seed is a parameter")
                    .allowed_text(),
            });
        }
        let table = toml::Table::try_from(self).expect("a Config serialises to TOML");
        params::check(&table)?;
        // Scales that keep a run finite: at most 10⁹ steps to max_strain (strain bins of at
        // least 1e-6 keep their number below 10⁶ within max_strain ≤ 0.5).
        let c = &self.compression;
        if c.max_strain / c.strain_per_step > MAX_STEPS {
            return Err(ConfigError::Invalid {
                param: "compression.strain_per_step".into(),
                value: shown(c.strain_per_step),
                allowed: format!(
                    "≥ compression.max_strain / 1e9 = {:e} (at most 10⁹ steps to max_strain)",
                    c.max_strain / MAX_STEPS
                ),
            });
        }
        Ok(())
    }

    /// Every parameter as a table, one line each: the dotted key, this configuration's value,
    /// the unit and the allowed values (`crackle config --params`).
    pub fn parameter_table(&self) -> String {
        let table = toml::Table::try_from(self).expect("a Config serialises to TOML");
        let rows: Vec<[String; 4]> = params::PARAMS
            .iter()
            .map(|p| {
                let value = params::lookup(&table, p.key)
                    .map(|v| match v {
                        toml::Value::String(s) => s.clone(),
                        v => v.to_string(),
                    })
                    .unwrap_or_default();
                [
                    p.key.to_string(),
                    value,
                    p.unit.to_string(),
                    p.allowed_text(),
                ]
            })
            .collect();
        let width = |i: usize| rows.iter().map(|r| r[i].chars().count()).max().unwrap_or(0);
        let (w0, w1, w2) = (width(0), width(1), width(2));
        let mut out = format!("{:w0$}  {:w1$}  {:w2$}  allowed\n", "key", "value", "unit");
        for [k, v, u, a] in rows {
            out += &format!("{k:w0$}  {v:w1$}  {u:w2$}  {a}\n");
        }
        out
    }

    /// The configuration as TOML text (what `--config` accepts).
    pub fn to_toml(&self) -> String {
        toml::to_string_pretty(self).expect("a Config serialises to TOML")
    }
}

/// The most steps a run may take to `compression.max_strain`.
const MAX_STEPS: f64 = 1e9;

/// Rejects keys of `file` that the configuration does not have, and values whose type differs
/// from the parameter's, naming the full key (`sample.sigma_r`).
fn check_keys(
    source: &str,
    prefix: &str,
    reference: &toml::Table,
    file: &toml::Table,
) -> Result<(), ConfigError> {
    for (key, value) in file {
        let path = format!("{prefix}{key}");
        let Some(expected) = reference.get(key) else {
            let known: Vec<&str> = reference.keys().map(|k| k.as_str()).collect();
            return Err(ConfigError::UnknownKey {
                file: source.to_string(),
                key: path,
                known: known.join(", "),
            });
        };
        match (expected, value) {
            (toml::Value::Table(r), toml::Value::Table(f)) => {
                check_keys(source, &format!("{path}."), r, f)?
            }
            (toml::Value::Float(_), toml::Value::Integer(_)) => {}
            // Every integer parameter is a count, a seed or a number of steps.
            (toml::Value::Integer(_), toml::Value::Integer(v)) if *v < 0 => {
                return Err(ConfigError::WrongType {
                    file: source.to_string(),
                    key: path,
                    expected: "an integer ≥ 0".into(),
                    found: v.to_string(),
                });
            }
            (e, v) if e.type_str() == v.type_str() => {}
            (e, v) => {
                let t = e.type_str();
                let article = if t.starts_with(['a', 'e', 'i', 'o', 'u']) {
                    "an"
                } else {
                    "a"
                };
                return Err(ConfigError::WrongType {
                    file: source.to_string(),
                    key: path,
                    expected: format!("{article} {t}"),
                    found: v.to_string(),
                });
            }
        }
    }
    Ok(())
}

/// Lays `over` onto `base`, key by key, descending into tables.
fn merge(base: &mut toml::Table, over: toml::Table) {
    for (key, value) in over {
        match (base.get_mut(&key), value) {
            (Some(toml::Value::Table(b)), toml::Value::Table(o)) => merge(b, o),
            (_, v) => {
                base.insert(key, v);
            }
        }
    }
}

/// A value as an error message shows it: plain when short, in exponent form when huge or tiny
/// (never a 300-digit echo of `1e300`).
fn shown(v: f64) -> String {
    if v != 0.0 && v.is_finite() && !(1e-4..1e15).contains(&v.abs()) {
        format!("{v:e}")
    } else {
        v.to_string()
    }
}

fn one_line(s: &str) -> String {
    s.split_whitespace().collect::<Vec<_>>().join(" ")
}

/// A TOML parse error of `text` as one line naming the line and what is there (the parser's
/// message alone, e.g. "duplicate key", names neither).
fn parse_message(e: &toml::de::Error, text: &str) -> String {
    let Some(span) = e.span().filter(|s| s.start <= text.len()) else {
        return one_line(e.message());
    };
    let line = text[..span.start].matches('\n').count() + 1;
    let what: String = text
        .get(span.clone())
        .unwrap_or("")
        .split_whitespace()
        .collect::<Vec<_>>()
        .join(" ")
        .chars()
        .take(60)
        .collect();
    if what.is_empty() {
        format!("line {line}: {}", one_line(e.message()))
    } else {
        format!("line {line}: {} (`{what}`)", one_line(e.message()))
    }
}

/// `e`, naming the file `source` when the parameter out of range was set in it (`given`).
fn in_file(e: ConfigError, file: Option<(&str, &toml::Table)>) -> ConfigError {
    match (e, file) {
        (
            ConfigError::Invalid {
                param,
                value,
                allowed,
            },
            Some((source, given)),
        ) if sets(given, &param) => ConfigError::InvalidIn {
            file: source.to_string(),
            param,
            value,
            allowed,
        },
        (e, _) => e,
    }
}

/// Whether the dotted `key` (`material.friction`) is set in `table`.
fn sets(table: &toml::Table, key: &str) -> bool {
    match key.split_once('.') {
        Some((head, rest)) => table
            .get(head)
            .and_then(|v| v.as_table())
            .is_some_and(|t| sets(t, rest)),
        None => table.contains_key(key),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cli_beats_file_beats_preset() {
        let file = "preset = \"paper\"\nseed = 7\n[sample]\nsigma_r = 0.75\n";
        let cli = Overrides {
            preset: None,
            seed: Some(9),
            threads: None,
        };
        let c = Config::resolve(Some(("f.toml", file)), &cli).unwrap();
        assert_eq!(c.preset, Preset::Paper);
        assert_eq!(c.seed, 9);
        assert_eq!(c.sample.sigma_r, 0.75);
        assert_eq!(c.sample.diameter_rmin, PAPER_DIAMETER_RMIN);
        let cli = Overrides {
            preset: Some(Preset::Small),
            ..Default::default()
        };
        let c = Config::resolve(Some(("f.toml", file)), &cli).unwrap();
        assert_eq!(c.sample.diameter_rmin, PAPER_DIAMETER_RMIN / 2.0);
        assert_eq!(c.seed, 7);
    }

    #[test]
    fn every_preset_round_trips_through_toml() {
        for p in [Preset::Small, Preset::Paper, Preset::Million] {
            let c = p.config();
            c.validate().unwrap();
            let back = Config::resolve(Some(("x", &c.to_toml())), &Overrides::default()).unwrap();
            assert_eq!(back, c);
        }
    }
}
