//! Delaunay tetrahedralization of the grain centres (paper §II.B: one beam per tetrahedron
//! edge), by incremental Bowyer–Watson insertion on exact geometric predicates
//! (`robust`: Shewchuk's adaptive `orient3d` and `insphere`), so the result is an exact
//! Delaunay tetrahedralization of points in general position.
//!
//! Points are inserted in Morton (z-order) order ([`crate::sample::order`]), so each
//! point is located by a short walk from the tetrahedron made last. Four vertices far outside
//! the points enclose everything at the start; tetrahedra touching them are dropped at the end.

use std::collections::HashMap;

use robust::{Coord3D, insphere, orient3d};

/// Why a tetrahedralization could not be made.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum DelaunayError {
    /// Fewer than four points, or a coordinate that is not finite.
    #[error("Delaunay needs at least 4 finite points, got {0}")]
    TooFewPoints(usize),
    /// A point could not be located (degenerate input, e.g. duplicate points).
    #[error("point {0} could not be inserted (duplicate or degenerate points)")]
    Degenerate(usize),
}

const NONE: u32 = u32::MAX;

fn c(p: &[f64; 3]) -> Coord3D<f64> {
    Coord3D {
        x: p[0],
        y: p[1],
        z: p[2],
    }
}

struct Mesh {
    pts: Vec<[f64; 3]>,
    /// Vertices of each tetrahedron, positively oriented (`orient3d > 0`).
    tets: Vec<[u32; 4]>,
    /// Neighbour across the face opposite each vertex (`NONE` on the outside).
    nbrs: Vec<[u32; 4]>,
    alive: Vec<bool>,
    free: Vec<u32>,
}

impl Mesh {
    fn orient(&self, t: &[u32; 4]) -> f64 {
        let p = |k: usize| c(&self.pts[t[k] as usize]);
        orient3d(p(0), p(1), p(2), p(3))
    }

    fn in_sphere(&self, t: u32, q: &[f64; 3]) -> bool {
        let v = self.tets[t as usize];
        let p = |k: usize| c(&self.pts[v[k] as usize]);
        insphere(p(0), p(1), p(2), p(3), c(q)) > 0.0
    }

    fn add(&mut self, verts: [u32; 4], nbrs: [u32; 4]) -> u32 {
        if let Some(t) = self.free.pop() {
            self.tets[t as usize] = verts;
            self.nbrs[t as usize] = nbrs;
            self.alive[t as usize] = true;
            t
        } else {
            self.tets.push(verts);
            self.nbrs.push(nbrs);
            self.alive.push(true);
            (self.tets.len() - 1) as u32
        }
    }

    /// A tetrahedron whose closure contains `q`, by a visibility walk from `start`.
    fn locate(&self, start: u32, q: &[f64; 3], salt: usize) -> Option<u32> {
        let mut t = start;
        let limit = 4 * self.tets.len() + 64;
        'walk: for step in 0..limit {
            let v = self.tets[t as usize];
            // Visit the faces in a rotating order so the walk cannot cycle.
            for i in 0..4 {
                let k = (i + step + salt) % 4;
                let mut w = v;
                w[k] = NONE;
                let p = |m: usize| {
                    if w[m] == NONE {
                        c(q)
                    } else {
                        c(&self.pts[w[m] as usize])
                    }
                };
                if orient3d(p(0), p(1), p(2), p(3)) < 0.0 {
                    let n = self.nbrs[t as usize][k];
                    if n == NONE {
                        return None;
                    }
                    t = n;
                    continue 'walk;
                }
            }
            return Some(t);
        }
        None
    }

    /// Inserts point `ip`; returns a tetrahedron made by the insertion.
    fn insert(&mut self, ip: u32, start: u32) -> Option<u32> {
        let q = self.pts[ip as usize];
        let first = self.locate(start, &q, ip as usize)?;
        // The cavity: every tetrahedron whose circumsphere holds q, grown from the first.
        let mut cavity = vec![first];
        let mut in_cavity: HashMap<u32, ()> = HashMap::from([(first, ())]);
        let mut i = 0;
        while i < cavity.len() {
            let t = cavity[i];
            for k in 0..4 {
                let n = self.nbrs[t as usize][k];
                if n != NONE && !in_cavity.contains_key(&n) && self.in_sphere(n, &q) {
                    in_cavity.insert(n, ());
                    cavity.push(n);
                }
            }
            i += 1;
        }
        // One new tetrahedron per boundary face: the cavity tetrahedron with the vertex
        // opposite that face replaced by q (q lies on that vertex's side of the face).
        let mut made = Vec::new();
        let mut faces: HashMap<(u32, u32), (u32, usize)> = HashMap::new();
        for &t in &cavity {
            for k in 0..4 {
                let n = self.nbrs[t as usize][k];
                if n != NONE && in_cavity.contains_key(&n) {
                    continue;
                }
                let mut verts = self.tets[t as usize];
                verts[k] = ip;
                let mut nb = [NONE; 4];
                nb[k] = n;
                let new = self.add(verts, nb);
                if n != NONE {
                    let slot = self.nbrs[n as usize].iter().position(|&x| x == t)?;
                    self.nbrs[n as usize][slot] = new;
                }
                // The three faces through q: the face opposite vertex m holds q and the two
                // vertices other than m and q; the tetrahedron across it shares that pair.
                for m in 0..4 {
                    if m == k {
                        continue;
                    }
                    let others: Vec<u32> = (0..4)
                        .filter(|&x| x != m && x != k)
                        .map(|x| verts[x])
                        .collect();
                    let key = (others[0].min(others[1]), others[0].max(others[1]));
                    match faces.remove(&key) {
                        Some((other, slot)) => {
                            self.nbrs[new as usize][m] = other;
                            self.nbrs[other as usize][slot] = new;
                        }
                        None => {
                            faces.insert(key, (new, m));
                        }
                    }
                }
                made.push(new);
            }
        }
        if !faces.is_empty() {
            return None;
        }
        for &t in &cavity {
            self.alive[t as usize] = false;
            self.free.push(t);
        }
        made.first().copied()
    }
}

