//! The implicit quasi-static solution of the clamped beam network (model.md §9) against
//! hand-solvable cases:
//! - one beam between the clamped layers along the load axis: reaction `k δ`;
//! - one beam across it (clamped–guided): reaction `12 E I δ / l³`, both ends bent by the
//!   chord rotation `δ/l`;
//! - one inclined beam that the loading stretches and bends: the predicted first break is
//!   where `(δ sin α/(l ε_th))² + δ cos α/(l Θ_th) = 1`;
//! - a straight chain of n equal beams along the axis: reaction `k δ / n`, displacements
//!   linear in height;
//! - the same chain across the axis (a clamped–guided beam of length `L = n l` under end
//!   displacement): reaction `12 E I δ / L³` and deflection `w(ξ) = −δ (3ξ² − 2ξ³)` at the
//!   nodes, exact for cubic Euler–Bernoulli elements under nodal loads;
//! - a cluster bonded to neither layer is reported as the cause of a singular matrix;
//! - the paper's beam read literally (`Φ = 1`, `ρ = 0`): a chain of two beams along the axis
//!   with a grain hanging sideways from its middle by one beam — a mechanism, free to move
//!   sideways while turning — still solves, to the chain's `k δ / 2`, the hanging beam
//!   unstrained; and one beam across the axis reacts with `12 E I δ / ((1 + Φ) l³)`;
//! - one inclined beam between layers that slide sideways (frictionless platens, or a top
//!   layer on a lateral bearing): the top end slides until the force on it is vertical, so
//!   the beam's compliance is `cos²α/k + sin²α/(12 E I/l³)`;
//! - on a sedimented sample: every free grain in equilibrium (`K u = 0` at free DOFs) and
//!   Clapeyron's theorem `½ uᵀ K u = ½ F δ` to round-off; between frictionless platens the
//!   layer grains too are in sideways equilibrium, and the energy is at most the clamped
//!   one's (fewer constraints, the same prescribed shortening);
//! - the inclined beam under a top layer that turns as one rigid body: pinned at its top,
//!   `F = δ (k cos²α + k_t sin²α)` with `k_t = 3 E I / l³`, the end turned by `3 δ sin α /
//!   (2 l)`; sliding too, the series compliance with that `k_t`.

use crate::common;

use crackle::bonds::beam::{BreakThresholds, stiffness_matrix};
use crackle::bonds::network::BeamNetwork;
use crackle::compression::Role;
use crackle::implicit::{
    Layers, Sideways, assembled_section, predicted_first_break, solve_clamped, solve_layers,
};
use nalgebra::{SVector, Vector3};

const E: f64 = 6.0e10;
const NU: f64 = 0.2;
const R: f64 = 1.0e-4;

/// A straight chain of `n` beams of length `l` from the origin along `dir`: grain 0 in the
/// bottom layer, grain n in the top one.
fn chain(n: usize, l: f64, dir: Vector3<f64>) -> (BeamNetwork, Vec<Vector3<f64>>, Vec<Role>) {
    let pos: Vec<Vector3<f64>> = (0..=n).map(|i| dir * (i as f64 * l)).collect();
    let radii = vec![R; n + 1];
    let edges: Vec<(u32, u32)> = (0..n as u32).map(|i| (i, i + 1)).collect();
    let net = BeamNetwork::from_edges(&pos, &radii, &edges, E, NU);
    let mut roles = vec![Role::Free; n + 1];
    roles[0] = Role::Bottom;
    roles[n] = Role::Top;
    (net, pos, roles)
}

fn rel(a: f64, b: f64) -> f64 {
    (a - b).abs() / b.abs()
}

#[test]
fn single_axial_beam_reacts_with_its_spring_constant() {
    let l = 2.0 * R;
    let (net, pos, roles) = chain(1, l, Vector3::z());
    let (h, d, strain) = (1.0e-3, 5.0e-4, 1.0e-4);
    let sol = solve_clamped(&net, &pos, &roles, h, d, strain).unwrap();
    let k = net.section(0).axial_stiffness();
    assert_eq!(sol.dofs, 0);
    // Answer: F = k δ, δ = ε H.
    assert!(
        rel(sol.reaction_n, k * strain * h) < 1e-12,
        "{}",
        sol.reaction_n
    );
    let area = 0.25 * std::f64::consts::PI * d * d;
    assert!(rel(sol.modulus_pa, k * h / area) < 1e-12);
    // Compressed: a beam that shortens can never break.
    assert!(predicted_first_break(&net, &pos, &sol, &BreakThresholds::default()).is_none());
}

#[test]
fn single_transverse_beam_bends_as_clamped_guided() {
    let l = 2.0 * R;
    let (net, pos, roles) = chain(1, l, Vector3::x());
    let (h, strain) = (1.0e-3, 1.0e-5);
    let sol = solve_clamped(&net, &pos, &roles, h, 5.0e-4, strain).unwrap();
    let s = &net.section(0);
    let ei = s.youngs * s.inertia;
    let delta = strain * h;
    assert!(rel(sol.reaction_n, 12.0 * ei * delta / l.powi(3)) < 1e-12);
}

