//! Contacts between unbonded grains (paper Eq. 1, model.md §4): the damped Hertz law
//! `F = k_p (ξ^{3/2} + A √ξ ξ̇)` along the line of centres, `ξ = R_i + R_j − r_ij > 0`,
//! `k_p = 2 E_p √R_eff / (3(1 − ν_p²))`, `1/R_eff = 1/R_i + 1/R_j`; the dashpot never pulls
//! (the force is clipped at zero). Pairs bonded by an intact beam feel no contact force; a
//! pair whose beam broke becomes a contact candidate.
//!
//! Candidates come from a Verlet list: all unbonded pairs closer than `R_i + R_j + skin`,
//! found with one cell grid per size class of grains (radii a factor 2 apart: with a radius
//! ratio of 20 a one-level grid sized for the largest grain would scan hundreds of small
//! grains per real pair) and rebuilt when some grain has moved half a skin since the last
//! build. A tangential Cundall–Strack spring with a Coulomb cap (`μ F_n`) acts when
//! `friction > 0`; its accumulated displacement is kept per pair, across rebuilds.
//!
//! Where a beam broke between grains that did not touch (`l0 > R_i + R_j`, a Delaunay edge
//! across a pore), [`BrokenContact`] says what the pair feels: the spheres' Hertz contact
//! (the paper's words, the default), or a contact from the beam's rest length, `ξ = l0 − r_ij`
//! (the cracked cement still filling the gap: it bears compression and friction, not tension).

use nalgebra::Vector3;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

/// The tangential force between unbonded grains in contact.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum TangentialLaw {
    /// A Cundall–Strack spring on the accumulated tangential displacement, capped at
    /// `μ F_n` (static friction: grains can stick).
    Spring,
    /// Viscous Coulomb friction `F_t = −γ v_t` capped at `μ F_n` (Pöschel & Schwager's
    /// GranDyn, the code the paper cites): no sticking, the force vanishes with the sliding
    /// speed.
    Viscous,
}

/// What a pair whose beam broke feels when pressed together (`bonds.broken_contact`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum BrokenContact {
    /// The Hertz contact of the two spheres, `ξ = R_i + R_j − r_ij` (paper §II.B: grains whose
    /// beam has broken "interact via Hertz contacts"). Default.
    #[default]
    Spheres,
    /// A Hertz contact from the beam's rest length where it exceeds the radii, `ξ = max(l0,
    /// R_i + R_j) − r_ij`: the cracked cement between grains that never touched stays in the
    /// gap, so that a beam broken while compressed goes on bearing its compression (and its
    /// friction) instead of letting the pair fall through the gap.
    RestLength,
}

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
    /// The tangential law. Default [`TangentialLaw::Spring`].
    pub tangential_law: TangentialLaw,
    /// `γ` of the viscous law as a fraction of `m_red/Δt`.
    pub tangential_viscosity: f64,
    /// Rolling friction `μ_r`: the relative rolling of two grains in contact is resisted by
    /// a moment `−γ_r ω_roll` capped at `μ_r R_eff F_n`; 0 for none.
    pub rolling_friction: f64,
    /// `γ_r` as a fraction of `I_red/Δt`.
    pub rolling_viscosity: f64,
}

