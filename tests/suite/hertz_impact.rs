//! Binary Hertz impact (references.md, test 5): two equal unbonded grains meet head-on at
//! relative speed `v0`. Without damping the contact lasts `t = 2.87 (m*²/(R* E*² v0))^{1/5}`
//! (within 2 %), the largest overlap is `(15 m* v0² / (16 E* √R*))^{2/5}` (within 2 %), and
//! they part with the speed they met (within 1e-4); with the dashpot they part slower, and the
//! slower the larger `A`. Here `m* = m/2`, `R* = R/2`, `E* = E/(2(1 − ν²))`.

use crackle::bonds::network::BeamNetwork;
use crackle::contacts::ContactParams;
use crackle::engine::{Bodies, Engine, EngineParams};
use nalgebra::Vector3;

const R: f64 = 1e-5;
const E: f64 = 3e9;
const NU: f64 = 0.2;
const RHO: f64 = 3000.0;

/// Contact time, largest overlap and the speed after, for damping `a` (s).
fn impact(v0: f64, a: f64) -> (f64, f64, f64) {
    let pos = [
        Vector3::new(-R - 1e-3 * R, 0.0, 0.0),
        Vector3::new(R + 1e-3 * R, 0.0, 0.0),
    ];
    let rad = [R, R];
    let net = BeamNetwork::from_edges(&pos, &rad, &[], 6e9, 0.2);
    let params = EngineParams {
        contacts: Some(ContactParams {
            youngs: E,
            poisson: NU,
            damping: a,
            skin: 0.5 * R,
            friction: 0.0,
            tangential_ratio: 2.0 / 7.0,
            tangential_law: crackle::contacts::TangentialLaw::Spring,
            tangential_viscosity: 0.1,
            rolling_friction: 0.0,
            rolling_viscosity: 0.1,
        }),
        ..EngineParams::default()
    };
    let mut e = Engine::new(Bodies::at_rest(&pos, &rad, RHO), net, params);
    let m_star = 0.5 * e.bodies().mass[0];
    let e_star = E / (2.0 * (1.0 - NU * NU));
    let t_hertz = 2.87 * (m_star * m_star / (0.5 * R * e_star * e_star * v0)).powf(0.2);
    e.set_dt(t_hertz / 2000.0);
    e.set_velocity(0, Vector3::new(0.5 * v0, 0.0, 0.0));
    e.set_velocity(1, Vector3::new(-0.5 * v0, 0.0, 0.0));
    let overlap =
        |e: &Engine| 2.0 * R - (e.bodies().motion.pos[1] - e.bodies().motion.pos[0]).norm();
    let (mut start, mut end, mut max_xi) = (None, None, 0.0f64);
    let mut prev = overlap(&e);
    for s in 0..20_000 {
        e.step();
        let xi = overlap(&e);
        max_xi = max_xi.max(xi);
        if prev <= 0.0 && xi > 0.0 {
            start = Some((s as f64 + prev / (prev - xi)) * e.dt());
        }
        if prev > 0.0 && xi <= 0.0 {
            end = Some((s as f64 + prev / (prev - xi)) * e.dt());
            break;
        }
        prev = xi;
    }
    let duration = end.expect("the grains part") - start.expect("the grains meet");
    let v_after = (e.velocity(1) - e.velocity(0)).x;
    (duration, max_xi, v_after)
}

#[test]
fn undamped_contact_time_and_overlap() {
    let v0 = 1.0;
    let (t, xi, v_after) = impact(v0, 0.0);
    let m = RHO * 4.0 / 3.0 * std::f64::consts::PI * R * R * R;
    let (m_star, r_star) = (0.5 * m, 0.5 * R);
    let e_star = E / (2.0 * (1.0 - NU * NU));
    let t_want = 2.87 * (m_star * m_star / (r_star * e_star * e_star * v0)).powf(0.2);
    let xi_want = (15.0 * m_star * v0 * v0 / (16.0 * e_star * r_star.sqrt())).powf(0.4);
    assert!(
        (t / t_want - 1.0).abs() < 0.02,
        "contact time {t:e} vs {t_want:e}"
    );
    assert!(
        (xi / xi_want - 1.0).abs() < 0.02,
        "overlap {xi:e} vs {xi_want:e}"
    );
    assert!(
        (v_after / v0 - 1.0).abs() < 1e-4,
        "restitution {}",
        v_after / v0
    );
}

#[test]
fn damping_lowers_the_restitution() {
    let v0 = 1.0;
    let (_, _, v0_after) = impact(v0, 0.0);
    let (_, _, v1) = impact(v0, 1e-9);
    let (_, _, v2) = impact(v0, 4e-9);
    let (e0, e1, e2) = (v0_after / v0, v1 / v0, v2 / v0);
    assert!(e1 < e0 && e2 < e1 && e2 > 0.0, "restitution {e0} {e1} {e2}");
}
