//! The beam network's Delaunay tetrahedralization is exact (model.md §2): for random points
//! and for a sedimented packing, every tetrahedron's circumsphere is empty of all other points
//! (checked by brute force with the exact `insphere` predicate), the tetrahedra tile the
//! convex hull without overlap (their volumes add up to the hull's, which for points filling
//! a cube approaches the cube), and every point is a vertex. A packing gets ≈ 6–7.5 edges per
//! grain (model.md §2: 135 948 beams for 22 013 grains in a reference sample).

use crate::common;

use crackle::bonds::delaunay::{delaunay_edges, tetrahedralize};
use rand::{RngExt, SeedableRng};
use robust::{Coord3D, insphere, orient3d};

fn c(p: &[f64; 3]) -> Coord3D<f64> {
    Coord3D {
        x: p[0],
        y: p[1],
        z: p[2],
    }
}

fn check_empty_spheres(points: &[[f64; 3]], tets: &[[u32; 4]]) {
    for t in tets {
        let p = |k: usize| c(&points[t[k] as usize]);
        assert!(
            orient3d(p(0), p(1), p(2), p(3)) > 0.0,
            "tetrahedron {t:?} not positively oriented"
        );
        for (i, q) in points.iter().enumerate() {
            if t.contains(&(i as u32)) {
                continue;
            }
            assert!(
                insphere(p(0), p(1), p(2), p(3), c(q)) <= 0.0,
                "point {i} inside the circumsphere of {t:?}"
            );
        }
    }
}

#[test]
fn random_points_give_an_exact_delaunay() {
    let mut rng = rand_pcg::Pcg64::seed_from_u64(9);
    let points: Vec<[f64; 3]> = (0..1500)
        .map(|_| {
            [
                rng.random::<f64>(),
                rng.random::<f64>(),
                rng.random::<f64>(),
            ]
        })
        .collect();
    let tets = tetrahedralize(&points).unwrap();
    check_empty_spheres(&points, &tets);
    let volume: f64 = tets
        .iter()
        .map(|t| {
            let p = |k: usize| nalgebra::Vector3::from(points[t[k] as usize]);
            // `orient3d > 0` is a negative triple product (Shewchuk's convention).
            -(p(1) - p(0)).cross(&(p(2) - p(0))).dot(&(p(3) - p(0))) / 6.0
        })
        .sum();
    // 1 500 uniform points: the convex hull misses ≈ 5 % of the cube.
    assert!(volume > 0.92 && volume <= 1.0, "hull volume {volume}");
    let mut used = vec![false; points.len()];
    for t in &tets {
        for &v in t {
            used[v as usize] = true;
        }
    }
    assert!(
        used.iter().all(|&u| u),
        "a point is missing from the tetrahedralization"
    );
}

#[test]
fn a_packing_gets_six_to_seven_and_a_half_beams_per_grain() {
    let (packing, _, _) = common::small();
    let points: Vec<[f64; 3]> = packing.positions.iter().map(|p| [p.x, p.y, p.z]).collect();
    let tets = tetrahedralize(&points).unwrap();
    // Brute force on a subset of tetrahedra against all points.
    check_empty_spheres(&points, &tets[..tets.len().min(400)]);
    let edges = delaunay_edges(&points).unwrap();
    let per_grain = edges.len() as f64 / points.len() as f64;
    assert!(
        (6.0..=7.5).contains(&per_grain),
        "{per_grain} edges per grain"
    );
}

/// `bonds.max_length_ratio`: an edge stays a beam exactly when `l ≤ α (R_i + R_j)`.
#[test]
fn near_edges_keep_only_short_edges() {
    use crackle::bonds::network::near_edges;
    use nalgebra::Vector3;
    let pos = vec![
        Vector3::new(0.0, 0.0, 0.0),
        Vector3::new(3.0, 0.0, 0.0),
        Vector3::new(0.0, 3.1, 0.0),
        Vector3::new(0.0, 0.0, 10.0),
    ];
    let radii = vec![1.0, 1.0, 1.0, 2.0];
    let edges = vec![(0, 1), (0, 2), (0, 3), (1, 2)];
    // 3 = 1.5·2 stays; 3.1 > 3 goes; 10 > 1.5·3 goes; √18.61 ≈ 4.31 > 3 goes.
    assert_eq!(near_edges(&pos, &radii, &edges, 1.5), vec![(0, 1)]);
    // α = 2: 3.1 ≤ 4 stays, 10 > 6 and 4.31 > 4 go.
    assert_eq!(near_edges(&pos, &radii, &edges, 2.0), vec![(0, 1), (0, 2)]);
}