#[test]
fn inclined_beam_break_is_predicted_from_both_terms() {
    // The top grain sits below and beside the bottom one, so pushing it down stretches the
    // beam by δ sin α and turns its chord by δ cos α / l against the clamped ends.
    let (l, alpha) = (2.0 * R, 30f64.to_radians());
    let (net, pos, roles) = chain(1, l, Vector3::new(alpha.cos(), 0.0, -alpha.sin()));
    let (h, strain) = (1.0e-3, 1.0e-6);
    let sol = solve_clamped(&net, &pos, &roles, h, 5.0e-4, strain).unwrap();
    let th = BreakThresholds::default();
    let (s_break, beam) = predicted_first_break(&net, &pos, &sol, &th).unwrap();
    assert_eq!(beam, 0);
    let delta = s_break * h;
    // Answer: (δ sin α / (l ε_th))² + δ cos α / (l Θ_th) = 1 at the predicted strain.
    let criterion =
        (delta * alpha.sin() / (l * th.strain)).powi(2) + delta * alpha.cos() / (l * th.angle);
    assert!((criterion - 1.0).abs() < 1e-9, "criterion {criterion}");
}

/// The leaning beam of the tests of layers that slide or turn: one beam of length `l = 2R` at
/// `α = 35°` to the load axis (leaning towards +x) from the bottom layer to the top one, pushed
/// to `ε = 10⁻⁶` of a sample `h = 1` mm high; with its axial stiffness `k` and bending
/// stiffness `E I`: `(net, positions, roles, l, α, h, ε, k, E I)`.
type Leaning = (
    BeamNetwork,
    Vec<Vector3<f64>>,
    Vec<Role>,
    f64,
    f64,
    f64,
    f64,
    f64,
    f64,
);

fn leaning() -> Leaning {
    let (l, alpha) = (2.0 * R, 35f64.to_radians());
    let (net, pos, roles) = chain(1, l, Vector3::new(alpha.sin(), 0.0, alpha.cos()));
    let s = net.section(0);
    let (k, ei) = (s.axial_stiffness(), s.youngs * s.inertia);
    (net, pos, roles, l, alpha, 1.0e-3, 1.0e-6, k, ei)
}

/// A beam at `α` to the load axis from the bottom layer to the top one, whose top end slides
/// sideways (on its own, or with its layer): pushed down by `δ`, the end moves sideways until
/// the force on it is vertical. A vertical force `F` stretches the beam by `F cos α / k` and
/// deflects it (clamped–guided: neither end turns) by `F sin α / k_t`, `k_t = 12 E I / l³`,
/// which together move the end down by `F (cos²α/k + sin²α/k_t)`. Clamped, the same beam is
/// stiffer.
#[test]
fn inclined_beam_between_sliding_layers_reacts_with_its_series_compliance() {
    let (net, pos, roles, l, alpha, h, strain, k, ei) = leaning();
    let kt = 12.0 * ei / l.powi(3);
    let compliance = alpha.cos().powi(2) / k + alpha.sin().powi(2) / kt;
    let delta = strain * h;
    for sideways in [Sideways::Grains, Sideways::TopLayer] {
        let layers = Layers {
            roles: &roles,
            sideways,
            masses: None,
        };
        let sol = solve_layers(&net, &pos, &layers, h, 5.0e-4, strain).unwrap();
        assert_eq!(
            sol.dofs, 2,
            "{sideways:?}: the top grain's two sideways unknowns"
        );
        assert!(
            rel(sol.reaction_n, delta / compliance) < 1e-9,
            "{sideways:?}: reaction {} N, the series compliance gives {} N",
            sol.reaction_n,
            delta / compliance
        );
        // The end slid along the beam's lean (+x), by the vertical force's lateral give.
        let slide = delta / compliance * alpha.sin() * alpha.cos() * (1.0 / kt - 1.0 / k);
        assert!(rel(sol.displacement[1].x, slide) < 1e-9, "{sideways:?}");
        assert!(sol.displacement[1].y.abs() < 1e-12 * slide.abs());
    }
    let clamped = solve_clamped(&net, &pos, &roles, h, 5.0e-4, strain).unwrap();
    assert!(clamped.reaction_n > 1.01 * delta / compliance);
}