/// The viscous Coulomb force of a contact: `−γ v_t` capped at `μ F_n`. Returns the force on
/// grain i for the tangential relative velocity `v_t` of its contact point.
pub fn viscous_friction(v_t: &Vector3<f64>, gamma: f64, mu: f64, f_normal: f64) -> Vector3<f64> {
    let mut f = -*v_t * gamma;
    let limit = mu * f_normal;
    let magnitude = f.norm();
    if magnitude > limit {
        f *= limit / magnitude;
    }
    f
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

/// The Hertz law's denominator `3(1 − ν²)` of particles of Poisson ratio `poisson` (paper
/// Eq. 1: `k_p = 2 E √R_eff / (3(1 − ν²))`).
fn hertz_denominator(poisson: f64) -> f64 {
    3.0 * (1.0 - poisson * poisson)
}

/// `k_p = 2 E √R_eff / (3(1 − ν²))` of a pair of radii `r_i`, `r_j` (paper Eq. 1).
pub fn hertz_stiffness(youngs: f64, poisson: f64, r_i: f64, r_j: f64) -> f64 {
    let r_eff = r_i * r_j / (r_i + r_j);
    2.0 * youngs * r_eff.sqrt() / hertz_denominator(poisson)
}

/// `2 E / (3(1 − ν²))`, the Hertz stiffness without its `√R_eff`: the sedimentation keeps it
/// per run and multiplies by each pair's `√R_eff` ([`hertz_stiffness`] is the same law, its
/// product associated as it always was, so that neither the packings nor the compression
/// change a bit; a unit test holds the two within an ulp or two).
pub fn hertz_prefactor(youngs: f64, poisson: f64) -> f64 {
    2.0 * youngs / hertz_denominator(poisson)
}

/// The normal force magnitude of the damped Hertz law (≥ 0) at overlap `xi > 0` closing at
/// rate `xi_dot`.
pub fn hertz_normal(k: f64, damping: f64, xi: f64, xi_dot: f64) -> f64 {
    let sq = xi.sqrt();
    (k * (xi * sq + damping * sq * xi_dot)).max(0.0)
}

/// The Verlet list of contact candidates.
#[derive(Debug, Clone, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct ContactList {
    /// Candidate pairs `(i, j)`, `i < j`, sorted.
    pub pairs: Vec<(u32, u32)>,
    /// Positions at the last build.
    pub built_at: Vec<Vector3<f64>>,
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
                .any(|(p, q)| (p - q).norm_squared() > Self::reach2(skin))
    }

    /// The squared distance a grain may move from where the list was built before the list
    /// is stale: half the skin, squared.
    pub fn reach2(skin: f64) -> f64 {
        0.25 * skin * skin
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
        (self.offsets, self.incidence) = incidence_index(n, pairs.len(), |k| pairs[k]);
    }

    /// Rebuilds the list: unbonded pairs (as told by `bonded`) closer than `R_i + R_j + skin`,
    /// and the unbonded pairs `extra` (sorted or not; those whose contact begins farther out,
    /// [`BrokenContact::RestLength`], found by the caller).
    pub fn rebuild(
        &mut self,
        pos: &[Vector3<f64>],
        radius: &[f64],
        skin: f64,
        bonded: impl Fn(u32, u32) -> bool + Sync,
        extra: &[(u32, u32)],
    ) {
        let n = pos.len();
        let levels = Levels::build(pos, radius, skin);
        let mut pairs: Vec<(u32, u32)> = (0..n)
            .into_par_iter()
            .flat_map_iter(|i| {
                let mut mine = Vec::new();
                // A pair is found from its grain of the smaller class, in the other's grid
                // (within one class, from the smaller index).
                let own = levels.class_of[i];
                for (l, level) in levels.levels.iter().enumerate().skip(own) {
                    let reach = radius[i] + level.r_max + skin;
                    level.for_each_within(&pos[i], reach, |j| {
                        if l == own && j <= i as u32 {
                            return;
                        }
                        let reach = radius[i] + radius[j as usize] + skin;
                        let (a, b) = ((i as u32).min(j), (i as u32).max(j));
                        if (pos[i] - pos[j as usize]).norm_squared() < reach * reach
                            && !bonded(a, b)
                        {
                            mine.push((a, b));
                        }
                    });
                }
                mine.sort_unstable();
                mine
            })
            .collect();
        if !extra.is_empty() {
            pairs.extend_from_slice(extra);
            pairs.sort_unstable();
            pairs.dedup();
        } else {
            pairs.sort_unstable();
        }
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

/// One size class of grains in a cell grid whose cells are `2 r_max + skin` wide, stored as
/// compressed rows (cell starts and grain ids, in grain order within a cell).
#[derive(Debug, Clone)]
struct Level {
    r_max: f64,
    cell: f64,
    origin: Vector3<f64>,
    dims: [usize; 3],
    start: Vec<u32>,
    ids: Vec<u32>,
}

impl Level {
    fn coord(&self, p: &Vector3<f64>, k: usize) -> usize {
        let c = ((p[k] - self.origin[k]) / self.cell).floor();
        (c.max(0.0) as usize).min(self.dims[k] - 1)
    }

    fn build(members: &[u32], pos: &[Vector3<f64>], r_max: f64, skin: f64) -> Self {
        let mut lo = Vector3::repeat(f64::INFINITY);
        let mut hi = Vector3::repeat(f64::NEG_INFINITY);
        for &i in members {
            lo = lo.inf(&pos[i as usize]);
            hi = hi.sup(&pos[i as usize]);
        }
        // Cells hold the level's largest pair reach, and are no finer than about one grain of
        // the level per cell (a sparse level of small grains needs no fine grid).
        let span = hi - lo;
        let per_grain = (span.x.max(skin) * span.y.max(skin) * span.z.max(skin)
            / members.len().max(1) as f64)
            .cbrt();
        let cell = (2.0 * r_max + skin).max(per_grain);
        let dims = [0, 1, 2].map(|k| ((span[k] / cell).floor() as usize + 1).max(1));
        let mut level = Level {
            r_max,
            cell,
            origin: lo,
            dims,
            start: vec![0; dims[0] * dims[1] * dims[2] + 1],
            ids: vec![0; members.len()],
        };
        let cell_of = |level: &Level, p: &Vector3<f64>| {
            (level.coord(p, 2) * dims[1] + level.coord(p, 1)) * dims[0] + level.coord(p, 0)
        };
        for &i in members {
            let c = cell_of(&level, &pos[i as usize]);
            level.start[c + 1] += 1;
        }
        for c in 0..level.start.len() - 1 {
            level.start[c + 1] += level.start[c];
        }
        let mut fill = level.start.clone();
        for &i in members {
            let c = cell_of(&level, &pos[i as usize]);
            level.ids[fill[c] as usize] = i;
            fill[c] += 1;
        }
        level
    }

    /// Calls `f` with every grain of the level in the cells that meet the cube of half-width
    /// `reach` around `p` (a superset of the grains closer than `reach`), in a fixed order.
    fn for_each_within(&self, p: &Vector3<f64>, reach: f64, mut f: impl FnMut(u32)) {
        let lo = p - Vector3::repeat(reach);
        let hi = p + Vector3::repeat(reach);
        let (a, b) = (
            [0, 1, 2].map(|k| self.coord(&lo, k)),
            [0, 1, 2].map(|k| self.coord(&hi, k)),
        );
        for z in a[2]..=b[2] {
            for y in a[1]..=b[1] {
                let row = (z * self.dims[1] + y) * self.dims[0];
                let (s, e) = (self.start[row + a[0]], self.start[row + b[0] + 1]);
                for &id in &self.ids[s as usize..e as usize] {
                    f(id);
                }
            }
        }
    }
}

/// The grains sorted into size classes a factor 2 apart in radius, one grid each: a small
/// grain looks for small partners in a fine grid and for large ones in a coarse grid that
/// holds only the large grains, instead of scanning cells sized for the largest grain. With a
/// radius ratio of 20 that is five classes.
#[derive(Debug, Clone)]
struct Levels {
    levels: Vec<Level>,
    /// Index in `levels` of each grain's class.
    class_of: Vec<usize>,
}

impl Levels {
    fn build(pos: &[Vector3<f64>], radius: &[f64], skin: f64) -> Self {
        let r_min = radius.iter().cloned().fold(f64::INFINITY, f64::min);
        let class = |r: f64| ((r / r_min).log2().floor().max(0.0) as usize).min(15);
        let mut members: Vec<Vec<u32>> = vec![Vec::new(); 16];
        for (i, &r) in radius.iter().enumerate() {
            members[class(r)].push(i as u32);
        }
        let mut class_of = vec![0; radius.len()];
        let mut levels = Vec::new();
        for m in members.iter().filter(|m| !m.is_empty()) {
            for &i in m {
                class_of[i as usize] = levels.len();
            }
            let r_max = m.iter().map(|&i| radius[i as usize]).fold(0.0, f64::max);
            levels.push(Level::build(m, pos, r_max, skin));
        }
        Levels { levels, class_of }
    }
}

/// The incidence index of `len` pairs of `n` grains (`pair(k)` the grains of pair `k`): for
/// grain `i`, `incidence[offsets[i]..offsets[i + 1]]` lists its pairs in pair order, each with
/// `true` where the grain is the pair's first. The one index of both the beams (the engine)
/// and the contact candidates, so that each grain sums its loads in the same fixed order
/// whatever the thread count.
pub(crate) fn incidence_index(
    n: usize,
    len: usize,
    pair: impl Fn(usize) -> (u32, u32),
) -> (Vec<usize>, Vec<(u32, bool)>) {
    let mut count = vec![0usize; n + 1];
    for k in 0..len {
        let (a, b) = pair(k);
        count[a as usize + 1] += 1;
        count[b as usize + 1] += 1;
    }
    for i in 0..n {
        count[i + 1] += count[i];
    }
    let mut fill = count.clone();
    let mut incidence = vec![(0u32, false); 2 * len];
    for k in 0..len {
        let (a, b) = pair(k);
        for (end, first) in [(a, true), (b, false)] {
            incidence[fill[end as usize]] = (k as u32, first);
            fill[end as usize] += 1;
        }
    }
    (count, incidence)
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{RngExt, SeedableRng};

    /// The two spellings of the Hertz stiffness are one law: `2 E √R_eff / (3(1 − ν²))` and
    /// the sedimentation's prefactor times `√R_eff` agree to two ulps, and both are exactly 1
    /// for `E = 3/2`, `ν = 0`, `R_eff = 1`.
    #[test]
    fn the_hertz_stiffness_is_its_prefactor_times_the_root_of_the_reduced_radius() {
        for (e, nu, ri, rj) in [
            (3e9, 0.2, 1e-4, 2e-4),
            (6e9, 0.3, 3.3e-5, 7.1e-4),
            (1.0, 0.0, 1.0, 1.0),
        ] {
            let r_eff: f64 = ri * rj / (ri + rj);
            let a = hertz_stiffness(e, nu, ri, rj);
            let b = hertz_prefactor(e, nu) * r_eff.sqrt();
            assert!((a - b).abs() <= 2.0 * f64::EPSILON * a, "{a} against {b}");
        }
        // E = 3/2, ν = 0: k = 2 · 1.5 · √R_eff / 3 = √R_eff.
        assert_eq!(hertz_prefactor(1.5, 0.0), 1.0);
        assert_eq!(hertz_stiffness(1.5, 0.0, 2.0, 2.0), 1.0);
    }

    #[test]
    fn the_size_class_grids_find_exactly_the_pairs_in_reach() {
        // 3 000 grains with radii 1–20 scattered in a box: every pair closer than
        // R_i + R_j + skin and not "bonded" (here: i + j divisible by 7), and no other.
        let mut rng = rand_pcg::Pcg64::seed_from_u64(5);
        let n = 3000;
        let pos: Vec<Vector3<f64>> = (0..n)
            .map(|_| {
                Vector3::new(
                    rng.random::<f64>(),
                    rng.random::<f64>(),
                    2.0 * rng.random::<f64>(),
                ) * 200.0
            })
            .collect();
        let radius: Vec<f64> = (0..n).map(|_| 20f64.powf(rng.random::<f64>())).collect();
        let skin = 0.5;
        let bonded = |a: u32, b: u32| (a + b).is_multiple_of(7);
        let mut list = ContactList::default();
        list.rebuild(&pos, &radius, skin, bonded, &[]);
        let mut expect = Vec::new();
        for i in 0..n {
            for j in i + 1..n {
                let reach = radius[i] + radius[j] + skin;
                if (pos[i] - pos[j]).norm_squared() < reach * reach && !bonded(i as u32, j as u32) {
                    expect.push((i as u32, j as u32));
                }
            }
        }
        assert!(
            expect.len() > 1000,
            "{} pairs: the test needs more",
            expect.len()
        );
        assert_eq!(list.pairs, expect);
        // Incidence lists every pair once from each side.
        assert_eq!(list.incidence.len(), 2 * expect.len());
    }
}
