//! The correlation dimension (model.md §8, references.md test 10): points uniform in the
//! paper's cylinder give `D2 = 3.0 ± 0.15`, points uniform on a plane through it
//! `2.0 ± 0.15`; points on a line have no scaling range in the plane sense (none is reported).

use crackle::analysis::spatial::correlation_dimension;
use nalgebra::Vector3;
use rand::{RngExt, SeedableRng};
use rand_pcg::Pcg64;

const D0: f64 = 438.57e-5;
const H0: f64 = 1008.71e-5;

fn in_cylinder(rng: &mut Pcg64) -> Vector3<f64> {
    loop {
        let (x, y): (f64, f64) = (rng.random::<f64>() - 0.5, rng.random::<f64>() - 0.5);
        if x * x + y * y <= 0.25 {
            return Vector3::new(x * D0, y * D0, rng.random::<f64>() * H0);
        }
    }
}

#[test]
fn uniform_points_in_the_cylinder_are_three_dimensional() {
    let mut rng = Pcg64::seed_from_u64(3);
    let points: Vec<_> = (0..5000).map(|_| in_cylinder(&mut rng)).collect();
    let d = correlation_dimension(&points, 10, 0.2).unwrap();
    assert!((d.d2 - 3.0).abs() <= 0.15, "D2 = {} ± {}", d.d2, d.d2_se);
}

#[test]
fn points_on_a_plane_are_two_dimensional() {
    // A plane tilted 30° from the load axis, through the cylinder's centre.
    let mut rng = Pcg64::seed_from_u64(4);
    let n = Vector3::new(30f64.to_radians().cos(), 0.0, 30f64.to_radians().sin());
    let centre = Vector3::new(0.0, 0.0, 0.5 * H0);
    let points: Vec<_> = std::iter::repeat_with(|| in_cylinder(&mut rng))
        .map(|p| p - n * n.dot(&(p - centre)))
        .take(3000)
        .collect();
    let d = correlation_dimension(&points, 10, 0.2).unwrap();
    assert!((d.d2 - 2.0).abs() <= 0.15, "D2 = {} ± {}", d.d2, d.d2_se);
    let line: Vec<_> = (0..1000)
        .map(|_| Vector3::new(0.0, 0.0, rng.random::<f64>() * H0))
        .collect();
    // A line has no middle spread: its range is empty.
    assert!(correlation_dimension(&line, 10, 0.2).is_none());
}