/// The same beam whose top end belongs to a top layer that turns as one rigid body
/// (`compression.top_layer_tilts`; here the layer is the one grain, its centre of mass the
/// beam's end). The end is pinned: pushed down by `δ`, the beam is stretched by `δ cos α` and
/// deflected across by `δ sin α` against the propped cantilever's `k_t = 3 E I / l³`, so
/// `F = δ (k cos²α + k_t sin²α)`, and the end turns by `3 δ sin α / (2 l)`. If the layer
/// slides too, the end moves on until the force is vertical: the series compliance with that
/// `k_t`.
#[test]
fn inclined_beam_under_a_turning_top_layer_is_pinned_at_its_top() {
    let (net, pos, roles, l, alpha, h, strain, k, ei) = leaning();
    let kt = 3.0 * ei / l.powi(3);
    let delta = strain * h;
    let (c, sn) = (alpha.cos(), alpha.sin());
    let solve = |slides| {
        let layers = Layers {
            roles: &roles,
            sideways: Sideways::TopBody { slides },
            masses: None,
        };
        solve_layers(&net, &pos, &layers, h, 5.0e-4, strain).unwrap()
    };
    let pinned = solve(false);
    assert_eq!(pinned.dofs, 3, "the layer's three rotations");
    let force = delta * (k * c * c + kt * sn * sn);
    assert!(
        rel(pinned.reaction_n, force) < 1e-9,
        "reaction {} N, the pinned beam gives {force} N",
        pinned.reaction_n
    );
    // Pushed down, the leaning beam's end is carried across its axis towards −x along the
    // beam's normal; it turns about y to follow, by 3/2 of the chord's rotation.
    let turn = 1.5 * delta * sn / l;
    assert!(
        rel(pinned.rotation[1].y.abs(), turn) < 1e-9,
        "{:?}",
        pinned.rotation[1]
    );
    assert!(pinned.rotation[1].x.abs() < 1e-12 * turn && pinned.rotation[1].z.abs() < 1e-12 * turn);
    // The centre of the layer (the grain) stays on its vertical line.
    assert!(pinned.displacement[1].x.abs() < 1e-12 * delta);
    let sliding = solve(true);
    assert_eq!(sliding.dofs, 5);
    let compliance = c * c / k + sn * sn / kt;
    assert!(
        rel(sliding.reaction_n, delta / compliance) < 1e-9,
        "reaction {} N, the series compliance gives {} N",
        sliding.reaction_n,
        delta / compliance
    );
    let slide = delta / compliance * sn * c * (1.0 / kt - 1.0 / k);
    assert!(rel(sliding.displacement[1].x, slide) < 1e-9);
    // A pinned end is softer than a clamped one, and sliding softer again.
    let clamped = solve_clamped(&net, &pos, &roles, h, 5.0e-4, strain).unwrap();
    assert!(clamped.reaction_n > 1.01 * pinned.reaction_n);
    assert!(pinned.reaction_n > 1.01 * sliding.reaction_n);
}

/// The predicted first break reads the end angle as the dynamics does: a solution whose only
/// deformation is a twist `φ = w s` of one beam (the other end still, `s` the solution's
/// strain) breaks it, with `bending_angle = "with_twist"`, when the half-twist at each end
/// reaches `Θ_th`, at the strain `2 Θ_th / w`; the default reading sees nothing that can
/// break.
#[test]
fn predicted_first_break_counts_the_twist_when_asked() {
    use crackle::bonds::beam::BendingAngle;
    let l = 2.0 * R;
    let axis = Vector3::new(0.6, 0.0, 0.8);
    let (net, pos, roles) = chain(1, l, axis);
    let strain = 1.0e-6;
    let mut sol = solve_clamped(&net, &pos, &roles, 1.0e-3, 5.0e-4, strain).unwrap();
    let rate = 3.0;
    sol.displacement
        .iter_mut()
        .for_each(|d| *d = Vector3::zeros());
    sol.rotation.iter_mut().for_each(|w| *w = Vector3::zeros());
    sol.rotation[1] = axis * (rate * strain);
    let th = |bending_angle| BreakThresholds {
        bending_angle,
        ..BreakThresholds::default()
    };
    assert!(predicted_first_break(&net, &pos, &sol, &th(BendingAngle::Bending)).is_none());
    let t = th(BendingAngle::WithTwist);
    let (s_break, beam) = predicted_first_break(&net, &pos, &sol, &t).unwrap();
    assert_eq!(beam, 0);
    assert!(
        (s_break * rate / (2.0 * t.angle) - 1.0).abs() < 1e-12,
        "with_twist at {s_break}"
    );
}

