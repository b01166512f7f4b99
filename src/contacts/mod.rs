//! Contacts between unbonded grains (paper Eq. 1, model.md §4): the damped Hertz law
//! `F = k_p (ξ^{3/2} + A √ξ ξ̇)` along the line of centres, `ξ = R_i + R_j − r_ij > 0`,
//! `k_p = 2 E_p √R_eff / (3(1 − ν_p²))`, `1/R_eff = 1/R_i + 1/R_j`; the dashpot never pulls
//! (the force is clipped at zero). Pairs bonded by an intact beam feel no contact force; a
//! pair whose beam broke becomes a contact candidate.
//!
//! Candidates come from a Verlet list: all unbonded pairs closer than `R_i + R_j + skin`,
//! found with a cell grid and rebuilt when some grain has moved half a skin since the last
//! build. A tangential Cundall–Strack spring with a Coulomb cap (`μ F_n`) acts when
//! `friction > 0`; its accumulated displacement is kept per pair, across rebuilds.

use nalgebra::Vector3;
use rayon::prelude::*;

use crate::sample::grid::Grid;

/// Parameters of the damped Hertz contacts.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ContactParams {
    /// Grains' Young's modulus `E_p`, Pa.
    pub youngs: f64,
    /// Grains' Poisson ratio `ν_p`.
    pub poisson: f64,
    /// Viscoelastic constant `A` of the dashpot, s.
    pub damping: f64,
    /// Verlet skin, m.
    pub skin: f64,
    /// Coulomb friction coefficient `μ` of the tangential force; 0 for none (as during
    /// sedimentation).
    pub friction: f64,
    /// Tangential stiffness as a fraction of the Hertz normal tangent stiffness
    /// `1.5 k_p √ξ`. The paper does not give it; 2/7 is the usual choice (equal normal and
    /// tangential oscillation periods for a sphere).
    pub tangential_ratio: f64,
}

/// The tangential (Cundall–Strack) force of a contact: a spring on the accumulated tangential
/// displacement `history` (updated in place), capped at `μ F_n` (sliding). `n` is the unit
/// normal from j to i, `v_t` the tangential relative velocity of the contact points.
/// Returns the force on grain i.
pub fn cundall_strack(
    history: &mut Vector3<f64>,
    n: &Vector3<f64>,
    v_t: &Vector3<f64>,
    dt: f64,
    k_t: f64,
    mu: f64,
    f_normal: f64,
) -> Vector3<f64> {
    // Keep the spring in the current tangent plane as the contact turns.
    *history -= n * n.dot(history);
    *history += v_t * dt;
    let mut f = -*history * k_t;
    let limit = mu * f_normal;
    let magnitude = f.norm();
    if magnitude > limit {
        f *= limit / magnitude;
        *history = -f / k_t;
    }
    f
}

/// `k_p = 2 E √R_eff / (3(1 − ν²))` of a pair of radii `r_i`, `r_j`.
pub fn hertz_stiffness(youngs: f64, poisson: f64, r_i: f64, r_j: f64) -> f64 {
    let r_eff = r_i * r_j / (r_i + r_j);
    2.0 * youngs * r_eff.sqrt() / (3.0 * (1.0 - poisson * poisson))
}

/// The normal force magnitude of the damped Hertz law (≥ 0) at overlap `xi > 0` closing at
/// rate `xi_dot`.
pub fn hertz_normal(k: f64, damping: f64, xi: f64, xi_dot: f64) -> f64 {
    let sq = xi.sqrt();
    (k * (xi * sq + damping * sq * xi_dot)).max(0.0)
}

/// The Verlet list of contact candidates.
#[derive(Debug, Clone, Default)]
pub struct ContactList {
    /// Candidate pairs `(i, j)`, `i < j`, sorted.
    pub pairs: Vec<(u32, u32)>,
    /// Positions at the last build.
    built_at: Vec<Vector3<f64>>,
    /// For grain i, `incidence[offsets[i]..offsets[i+1]]` lists its pairs (index, is first).
    pub offsets: Vec<usize>,
    /// See `offsets`.
    pub incidence: Vec<(u32, bool)>,
    /// Accumulated tangential displacement of each pair, m (kept across rebuilds).
    pub history: Vec<Vector3<f64>>,
}

impl ContactList {
    /// Whether some grain moved more than half the skin since the last build.
    pub fn stale(&self, pos: &[Vector3<f64>], skin: f64) -> bool {
        self.built_at.len() != pos.len()
            || pos
                .par_iter()
                .zip(&self.built_at)
                .any(|(p, q)| (p - q).norm_squared() > 0.25 * skin * skin)
    }

