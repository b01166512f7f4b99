//! Tangential contact force (model.md §4: Cundall–Strack spring with a Coulomb limit μ).
//! Two unbonded grains pressed together with a fixed overlap; one is dragged sideways at
//! constant speed. Known answers: the tangential force first grows as `k_t s` with the slide
//! `s` (`k_t = ratio · 1.5 k_p √ξ`), to 1e-3; once sliding it stays at `μ F_n` to 1e-9,
//! opposing the drag; its moment on the grain is `(−R n) × F_t`; without friction there is no
//! tangential force at all.

use crackle::bonds::network::BeamNetwork;
use crackle::contacts::{ContactParams, hertz_stiffness};
use crackle::engine::{Bodies, Engine, EngineParams};
use nalgebra::Vector3;

const R: f64 = 1e-5;

/// Per step: slide, overlap, normal force, tangential force, normal, moment on the grain.
type Sample = (f64, f64, f64, Vector3<f64>, Vector3<f64>, Vector3<f64>);

fn dragged(friction: f64) -> Vec<Sample> {
    let xi0 = 1e-3 * R;
    let pos = [Vector3::zeros(), Vector3::new(2.0 * R - xi0, 0.0, 0.0)];
    let rad = [R, R];
    let params = EngineParams {
        contacts: Some(ContactParams {
            youngs: 3e9,
            poisson: 0.2,
            damping: 0.0,
            skin: 0.5 * R,
            friction,
            tangential_ratio: 2.0 / 7.0,
            tangential_law: crackle::contacts::TangentialLaw::Spring,
            tangential_viscosity: 0.1,
            rolling_friction: 0.0,
            rolling_viscosity: 0.1,
        }),
        ..EngineParams::default()
    };
    let net = BeamNetwork::from_edges(&pos, &rad, &[], 6e9, 0.2);
    let mut e = Engine::new(Bodies::at_rest(&pos, &rad, 3000.0), net, params);
    e.set_fixed(0, true);
    e.set_fixed(1, true);
    e.set_dt(1e-9);
    let v = 1e-3 * R / (400.0 * e.dt()); // slides 1e-3 R in 400 steps
    e.set_velocity(1, Vector3::new(0.0, v, 0.0));
    let mut out = Vec::new();
    for step in 1..=2000 {
        e.step();
        let d = e.bodies().motion.pos[1] - e.bodies().motion.pos[0];
        let n = d.normalize();
        let f = e.forces()[1];
        let f_t = f - n * n.dot(&f);
        let xi = 2.0 * R - d.norm();
        let slide = step as f64 * v * e.dt();
        out.push((slide, xi, n.dot(&f), f_t, n, e.moments()[1]));
    }
    out
}

#[test]
fn stick_then_slide_at_the_coulomb_limit() {
    let mu = 0.7;
    let k = hertz_stiffness(3e9, 0.2, R, R);
    let track = dragged(mu);
    let mut slid = false;
    for (slide, xi, f_n, f_t, n, moment) in &track {
        let k_t = 2.0 / 7.0 * 1.5 * k * xi.sqrt();
        let limit = mu * f_n;
        assert!(
            (f_n / (k * xi.powf(1.5)) - 1.0).abs() < 1e-9,
            "normal force"
        );
        if k_t * slide < 0.99 * limit {
            assert!(
                (f_t.norm() / (k_t * slide) - 1.0).abs() < 1e-3,
                "stick: {} vs {}",
                f_t.norm(),
                k_t * slide
            );
        } else if k_t * slide > 1.01 * limit {
            slid = true;
            assert!(
                (f_t.norm() / limit - 1.0).abs() < 1e-9,
                "slide: {} vs {limit}",
                f_t.norm()
            );
        }
        if f_t.norm() > 0.0 {
            assert!(f_t.y < 0.0, "the friction force must oppose the drag");
            let want = (-n * R).cross(f_t);
            assert!(
                (moment - want).norm() <= 1e-9 * want.norm(),
                "moment {moment:?} vs {want:?}"
            );
        }
    }
    assert!(slid, "the drag never reached the Coulomb limit");
}