/// A beam that the loading shortens and turns: pushing the top grain (above and beside the
/// bottom one) down by δ shortens the beam by δ sin α and turns its chord by δ cos α / l.
/// Only elongated beams breaking, it never breaks; with the bending term for every beam it
/// breaks when `δ cos α / (l Θ_th) = 1`; with both terms for every beam when
/// `(δ sin α / (l ε_th))² + δ cos α / (l Θ_th) = 1`; with the bending term for every beam and
/// `compression_strengthening = κ` when `δ cos α / l = Θ_th (1 + κ δ sin α / (l ε_th))`, or
/// never once `κ sin α / ε_th` exceeds `cos α / Θ_th`.
#[test]
fn compressed_inclined_beam_break_by_scope() {
    use crackle::bonds::beam::BreakingScope;
    let (l, alpha) = (2.0 * R, 30f64.to_radians());
    let (net, pos, roles) = chain(1, l, Vector3::new(alpha.cos(), 0.0, alpha.sin()));
    let (h, strain) = (1.0e-3, 1.0e-6);
    let sol = solve_clamped(&net, &pos, &roles, h, 5.0e-4, strain).unwrap();
    let th = |scope| BreakThresholds {
        scope,
        ..BreakThresholds::default()
    };
    assert!(predicted_first_break(&net, &pos, &sol, &th(BreakingScope::Elongated)).is_none());
    let t = th(BreakingScope::BendingAlways);
    let (s_break, beam) = predicted_first_break(&net, &pos, &sol, &t).unwrap();
    assert_eq!(beam, 0);
    let delta = s_break * h;
    assert!(
        (delta * alpha.cos() / (l * t.angle) - 1.0).abs() < 1e-9,
        "bending_always at {s_break}"
    );
    let t = th(BreakingScope::AnyStrain);
    let (s_break, _) = predicted_first_break(&net, &pos, &sol, &t).unwrap();
    let delta = s_break * h;
    let criterion =
        (delta * alpha.sin() / (l * t.strain)).powi(2) + delta * alpha.cos() / (l * t.angle);
    assert!(
        (criterion - 1.0).abs() < 1e-9,
        "any_strain criterion {criterion}"
    );
    // `signed`: `−(δ sin α / (l ε_th))² + δ cos α / (l Θ_th)` peaks at
    // `(ε_th cos α / (2 Θ_th sin α))²` = 0.0055 below 1 at 30°: the compression outgrows the
    // bending and the beam never breaks. At 1° the peak is ≈ 18.5 and it breaks at the
    // smaller root.
    let t = th(BreakingScope::Signed);
    assert!(predicted_first_break(&net, &pos, &sol, &t).is_none());
    let flat = 1f64.to_radians();
    let (net, pos, roles) = chain(1, l, Vector3::new(flat.cos(), 0.0, flat.sin()));
    let sol = solve_clamped(&net, &pos, &roles, h, 5.0e-4, strain).unwrap();
    let (s_signed, _) = predicted_first_break(&net, &pos, &sol, &t).unwrap();
    let delta = s_signed * h;
    let criterion =
        -(delta * flat.sin() / (l * t.strain)).powi(2) + delta * flat.cos() / (l * t.angle);
    assert!(
        (criterion - 1.0).abs() < 1e-9,
        "signed criterion {criterion}"
    );
    let t = th(BreakingScope::BendingAlways);
    let (s_bending, _) = predicted_first_break(&net, &pos, &sol, &t).unwrap();
    assert!(s_signed > s_bending, "compression must delay the break");
    // `compression_strengthening = κ` (with `bending_always`): the threshold grows with the
    // shortening, `δ cos α / l = Θ_th (1 + κ δ sin α / (l ε_th))`, at 30° again.
    let (net, pos, roles) = chain(1, l, Vector3::new(alpha.cos(), 0.0, alpha.sin()));
    let sol = solve_clamped(&net, &pos, &roles, h, 5.0e-4, strain).unwrap();
    let kappa = 0.05;
    let t = BreakThresholds {
        compression_strengthening: kappa,
        ..th(BreakingScope::BendingAlways)
    };
    let (s_kappa, _) = predicted_first_break(&net, &pos, &sol, &t).unwrap();
    let delta = s_kappa * h;
    let criterion =
        delta * alpha.cos() / (l * t.angle * (1.0 + kappa * delta * alpha.sin() / (l * t.strain)));
    assert!(
        (criterion - 1.0).abs() < 1e-9,
        "strengthened criterion {criterion}"
    );
    let plain = predicted_first_break(&net, &pos, &sol, &th(BreakingScope::BendingAlways));
    assert!(
        s_kappa > plain.unwrap().0,
        "compression must delay the break"
    );
    // So strong that the threshold outgrows the bend (κ sin α / ε_th > cos α / Θ_th): never.
    let t = BreakThresholds {
        compression_strengthening: 1.0,
        ..th(BreakingScope::BendingAlways)
    };
    assert!(predicted_first_break(&net, &pos, &sol, &t).is_none());
}

#[test]
fn axial_chain_is_springs_in_series() {
    let (n, l) = (5, 2.0 * R);
    let (net, pos, roles) = chain(n, l, Vector3::z());
    let (h, strain) = (n as f64 * l, 1.0e-4);
    let sol = solve_clamped(&net, &pos, &roles, h, 5.0e-4, strain).unwrap();
    assert_eq!(sol.dofs, 6 * (n - 1));
    let k = net.section(0).axial_stiffness();
    let delta = strain * h;
    assert!(rel(sol.reaction_n, k * delta / n as f64) < 1e-10);
    for (i, u) in sol.displacement.iter().enumerate() {
        let want = -delta * i as f64 / n as f64;
        assert!(
            (u.z - want).abs() < 1e-10 * delta,
            "grain {i}: {} vs {want}",
            u.z
        );
        assert!(u.x.abs() + u.y.abs() < 1e-10 * delta);
    }
    // Clapeyron: the stored energy is half the work of the reaction.
    assert!(rel(sol.energy_j, 0.5 * sol.reaction_n * delta) < 1e-10);
}

#[test]
fn transverse_chain_is_a_clamped_guided_beam() {
    let (n, l) = (8, 2.0 * R);
    let (net, pos, roles) = chain(n, l, Vector3::x());
    let (h, strain) = (1.0e-3, 1.0e-5);
    let sol = solve_clamped(&net, &pos, &roles, h, 5.0e-4, strain).unwrap();
    let s = &net.section(0);
    let ei = s.youngs * s.inertia;
    let big_l = n as f64 * l;
    let delta = strain * h;
    assert!(rel(sol.reaction_n, 12.0 * ei * delta / big_l.powi(3)) < 1e-9);
    for i in 1..n {
        let xi = i as f64 / n as f64;
        let w = -delta * (3.0 * xi * xi - 2.0 * xi.powi(3));
        let slope = -delta * (6.0 * xi - 6.0 * xi * xi) / big_l;
        let (u, t) = (sol.displacement[i], sol.rotation[i]);
        assert!(
            (u.z - w).abs() < 1e-9 * delta,
            "grain {i}: w {} vs {w}",
            u.z
        );
        // A rotation θ_y turns the x axis towards −z: θ_y = −dw/dx.
        assert!(
            (t.y + slope).abs() < 1e-9 * delta / big_l,
            "grain {i}: θ {}",
            t.y
        );
    }
}

