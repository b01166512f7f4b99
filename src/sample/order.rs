//! The order in which the engine keeps the grains. Sedimentation numbers them as they settle,
//! bottom to top, so that a beam's upper grain lies a whole layer of grains on in memory (≈ 4 600
//! grains in the paper's cylinder, ≈ 46 000 in one of 200 000); along a Morton (Z-order) curve
//! through the cylinder, grains near in space are near in memory at every scale. The order is
//! a layout: the same sample, the same physics, the same bits for any thread count. Tables keep
//! the sedimentation ids.

use nalgebra::Vector3;
use serde::{Deserialize, Serialize};

use super::Packing;

/// How the engine numbers the grains (`compression.grain_order`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum GrainOrder {
    /// As they settled (the packing's own order).
    Sedimentation,
    /// Along a Morton curve through the sample's bounding box.
    Morton,
}

/// Bits per axis of the Morton code (3 × 21 = 63 bits).
const BITS: u32 = 21;

/// `x`'s low 21 bits spread to every third bit.
fn spread(x: u64) -> u64 {
    let mut x = x & ((1 << BITS) - 1);
    x = (x | (x << 32)) & 0x001f_0000_0000_ffff;
    x = (x | (x << 16)) & 0x001f_0000_ff00_00ff;
    x = (x | (x << 8)) & 0x100f_00f0_0f00_f00f;
    x = (x | (x << 4)) & 0x10c3_0c30_c30c_30c3;
    x = (x | (x << 2)) & 0x1249_2492_4924_9249;
    x
}

/// The Morton code of cell `(i, j, k)`: their bits interleaved, `x` lowest.
fn morton(i: u64, j: u64, k: u64) -> u64 {
    spread(i) | (spread(j) << 1) | (spread(k) << 2)
}

/// The grains of `positions` in Morton order: `order[n]` is the index of the grain that comes
/// `n`-th (each coordinate quantised to 2²¹ cells over the bounding box; ties by index).
pub fn morton_order(positions: &[Vector3<f64>]) -> Vec<u32> {
    let points: Vec<[f64; 3]> = positions.iter().map(|p| [p.x, p.y, p.z]).collect();
    morton_order_of(&points)
}

/// The smallest and largest coordinates of `points`, axis by axis.
pub fn bounding_box(points: &[[f64; 3]]) -> ([f64; 3], [f64; 3]) {
    let mut lo = [f64::INFINITY; 3];
    let mut hi = [f64::NEG_INFINITY; 3];
    for p in points {
        for k in 0..3 {
            lo[k] = lo[k].min(p[k]);
            hi[k] = hi[k].max(p[k]);
        }
    }
    (lo, hi)
}

/// [`morton_order`] of plain points (the Delaunay insertion's order too).
pub fn morton_order_of(points: &[[f64; 3]]) -> Vec<u32> {
    let (lo, hi) = bounding_box(points);
    let cells = ((1u64 << BITS) - 1) as f64;
    let cell = |p: &[f64; 3], k: usize| -> u64 {
        if hi[k] > lo[k] {
            ((p[k] - lo[k]) / (hi[k] - lo[k]) * cells)
                .round()
                .clamp(0.0, cells) as u64
        } else {
            0
        }
    };
    let mut keyed: Vec<(u64, u32)> = points
        .iter()
        .enumerate()
        .map(|(n, p)| (morton(cell(p, 0), cell(p, 1), cell(p, 2)), n as u32))
        .collect();
    keyed.sort_unstable();
    keyed.into_iter().map(|(_, n)| n).collect()
}

impl Packing {
    /// The same packing with its grains in the order `order` (`order[n]`: the grain that
    /// comes `n`-th).
    pub fn permuted(&self, order: &[u32]) -> Packing {
        Packing {
            positions: order.iter().map(|&i| self.positions[i as usize]).collect(),
            radii: order.iter().map(|&i| self.radii[i as usize]).collect(),
            ..self.clone()
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_code_interleaves_the_bits() {
        assert_eq!(morton(1, 0, 0), 0b001);
        assert_eq!(morton(0, 1, 0), 0b010);
        assert_eq!(morton(0, 0, 1), 0b100);
        assert_eq!(morton(3, 0, 0), 0b001_001);
        assert_eq!(morton(0b101, 0b011, 0b110), 0b101_110_011);
        let all = (1 << BITS) - 1;
        assert_eq!(morton(all, all, all), (1u64 << 63) - 1);
    }

    /// The eight corners of a cube, shuffled, come back in Z order; the order is a
    /// permutation, and the permuted packing holds the same grains.
    #[test]
    fn grains_come_in_z_order_and_the_permutation_keeps_them() {
        let corners: Vec<Vector3<f64>> = [5, 2, 7, 0, 3, 6, 1, 4]
            .iter()
            .map(|&c: &u32| {
                Vector3::new((c & 1) as f64, ((c >> 1) & 1) as f64, ((c >> 2) & 1) as f64)
            })
            .collect();
        let order = morton_order(&corners);
        // Position n of the order holds the corner whose code is n.
        assert_eq!(order, vec![3, 6, 1, 4, 7, 0, 5, 2]);
        let packing = Packing {
            positions: corners.clone(),
            radii: (0..8).map(|i| 0.1 + i as f64).collect(),
            diameter_m: 2.0,
            height_m: 2.0,
            r_min_m: 0.1,
        };
        let p = packing.permuted(&order);
        for (n, &i) in order.iter().enumerate() {
            assert_eq!(p.positions[n], packing.positions[i as usize]);
            assert_eq!(p.radii[n], packing.radii[i as usize]);
        }
        let mut sorted = order.clone();
        sorted.sort();
        assert_eq!(sorted, (0..8).collect::<Vec<u32>>());
    }
}
