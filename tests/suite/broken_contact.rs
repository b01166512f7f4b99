//! What a pair whose beam broke feels when pressed together (`bonds.broken_contact`,
//! src/contacts/mod.rs). Two equal grains a radius apart (`l0 = 3R`, so the gap `R` exceeds the
//! Verlet skin) whose beam has broken, pressed to `l0 − δ`: with `rest_length` they push apart
//! with the Hertz force `k_p δ^{3/2}` of paper Eq. 1 measured from the rest length (to
//! round-off), with `spheres` (the default) not at all; a pair that was never bonded, at the
//! same distance, feels nothing either way, and a broken pair pulled apart feels nothing.

use crackle::bonds::network::BeamNetwork;
use crackle::contacts::{BrokenContact, ContactParams, TangentialLaw, hertz_stiffness};
use crackle::engine::{Bodies, Engine, EngineParams};
use nalgebra::Vector3;

const R: f64 = 1e-5;
const E: f64 = 3e9;
const NU: f64 = 0.2;

/// The force on grain 0 of a broken pair, on grain 2 of a never-bonded pair, both at centre
/// distance `3R + stretch`, after one step from rest.
fn forces(broken: BrokenContact, stretch: f64) -> (Vector3<f64>, Vector3<f64>) {
    let far = Vector3::new(0.0, 50.0 * R, 0.0);
    let l0 = 3.0 * R;
    let bonded = [Vector3::new(0.0, 0.0, 0.0), Vector3::new(l0, 0.0, 0.0)];
    let pos = [bonded[0], bonded[1], far, far + Vector3::new(l0, 0.0, 0.0)];
    let rad = [R; 4];
    let mut net = BeamNetwork::from_edges(&bonded, &rad[..2], &[(0, 1)], 6e9, 0.2);
    net.intact[0] = false;
    let params = EngineParams {
        contacts: Some(ContactParams {
            youngs: E,
            poisson: NU,
            damping: 0.0,
            skin: 0.5 * R,
            friction: 1.0,
            tangential_ratio: 2.0 / 7.0,
            tangential_law: TangentialLaw::Spring,
            tangential_viscosity: 0.1,
            rolling_friction: 0.0,
            rolling_viscosity: 0.1,
        }),
        broken_contact: broken,
        ..EngineParams::default()
    };
    let mut e = Engine::new(Bodies::at_rest(&pos, &rad, 3000.0), net, params);
    e.set_dt(1e-10);
    let moved = Vector3::new(l0 + stretch, 0.0, 0.0);
    e.set_position(1, moved);
    e.set_position(3, far + moved);
    for i in 0..4 {
        e.set_fixed(i, true);
    }
    e.step();
    (e.forces()[0], e.forces()[2])
}

#[test]
fn a_broken_gapped_beam_bears_compression_from_its_rest_length() {
    let delta = 0.01 * R;
    let (f_broken, f_never) = forces(BrokenContact::RestLength, -delta);
    let want = hertz_stiffness(E, NU, R, R) * delta.powf(1.5);
    assert!(want > 0.0);
    // Grain 0 lies on the −x side: it is pushed along −x.
    assert!(
        (f_broken.x + want).abs() <= 1e-12 * want && f_broken.yz().norm() <= 1e-12 * want,
        "force {f_broken:?}, want ({}, 0, 0)",
        -want
    );
    assert_eq!(
        f_never,
        Vector3::zeros(),
        "a pair never bonded touches at 2R"
    );
}

#[test]
fn by_default_a_broken_gapped_beam_leaves_its_grains_free_until_their_spheres_touch() {
    let (f_broken, f_never) = forces(BrokenContact::Spheres, -0.01 * R);
    assert_eq!(f_broken, Vector3::zeros());
    assert_eq!(f_never, Vector3::zeros());
}

#[test]
fn a_broken_gapped_beam_pulled_apart_feels_nothing() {
    let (f_broken, _) = forces(BrokenContact::RestLength, 0.01 * R);
    assert_eq!(f_broken, Vector3::zeros());
}