#[test]
fn floating_cluster_is_named_as_the_cause() {
    let l = 2.0 * R;
    let pos: Vec<Vector3<f64>> = (0..5).map(|i| Vector3::z() * (i as f64 * l)).collect();
    let radii = vec![R; 5];
    // 0–1–2 reaches both layers; 3–4 hang together bonded to nothing else.
    let net = BeamNetwork::from_edges(&pos, &radii, &[(0, 1), (1, 2), (3, 4)], E, NU);
    let roles = [Role::Bottom, Role::Free, Role::Top, Role::Free, Role::Free];
    let err = solve_clamped(&net, &pos, &roles, 1e-3, 5e-4, 1e-4).unwrap_err();
    let text = err.to_string();
    assert!(text.contains("2 grains in 1 clusters"), "{text}");
    assert!(err.is_bad_input());
}

#[test]
fn sample_network_is_in_equilibrium_and_stores_the_reaction_work() {
    let (packing, _, config) = common::small();
    let clamped = network_in_equilibrium(packing, config);
    // Between frictionless platens the layers' grains are in sideways equilibrium too, and the
    // clamped solution is one of the fields that meet the platens' fewer constraints: the
    // energy (and with it the reaction) is at most the clamped one's, and each bonded cluster
    // keeps its centre of mass.
    let mut frictionless = config.clone();
    frictionless.compression.frictionless_platens = true;
    let sliding = network_in_equilibrium(packing, &frictionless);
    assert!(
        sliding.energy_j < clamped.energy_j,
        "frictionless {} J, clamped {} J",
        sliding.energy_j,
        clamped.energy_j
    );
    let c = crackle::experiment::prepare(packing, &frictionless).unwrap();
    let mass = &c.engine.bodies().mass;
    let (moment, total) = (0..packing.len())
        .filter(|&i| sliding.unknown[i] || c.roles[i] != Role::Free)
        .fold((Vector3::zeros(), 0.0), |(p, m), i| {
            (p + mass[i] * sliding.displacement[i], m + mass[i])
        });
    let scale = sliding
        .displacement
        .iter()
        .map(|u| u.xy().norm())
        .fold(0.0, f64::max);
    assert!(
        (moment.xy() / total).norm() < 1e-9 * scale,
        "the centre of mass moved sideways by {:?} (largest sideways displacement {scale})",
        moment.xy() / total
    );
}