/// The Delaunay tetrahedra of `points` (vertex indices, positively oriented).
pub fn tetrahedralize(points: &[[f64; 3]]) -> Result<Vec<[u32; 4]>, DelaunayError> {
    let n = points.len();
    if n < 4 || points.iter().flatten().any(|v| !v.is_finite()) {
        return Err(DelaunayError::TooFewPoints(n));
    }
    let (lo, hi) = crate::sample::order::bounding_box(points);
    let span = (0..3)
        .map(|k| hi[k] - lo[k])
        .fold(0.0, f64::max)
        .max(1e-300);
    let mid: Vec<f64> = (0..3).map(|k| 0.5 * (lo[k] + hi[k])).collect();
    // A tetrahedron far larger than the points: exact predicates make its size harmless.
    let big = 1e4 * span;
    let mut pts = points.to_vec();
    let sup = [
        [mid[0] - big, mid[1] - big, mid[2] - big],
        [mid[0] + big, mid[1] - big, mid[2] - big],
        [mid[0], mid[1] + big, mid[2] - big],
        [mid[0], mid[1], mid[2] + big],
    ];
    pts.extend_from_slice(&sup);
    let s = n as u32;
    let mut mesh = Mesh {
        pts,
        tets: Vec::with_capacity(7 * n),
        nbrs: Vec::with_capacity(7 * n),
        alive: Vec::with_capacity(7 * n),
        free: Vec::new(),
    };
    let mut first = [s, s + 1, s + 2, s + 3];
    if mesh.orient(&first) < 0.0 {
        first.swap(0, 1);
    }
    let mut last = mesh.add(first, [NONE; 4]);

    let order = crate::sample::order::morton_order_of(points);
    for &i in &order {
        last = mesh
            .insert(i, last)
            .ok_or(DelaunayError::Degenerate(i as usize))?;
    }
    Ok((0..mesh.tets.len())
        .filter(|&t| mesh.alive[t] && mesh.tets[t].iter().all(|&v| v < s))
        .map(|t| mesh.tets[t])
        .collect())
}

/// The edges of the Delaunay tetrahedralization, each once as `(i, j)` with `i < j`, sorted.
pub fn delaunay_edges(points: &[[f64; 3]]) -> Result<Vec<(u32, u32)>, DelaunayError> {
    let tets = tetrahedralize(points)?;
    let mut edges: Vec<(u32, u32)> = Vec::with_capacity(tets.len() * 2);
    for t in &tets {
        for a in 0..4 {
            for b in a + 1..4 {
                edges.push((t[a].min(t[b]), t[a].max(t[b])));
            }
        }
    }
    edges.sort_unstable();
    edges.dedup();
    Ok(edges)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_cube_of_eight_points() {
        // Cube corners perturbed off the cospherical position.
        let mut pts = Vec::new();
        for i in 0..8 {
            let p = [(i & 1) as f64, ((i >> 1) & 1) as f64, ((i >> 2) & 1) as f64];
            pts.push([
                p[0] + 1e-3 * i as f64,
                p[1] - 7e-4 * (i * i) as f64,
                p[2] + 3e-4 * i as f64,
            ]);
        }
        let tets = tetrahedralize(&pts).unwrap();
        let pm: Vec<[f64; 3]> = pts.clone();
        let vol: f64 = tets
            .iter()
            .map(|t| {
                let p = |k: usize| nalgebra::Vector3::from(pm[t[k] as usize]);
                (p(1) - p(0))
                    .cross(&(p(2) - p(0)))
                    .dot(&(p(3) - p(0)))
                    .abs()
                    / 6.0
            })
            .sum();
        // The tetrahedra tile the convex hull (≈ the unit cube).
        assert!((vol - 1.0).abs() < 0.02, "volume {vol}");
        for t in &tets {
            for (i, q) in pts.iter().enumerate() {
                if !t.contains(&(i as u32)) {
                    let p = |k: usize| c(&pts[t[k] as usize]);
                    assert!(insphere(p(0), p(1), p(2), p(3), c(q)) <= 0.0);
                }
            }
        }
    }
}