#[test]
fn no_friction_no_tangential_force() {
    for (_, _, _, f_t, _, moment) in dragged(0.0) {
        assert!(f_t.norm() < 1e-12 && moment.norm() == 0.0);
    }
}

/// The viscous Coulomb law `−γ v_t`, capped at `μ F_n`: below the cap the force is the
/// viscous one, opposed to the sliding velocity; above it the Coulomb force, along the same
/// line.
#[test]
fn viscous_friction_is_capped_viscosity() {
    use crackle::contacts::viscous_friction;
    let v = Vector3::new(0.0, 2.0, 0.0);
    let f = viscous_friction(&v, 3.0, 0.5, 100.0);
    assert_eq!(f, Vector3::new(0.0, -6.0, 0.0));
    let f = viscous_friction(&v, 3.0, 0.5, 4.0);
    assert!((f - Vector3::new(0.0, -2.0, 0.0)).norm() < 1e-15, "{f:?}");
    assert_eq!(
        viscous_friction(&Vector3::zeros(), 3.0, 0.5, 4.0),
        Vector3::zeros()
    );
}

/// Rolling resistance (`material.rolling_friction = μ_r`): two grains pressed together with a
/// fixed overlap, one spinning at a prescribed rate with friction off. A slow roll about an
/// axis ⊥ the normal meets the viscous moment `−γ_r ω` (`γ_r = c I_red/Δt`), a fast one the
/// cap `μ_r R_eff F_n` against it, the other grain the opposite moment; a twist about the
/// normal meets none.
#[test]
fn rolling_resistance_is_capped_and_ignores_twist() {
    let xi0 = 1e-3 * R;
    let pos = [Vector3::zeros(), Vector3::new(2.0 * R - xi0, 0.0, 0.0)];
    let rad = [R, R];
    let (mu_r, c) = (0.1, 0.1);
    let moments = |w: Vector3<f64>| {
        let params = EngineParams {
            contacts: Some(ContactParams {
                youngs: 3e9,
                poisson: 0.2,
                damping: 0.0,
                skin: 0.5 * R,
                friction: 0.0,
                tangential_ratio: 2.0 / 7.0,
                tangential_law: crackle::contacts::TangentialLaw::Spring,
                tangential_viscosity: 0.1,
                rolling_friction: mu_r,
                rolling_viscosity: c,
            }),
            ..EngineParams::default()
        };
        let net = BeamNetwork::from_edges(&pos, &rad, &[], 6e9, 0.2);
        let mut e = Engine::new(Bodies::at_rest(&pos, &rad, 3000.0), net, params);
        e.set_fixed(0, true);
        e.set_fixed(1, true);
        e.set_dt(1e-9);
        e.set_angular_velocity(1, w);
        e.step();
        (
            e.moments()[0],
            e.moments()[1],
            e.forces()[1].x,
            e.bodies().inertia[1],
            e.dt(),
        )
    };
    let i_red = |i: f64| 0.5 * i;
    let r_eff = 0.5 * R;
    // Slow: below the cap.
    let (m0, m1, f_n, inertia, dt) = moments(Vector3::new(0.0, 0.0, 1.0));
    let gamma = c * i_red(inertia) / dt;
    assert!(
        gamma * 1.0 < mu_r * r_eff * f_n,
        "the slow case must be under the cap"
    );
    assert!((m1.z / (-gamma) - 1.0).abs() < 1e-9, "{m1:?} vs {}", -gamma);
    assert!(m1.x.abs() < 1e-12 * m1.z.abs() && m1.y.abs() < 1e-12 * m1.z.abs());
    assert_eq!(m0, -m1);
    // Fast: at the cap.
    let (_, m1, f_n, _, _) = moments(Vector3::new(0.0, 1e6, 0.0));
    let cap = mu_r * r_eff * f_n;
    assert!((m1.y / (-cap) - 1.0).abs() < 1e-9, "{m1:?} vs {}", -cap);
    // A twist about the normal: no moment.
    let (m0, m1, _, _, _) = moments(Vector3::new(5.0, 0.0, 0.0));
    assert_eq!((m0.norm(), m1.norm()), (0.0, 0.0));
}