/// The checks of [`sample_network_is_in_equilibrium_and_stores_the_reaction_work`] on one
/// configuration; returns the solution.
fn network_in_equilibrium(
    packing: &crackle::sample::Packing,
    config: &crackle::Config,
) -> crackle::implicit::ElasticSolution {
    let c = crackle::experiment::prepare(packing, config).unwrap();
    let strain = 1.0e-4;
    let sol = crackle::implicit::solve_compression(&c, strain).unwrap();
    let net = &c.engine.net();
    let n = packing.len();
    assert!(sol.dofs > 0 && sol.dofs <= 6 * n);
    // Residual force and torque on every grain: Σ over its beams of K_e u_e.
    let mut residual = vec![SVector::<f64, 6>::zeros(); n];
    let mut scale_f = 0.0f64;
    // Beam b's (i, j, K_e, u_e) for grain displacements `disp` and rotations `rot`, with the
    // single-curvature stiffness the check assembles (at least its floor: the paper's beam,
    // `ρ = 0`, leaves a grain hanging by one beam free to move while turning).
    let element =
        |b: usize, disp: &dyn Fn(usize) -> Vector3<f64>, rot: &dyn Fn(usize) -> Vector3<f64>| {
            let (i, j) = (net.a[b] as usize, net.b[b] as usize);
            let axis = (c.initial_positions[j] - c.initial_positions[i]).normalize();
            let mut u = SVector::<f64, 12>::zeros();
            u.fixed_rows_mut::<3>(0).copy_from(&disp(i));
            u.fixed_rows_mut::<3>(3).copy_from(&rot(i));
            u.fixed_rows_mut::<3>(6).copy_from(&disp(j));
            u.fixed_rows_mut::<3>(9).copy_from(&rot(j));
            (i, j, stiffness_matrix(&assembled_section(net, b), &axis), u)
        };
    for b in 0..net.len() {
        let (i, j, ke, u) = element(b, &|g| sol.displacement[g], &|g| sol.rotation[g]);
        let f = ke * u;
        residual[i] += f.fixed_rows::<6>(0);
        residual[j] += f.fixed_rows::<6>(6);
        scale_f = scale_f.max(f.fixed_rows::<3>(0).norm());
    }
    let l_mean = net.l0.iter().sum::<f64>() / net.len() as f64;
    for i in (0..n).filter(|&i| sol.unknown[i]) {
        let r = residual[i];
        assert!(
            r.fixed_rows::<3>(0).norm() < 1e-8 * scale_f
                && r.fixed_rows::<3>(3).norm() < 1e-8 * scale_f * l_mean,
            "grain {i} not in equilibrium: {r:?} (largest beam force {scale_f})"
        );
    }
    if config.compression.frictionless_platens {
        // Every layer grain but one a cluster slides freely: the sideways forces on them
        // vanish, and with them their sum over each cluster, the held grain's included.
        let layer: Vec<usize> = (0..n).filter(|&i| c.roles[i] != Role::Free).collect();
        let net_sideways = layer
            .iter()
            .fold(Vector3::zeros(), |a, &i| a + residual[i].fixed_rows::<3>(0));
        let stuck = layer
            .iter()
            .filter(|&&i| residual[i].fixed_rows::<2>(0).norm() > 1e-8 * scale_f)
            .count();
        assert!(
            net_sideways.xy().norm() < 1e-8 * scale_f && stuck <= 1,
            "layers: net sideways force {:?}, {stuck} grains not in equilibrium",
            net_sideways.xy()
        );
    }
    let delta = strain * c.height_m;
    assert!(rel(sol.energy_j, 0.5 * sol.reaction_n * delta) < 1e-8);
    // Minimum potential energy: among the displacement fields that meet the same clamps (the
    // bottom layer still, the top one moved down by δ, no grain turned), the solution stores
    // the least. A uniaxial field, `u_z` linear in height between the layers, is one such
    // field: an upper bound on the solution's energy that a wrong assembly or a wrong
    // boundary condition would break, and one it should not meet (the grains relax).
    let z = |i: usize| c.initial_positions[i].z;
    let top_of_bottom = (0..n)
        .filter(|&i| c.roles[i] == Role::Bottom)
        .map(z)
        .fold(f64::MIN, f64::max);
    let bottom_of_top = (0..n)
        .filter(|&i| c.roles[i] == Role::Top)
        .map(z)
        .fold(f64::MAX, f64::min);
    let trial = |i: usize| -> Vector3<f64> {
        let t = match c.roles[i] {
            Role::Bottom => 0.0,
            Role::Top => 1.0,
            Role::Free => {
                ((z(i) - top_of_bottom) / (bottom_of_top - top_of_bottom)).clamp(0.0, 1.0)
            }
        };
        Vector3::new(0.0, 0.0, -delta * t)
    };
    let mut trial_energy = 0.0;
    for b in 0..net.len() {
        let (_, _, ke, u) = element(b, &trial, &|_| Vector3::zeros());
        trial_energy += 0.5 * u.dot(&(ke * u));
    }
    assert!(
        sol.energy_j <= trial_energy * (1.0 + 1e-9) && sol.energy_j < 0.99 * trial_energy,
        "solution {} J against the uniaxial field's {trial_energy} J",
        sol.energy_j
    );
    // Linear: twice the strain, twice the reaction.
    let twice = crackle::implicit::solve_compression(&c, 2.0 * strain).unwrap();
    assert!(rel(twice.reaction_n, 2.0 * sol.reaction_n) < 1e-9);
    sol
}

/// The quasi-static limit of the explicit dynamics is the implicit solution: on a small
/// sample at the paper's strain rate, the explicit modulus (fitted from the end of the ramp
/// to the first break), the displacement field at half the predicted first-break strain,
/// and the first break itself agree with the implicit ones within the tolerances of
/// model.md §9's check (2 %, 5 %, 10 %).
#[test]
fn explicit_run_converges_to_the_implicit_solution() {
    explicit_matches_implicit("");
}

/// The same with the shear-flexible element of the paper's Eq. 6 (`bonds.shear_flexibility =
/// 1`): the dynamics and the implicit check's stiffness matrix are one element.
#[test]
fn shear_flexible_run_converges_to_the_implicit_solution() {
    explicit_matches_implicit("[bonds]\nshear_flexibility = 1.0\n");
}

/// The same with the paper's Eqs. 6–7 read literally (`shear_flexibility = 1`,
/// `uniform_bending = 0`: no stiffness in single curvature).
#[test]
fn literal_paper_beam_run_converges_to_the_implicit_solution() {
    explicit_matches_implicit("[bonds]\nshear_flexibility = 1.0\nuniform_bending = 0.0\n");
}

/// The same between frictionless platens: the explicit run's layer grains slide by Newton's
/// law, the implicit solution's are in sideways equilibrium.
#[test]
fn frictionless_run_converges_to_the_implicit_solution() {
    explicit_matches_implicit("[compression]\nfrictionless_platens = true\n");
}

/// The same under a top layer that turns and slides as one rigid body: Euler's equations in
/// the dynamics, equilibrium of force and moment in the implicit solution.
#[test]
fn turning_top_layer_run_converges_to_the_implicit_solution() {
    explicit_matches_implicit("[compression]\ntop_layer_tilts = true\ntop_layer_slides = true\n");
}

