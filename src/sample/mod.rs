//! The sample (model.md §1, paper §II.A): truncated log-normal radii, sequential
//! sedimentation into a cylinder, and the packing statistics of the paper's Fig. 2.
//!
//! First stage of the flow: `Config → sediment → Packing → (bonds, …)`.

pub mod grid;
pub mod order;
pub mod radii;
pub mod sedimentation;
pub mod stats;

use nalgebra::Vector3;

pub use order::{GrainOrder, morton_order};
pub use sedimentation::{SedimentationReport, sediment};
pub use stats::{PackingStats, packing_stats};

/// A packing of spheres in a cylinder, in SI units. Origin at the centre of the bottom
/// plate, `z` along the axis.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Packing {
    /// Grain centres in metres.
    pub positions: Vec<Vector3<f64>>,
    /// Grain radii in metres.
    pub radii: Vec<f64>,
    /// Cylinder diameter `D0` in metres.
    pub diameter_m: f64,
    /// Cylinder height `H0` in metres.
    pub height_m: f64,
    /// The length unit `R_min` in metres.
    pub r_min_m: f64,
}

impl Packing {
    /// The indices of the `k` grains whose centres lie nearest `point` (m), nearest first.
    pub fn nearest(&self, point: &Vector3<f64>, k: usize) -> Vec<usize> {
        let mut idx: Vec<usize> = (0..self.len()).collect();
        idx.sort_by(|&a, &b| {
            (self.positions[a] - point)
                .norm()
                .total_cmp(&(self.positions[b] - point).norm())
        });
        idx.truncate(k);
        idx
    }

    /// Number of grains.
    pub fn len(&self) -> usize {
        self.radii.len()
    }

    /// Whether there are no grains.
    pub fn is_empty(&self) -> bool {
        self.radii.is_empty()
    }

    /// The largest overlap `R_i + R_j − r_ij` of any pair, in units of `R_min` (≤ 0 when no
    /// two grains overlap), and the largest protrusion of any grain out of the cylinder
    /// (side, bottom or top), in units of `R_min` (≤ 0 when all are inside).
    pub fn worst_overlap_and_protrusion(&self) -> (f64, f64) {
        let s = 1.0 / self.r_min_m;
        let pos: Vec<Vector3<f64>> = self.positions.iter().map(|p| p * s).collect();
        let rad: Vec<f64> = self.radii.iter().map(|r| r * s).collect();
        let r_max = rad.iter().cloned().fold(0.0, f64::max);
        let half = 0.5 * self.diameter_m * s;
        let grid = stats::grid_of(&pos, half, self.height_m * s, 2.0 * r_max + 1.0);
        let mut worst: f64 = f64::NEG_INFINITY;
        let mut out: f64 = f64::NEG_INFINITY;
        for i in 0..pos.len() {
            let p = pos[i];
            grid.for_each_near([p.x, p.y, p.z], |j| {
                let j = j as usize;
                if j > i {
                    worst = worst.max(rad[i] + rad[j] - (p - pos[j]).norm());
                }
            });
            let r_perp = (p.x * p.x + p.y * p.y).sqrt();
            out = out
                .max(r_perp + rad[i] - half)
                .max(rad[i] - p.z)
                .max(p.z + rad[i] - self.height_m * s);
        }
        (worst, out)
    }
}