    /// Whether the list has been built at all.
    pub fn is_built(&self) -> bool {
        !self.built_at.is_empty()
    }

    /// Adds pairs `(i, j)`, `i < j`, that have just become unbonded (their beam broke), with
    /// no tangential history, keeping the list sorted; cheaper than a rebuild when only a few
    /// beams break. Pairs already listed are skipped. Does nothing before the first build
    /// (which will find them).
    pub fn insert_pairs(&mut self, new: &[(u32, u32)]) {
        if !self.is_built() || new.is_empty() {
            return;
        }
        let n = self.built_at.len();
        let mut add: Vec<(u32, u32)> = new.to_vec();
        add.sort_unstable();
        add.dedup();
        let mut pairs = Vec::with_capacity(self.pairs.len() + add.len());
        let mut history = Vec::with_capacity(self.pairs.len() + add.len());
        let mut o = 0;
        for p in add {
            while o < self.pairs.len() && self.pairs[o] < p {
                pairs.push(self.pairs[o]);
                history.push(self.history[o]);
                o += 1;
            }
            if o < self.pairs.len() && self.pairs[o] == p {
                continue;
            }
            pairs.push(p);
            history.push(Vector3::zeros());
        }
        pairs.extend_from_slice(&self.pairs[o..]);
        history.extend_from_slice(&self.history[o..]);
        self.pairs = pairs;
        self.history = history;
        self.index(n);
    }

    /// Rebuilds `offsets` and `incidence` from `pairs` for `n` grains.
    fn index(&mut self, n: usize) {
        let pairs = &self.pairs;
        let mut count = vec![0usize; n + 1];
        for &(a, b) in pairs {
            count[a as usize + 1] += 1;
            count[b as usize + 1] += 1;
        }
        for i in 0..n {
            count[i + 1] += count[i];
        }
        let mut fill = count.clone();
        let mut incidence = vec![(0u32, false); 2 * pairs.len()];
        for (k, &(a, b)) in pairs.iter().enumerate() {
            incidence[fill[a as usize]] = (k as u32, true);
            fill[a as usize] += 1;
            incidence[fill[b as usize]] = (k as u32, false);
            fill[b as usize] += 1;
        }
        self.offsets = count;
        self.incidence = incidence;
    }

    /// Rebuilds the list: unbonded pairs (as told by `bonded`) closer than `R_i + R_j + skin`.
    pub fn rebuild(
        &mut self,
        pos: &[Vector3<f64>],
        radius: &[f64],
        skin: f64,
        bonded: impl Fn(u32, u32) -> bool + Sync,
    ) {
        let n = pos.len();
        let r_max = radius.iter().cloned().fold(0.0, f64::max);
        let mut lo = Vector3::repeat(f64::INFINITY);
        let mut hi = Vector3::repeat(f64::NEG_INFINITY);
        for p in pos {
            lo = lo.inf(p);
            hi = hi.sup(p);
        }
        let centre = (lo + hi) * 0.5;
        let half = 0.5 * (hi.x - lo.x).max(hi.y - lo.y) + 1e-12;
        let cell = 2.0 * r_max + skin;
        let mut grid = Grid::new(half.max(cell), (hi.z - lo.z).max(cell), cell);
        let local = |p: &Vector3<f64>| [p.x - centre.x, p.y - centre.y, p.z - lo.z];
        for (i, p) in pos.iter().enumerate() {
            grid.insert(i as u32, local(p));
        }
        let mut pairs: Vec<(u32, u32)> = (0..n)
            .into_par_iter()
            .flat_map_iter(|i| {
                let mut mine = Vec::new();
                grid.for_each_near(local(&pos[i]), |j| {
                    let (a, b) = (i as u32, j);
                    if b > a {
                        let reach = radius[i] + radius[b as usize] + skin;
                        if (pos[i] - pos[b as usize]).norm_squared() < reach * reach
                            && !bonded(a, b)
                        {
                            mine.push((a, b));
                        }
                    }
                });
                mine.sort_unstable();
                mine
            })
            .collect();
        pairs.sort_unstable();
        // Carry the tangential history of the pairs that stay (both lists are sorted).
        let mut history = vec![Vector3::zeros(); pairs.len()];
        let mut o = 0;
        for (k, p) in pairs.iter().enumerate() {
            while o < self.pairs.len() && self.pairs[o] < *p {
                o += 1;
            }
            if o < self.pairs.len() && self.pairs[o] == *p {
                history[k] = self.history[o];
            }
        }
        self.history = history;
        self.pairs = pairs;
        self.index(n);
        self.built_at = pos.to_vec();
    }
}