fn explicit_matches_implicit(extra: &str) {
    let text = format!("{}{extra}", tiny!("preset = \"small\"\n", ""));
    let config = crackle::Config::resolve(Some(("tiny.toml", &text)), &Default::default()).unwrap();
    let (packing, _) = crackle::sample::sediment(&config, &mut crackle::progress::Silent);
    let mut c = crackle::experiment::prepare(&packing, &config).unwrap();
    let implicit = crackle::implicit::ImplicitCheck::new(&c, 0.5).unwrap();
    let mut inner = crackle::compression::NoObserver;
    let mut probe = crackle::implicit::ExplicitProbe::new(&mut inner, implicit.check_strain, true);
    let record = c.run(&mut crackle::progress::Silent, &mut probe).unwrap();
    let check = implicit.compare(&c, &record.curve, &probe);
    assert!(check.modulus_rel_diff < 0.02, "{check:?}");
    assert!(check.displacement_rel_l2 < 0.05, "{check:?}");
    assert!(check.first_break_rel_diff.abs() < 0.10, "{check:?}");
}

/// A ring of six free grains at mid-height, each joined by one beam to a bottom-layer grain
/// on the axis below and one to a top-layer grain above, the beams at `α = 30°` to the axis.
/// By the mirror symmetry about mid-height (and about each frame's plane) a ring grain
/// neither turns nor moves but radially and by half the descent; each beam is then a
/// clamped–guided one, stretched by `u sin α − (δ/2) cos α` and deflected across by
/// `u cos α + (δ/2) sin α`, and the radial balance of its two beams gives
/// `u = (δ/2) sin α cos α (k − k_t) / (k sin²α + k_t cos²α)`, `k_t = 12 E I / L³`: the ring's
/// radial strain per unit axial strain is `u / (a ε)` at its tenth and at the waist.
#[test]
fn a_ring_of_frames_swells_by_its_beams_balance() {
    use crackle::implicit::LateralExpansion;
    let (l, alpha) = (2.0 * R, 30f64.to_radians());
    let (a, h) = (l * alpha.sin(), 2.0 * l * alpha.cos());
    let mut pos = vec![Vector3::zeros(), Vector3::new(0.0, 0.0, h)];
    let mut edges = Vec::new();
    for k in 0..6u32 {
        let phi = f64::from(k) * std::f64::consts::PI / 3.0;
        pos.push(Vector3::new(a * phi.cos(), a * phi.sin(), 0.5 * h));
        edges.push((0, k + 2));
        edges.push((k + 2, 1));
    }
    let net = BeamNetwork::from_edges(&pos, &vec![R; pos.len()], &edges, E, NU);
    let mut roles = vec![Role::Free; pos.len()];
    roles[0] = Role::Bottom;
    roles[1] = Role::Top;
    let strain = 1.0e-6;
    let sol = solve_clamped(&net, &pos, &roles, h, 5.0e-4, strain).unwrap();
    let s = net.section(0);
    let (k, kt) = (s.axial_stiffness(), 12.0 * s.youngs * s.inertia / l.powi(3));
    let (sn, c) = (alpha.sin(), alpha.cos());
    let delta = strain * h;
    let u = 0.5 * delta * sn * c * (k - kt) / (k * sn * sn + kt * c * c);
    let expected = u / (a * strain);
    assert!(expected > 0.1, "the frames swell: {expected}");
    let lateral = LateralExpansion::of(&sol, &pos, 0.0, h);
    assert!(
        rel(lateral.middle, expected) < 1e-9,
        "{lateral:?}, expected {expected}"
    );
    assert!(rel(lateral.by_tenth[5], expected) < 1e-9, "{lateral:?}");
    for t in (0..10).filter(|&t| t != 5) {
        assert!(
            lateral.by_tenth[t].is_nan(),
            "tenth {t} holds no free grain"
        );
    }
}

/// The slab fit on a made-up displacement field: grains spread over a cylinder, each tenth of
/// its height swelling by its own ratio `0.1 + 0.02 t`, the whole moved sideways and turned
/// about the axis (neither of which is swelling), gives back each tenth's ratio.
#[test]
fn the_slab_fit_ignores_translation_and_turning() {
    use crackle::implicit::{ElasticSolution, LateralExpansion};
    let (h, radius, strain) = (2.3e-3, 5.0e-4, 1.0e-4);
    let n = 500;
    let golden = 0.618_033_988_749_894_9;
    let pos: Vec<Vector3<f64>> = (0..n)
        .map(|i| {
            let (s, t) = (
                (i as f64 * golden).fract(),
                (i as f64 * golden * golden).fract(),
            );
            let r = radius * s.sqrt();
            let phi = 2.0 * std::f64::consts::PI * t;
            Vector3::new(
                r * phi.cos(),
                r * phi.sin(),
                h * (i as f64 + 0.5) / n as f64,
            )
        })
        .collect();
    let ratio = |z: f64| 0.1 + 0.02 * (10.0 * z / h).floor();
    let (shift, turn) = (Vector3::new(3.0e-8, -1.0e-8, 0.0), 2.0e-5);
    let displacement = pos
        .iter()
        .map(|p| {
            let swell = Vector3::new(p.x, p.y, 0.0) * (ratio(p.z) * strain);
            swell + shift + Vector3::new(-p.y, p.x, 0.0) * turn - Vector3::z() * (strain * p.z)
        })
        .collect();
    let sol = ElasticSolution {
        strain,
        dofs: 6 * n,
        nonzeros: 0,
        held_out: 0,
        reaction_n: 0.0,
        modulus_pa: 0.0,
        displacement,
        rotation: vec![Vector3::zeros(); n],
        unknown: vec![true; n],
        energy_j: 0.0,
        symbolic_secs: 0.0,
        factor_secs: 0.0,
        solve_secs: 0.0,
    };
    let lateral = LateralExpansion::of(&sol, &pos, 0.0, h);
    for (t, &got) in lateral.by_tenth.iter().enumerate() {
        let want = 0.1 + 0.02 * t as f64;
        assert!(
            (got - want).abs() < 1e-6 * want,
            "tenth {t}: {got} against {want}"
        );
    }
    // The waist spans two tenths' ratios: between them.
    assert!(
        lateral.middle > 0.18 && lateral.middle < 0.20,
        "{lateral:?}"
    );
}

