//! The entity paths of a crackle recording, each written once: the telemetry logs to them, the
//! layouts (`blueprint`) show them, `crackle compare` (`compare`, `read`) reads them back.
//! docs/telemetry.md says what each holds and when it is logged.

/// Grain centres with their radii.
pub const PARTICLES: &str = "/sample/particles";
/// Midpoints of the broken beams, each step's at its step (the layout keeps all up to the
/// time cursor).
pub const BREAKS: &str = "/sample/breaks";
/// Every closed burst's centre.
pub const BURST_CENTRES: &str = "/sample/burst_centres";

/// σ, MPa.
pub const STRESS: &str = "/curves/stress_mpa";
/// The implicit quasi-static line, MPa.
pub const IMPLICIT_STRESS: &str = "/curves/implicit_stress_mpa";
/// σ/σ_c of every row, sent at the end (the peak is known then).
pub const STRESS_OVER_PEAK: &str = "/curves/final/stress_over_peak";
/// Fraction of beams broken.
pub const DAMAGE: &str = "/curves/damage";
/// ε.
pub const STRAIN: &str = "/curves/strain";
/// Kinetic energy of the free grains, J.
pub const KINETIC_ENERGY: &str = "/curves/kinetic_energy_j";
/// Fig. 3's markers (`MARKERS/first_break`, `/yield`, `/peak`).
pub const MARKERS: &str = "/curves/markers";

/// Each burst's size as it closes (live).
pub const BURST_SIZE: &str = "/bursts/size";
/// The moving average of the live sizes.
pub const MOVING_AVERAGE_SIZE: &str = "/bursts/moving_average_size";
/// The burst table's sizes, sent at the end.
pub const FINAL_SIZE: &str = "/bursts/final/size";
/// The burst table's energies, J.
pub const FINAL_ENERGY: &str = "/bursts/final/energy_j";
/// The burst table's durations, s.
pub const FINAL_DURATION: &str = "/bursts/final/duration_s";
/// Fig. 9b: the positions of the bursts of Δ > 5.
pub const BURST_POSITIONS: &str = "/bursts/final/positions";

/// ξ per window (live).
pub const XI_WINDOW: &str = "/stats/xi_window";
/// b per window (live).
pub const B_WINDOW: &str = "/stats/b_window";
/// ⟨Δr⟩/D0 per window.
pub const MEAN_DISTANCE: &str = "/stats/mean_distance_d0";
/// ⟨t_w⟩ per window, s.
pub const MEAN_WAITING_TIME: &str = "/stats/mean_waiting_time_s";
/// D2 per window.
pub const D2_WINDOW: &str = "/stats/d2_window";
/// C(r) of the latest window.
pub const CORRELATION: &str = "/stats/correlation_integral";
/// ξ of all events.
pub const XI_ALL: &str = "/stats/xi_all";
/// ξ per window with the pooled cutoff, at the end.
pub const FINAL_XI_WINDOW: &str = "/stats/final/xi_window";
/// b per window with the pooled cutoff, at the end.
pub const FINAL_B_WINDOW: &str = "/stats/final/b_window";
/// Fig. 8: ξ per strain bin, at the end.
pub const FINAL_XI_STRAIN_BIN: &str = "/stats/final/xi_strain_bin";
/// Fig. 8: ξ of all events as a line across the windows, at the end.
pub const XI_ALL_LINE: &str = "/stats/final/xi_all_line";
/// Fig. 7: p(Δ) per window, at the end.
pub const SIZE_DISTRIBUTION: &str = "/stats/final/size_distribution";

/// The implicit displacement field of the elastic check.
pub const IMPLICIT_DISPLACEMENT: &str = "/elastic_check/implicit_displacement";
/// The explicit displacement field of the elastic check.
pub const EXPLICIT_DISPLACEMENT: &str = "/elastic_check/explicit_displacement";

/// Notable moments as text.
pub const LOG: &str = "/log";

/// Fig. 4: the grains at their initial positions coloured by fragment size.
pub const REASSEMBLED: &str = "/fragments/reassembled";
/// Fig. 4: the two residues (`RESIDUES/largest`, `RESIDUES/second`).
pub const RESIDUES: &str = "/fragments/residues";
/// Fig. 5: fragments per logarithmic mass bin.
pub const MASS_DISTRIBUTION: &str = "/fragments/mass_distribution";

/// The run's key numbers, the last entity a run logs: a recording without it was cut short.
pub const SUMMARY: &str = "/summary";

/// The sample as it deforms: grains, breaks, burst centres.
pub const SAMPLE: &str = "/sample";
/// The end state: fragments and residues.
pub const FRAGMENTS: &str = "/fragments";
/// The elastic check's displacement fields.
pub const ELASTIC_CHECK: &str = "/elastic_check";
/// The bursts: their sizes (time series) and, at the end, their positions (3D).
pub const BURSTS: &str = "/bursts";

/// The roots of the 3D scenes. Positions and radii are logged in metres; the telemetry gives
/// each root a static scale of 1 000, so that the views show millimetres. The viewer frames its
/// 3D views and clips them near the eye in scene units suited to scenes of metres: a sample of
/// a few millimetres (the `paper` one, 4.4 mm across) is framed, but a sub-millimetre one (the
/// CI run's, 0.4 mm) opened as a dot, and an eye placed near it saw nothing. In millimetres
/// every sample crackle builds is framed.
pub const SCENE_ROOTS: [&str; 4] = [SAMPLE, FRAGMENTS, ELASTIC_CHECK, BURSTS];

/// `path` and everything under it, as a view's contents.
pub fn and_below(path: &str) -> String {
    format!("{path}/**")
}