/// On a sedimented sample, clamped layers hold the ends' grains from moving sideways (the
/// barrel: the tenths next to the layers swell far less than the waist); frictionless
/// platens let the layer grains slide, and the grains next to them swell more than twice as
/// much as between clamps. (The platens do not free the ends entirely: their grains still
/// may not turn, so the beams to them stay clamped against bending.)
#[test]
fn clamped_layers_make_a_barrel_that_frictionless_platens_soften() {
    let profile = |extra: &str| {
        let text = format!("{}{extra}", tiny!("preset = \"small\"\n", ""));
        let config =
            crackle::Config::resolve(Some(("tiny.toml", &text)), &Default::default()).unwrap();
        let (packing, _) = crackle::sample::sediment(&config, &mut crackle::progress::Silent);
        let c = crackle::experiment::prepare(&packing, &config).unwrap();
        crackle::implicit::ImplicitCheck::new(&c, 0.5)
            .unwrap()
            .lateral
    };
    let clamped = profile("");
    let free = profile("[compression]\nfrictionless_platens = true\n");
    let ends = |p: &crackle::implicit::LateralExpansion| 0.5 * (p.by_tenth[0] + p.by_tenth[9]);
    assert!(
        clamped.middle > 0.0 && free.middle > 0.0,
        "{clamped:?} {free:?}"
    );
    assert!(
        ends(&clamped) < 0.3 * clamped.middle,
        "clamped ends held: {clamped:?}"
    );
    assert!(
        ends(&free) > 2.0 * ends(&clamped),
        "frictionless ends swell: {free:?} (clamped {clamped:?})"
    );
}

/// The paper's beam has no stiffness for ends turned against each other (`ρ = 0`), so the
/// grain hanging from the chain by one beam can move sideways while turning at no cost: `K_ff`
/// is singular without the check's floor on `ρ` ([`crackle::implicit::SINGLE_CURVATURE_FLOOR`]),
/// and the load-bearing chain must not feel the floor.
#[test]
fn the_papers_beam_solves_with_a_hanging_grain() {
    let l = 2.0 * R;
    let pos = vec![
        Vector3::zeros(),
        Vector3::new(0.0, 0.0, l),
        Vector3::new(0.0, 0.0, 2.0 * l),
        Vector3::new(l, 0.0, l),
    ];
    let radii = vec![R; 4];
    let mut net = BeamNetwork::from_edges(&pos, &radii, &[(0, 1), (1, 2), (1, 3)], E, NU);
    net.set_shear_flexibility(1.0);
    net.uniform_bending = 0.0;
    let roles = vec![Role::Bottom, Role::Free, Role::Top, Role::Free];
    let (h, d, strain) = (1.0e-3, 5.0e-4, 1.0e-4);
    let sol = solve_clamped(&net, &pos, &roles, h, d, strain).unwrap();
    assert_eq!(sol.dofs, 12);
    let k = net.section(0).axial_stiffness();
    assert!(
        rel(sol.reaction_n, 0.5 * k * strain * h) < 1e-9,
        "{} against {}",
        sol.reaction_n,
        0.5 * k * strain * h
    );
    // Clapeyron: all the work goes into the chain's two springs.
    assert!(rel(sol.energy_j, 0.5 * sol.reaction_n * strain * h) < 1e-9);
    // The middle grain moves down by half the shortening and does not turn; the hanging grain
    // follows it rigidly, its beam unstrained.
    let delta = strain * h;
    assert!(rel(-sol.displacement[1].z, 0.5 * delta) < 1e-9);
    assert!(
        sol.rotation[1].norm() * l < 1e-9 * delta,
        "{:?}",
        sol.rotation[1]
    );
    assert!(
        (sol.displacement[3] - sol.displacement[1]).norm() < 1e-9 * delta
            && sol.rotation[3].norm() * l < 1e-9 * delta,
        "hanging grain: {:?}, {:?}",
        sol.displacement[3],
        sol.rotation[3]
    );

    // Across the axis, a clamped–guided beam: the double-curvature mode alone.
    let (mut net, pos, roles) = chain(1, l, Vector3::x());
    net.set_shear_flexibility(1.0);
    net.uniform_bending = 0.0;
    let sol = solve_clamped(&net, &pos, &roles, h, d, 1.0e-5).unwrap();
    let s = net.section(0);
    let answer = 12.0 * s.youngs * s.inertia * 1.0e-5 * h / (2.0 * l.powi(3));
    assert!(
        rel(sol.reaction_n, answer) < 1e-12,
        "{} against {answer}",
        sol.reaction_n
    );
}
