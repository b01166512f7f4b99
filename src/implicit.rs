//! Implicit quasi-static check of the elastic regime (model.md §9).
//!
//! The intact beam network, linearised at the bonding configuration, is a linear elastic
//! frame: `K u = f` with 6 degrees of freedom per grain (displacement and small rotation
//! vector) and `K` assembled from the same 12×12 element the dynamics uses
//! ([`stiffness_matrix`], paper Eqs. 5–7 at zero deformation). With the boundary conditions of
//! the compression test — bottom layer fixed, top layer displaced by `δ = ε H0` downwards,
//! neither rotating, side free — the free degrees of freedom solve
//! `K_ff u_f = −K_fc u_c` (faer's sparse Cholesky; the system is Jacobi-scaled first, since
//! translations and rotations differ in units by many orders). The reaction on the top layer
//! gives the implicit Young's modulus `E = σ/ε`, `σ = F_z/(π D0²/4)` as in paper Eq. 10.
//!
//! The solution is linear in `ε`, so each beam's axial strain and bending angles are `a ε` and
//! `c ε`, and its breaking criterion (paper Eq. 8) at strain `ε` is `(aε/ε_th)² + cε/Θ_th`
//! for elongated beams (`a > 0`); the smallest `ε` at which one reaches 1 is the predicted
//! first-break strain.
//!
//! The solution also gives the sample's sideways swelling ([`LateralExpansion`]): in each
//! tenth of the height and at the waist, the least-squares radial strain of the free grains
//! over the axial strain — the network's Poisson ratio between frictionless platens, the
//! barrel between clamps.
//!
//! Grains with no intact beam are held out (counted); a cluster of grains bonded to neither
//! layer makes `K` singular and is reported as such before any factorisation.
//!
//! Where the compression lets the layers move sideways ([`Sideways`]: the top layer as one
//! body, or every layer grain on its own between frictionless platens), their horizontal
//! displacements are unknowns too, with no force on them at equilibrium; the vertical ones
//! and the rotations stay prescribed. Where the top layer turns as one rigid body
//! (`compression.top_layer_tilts`), its small rotation `θ` about its centre of mass `C` is
//! three unknowns more: each of its grains moves by `u + θ × (r − C)` and turns by `θ`, the
//! body in equilibrium of force and moment.

use std::time::Instant;

use faer::linalg::solvers::Solve;
use faer::sparse::linalg::solvers::{Llt, SymbolicLlt};
use faer::sparse::{SparseColMat, Triplet};
use faer::{Mat, Side};
use nalgebra::Vector3;
use serde::Serialize;

use crate::analysis::lsq::fit_line;
use crate::bonds::beam::{BendingAngle, BreakThresholds, BreakingScope, stiffness_matrix};
use crate::bonds::network::BeamNetwork;
use crate::compression::{Compression, Observer, Role, StressPoint};
use crate::engine::BeamBreak;
use crate::error::Error;

/// The least single-curvature stiffness `ρ` the check assembles (`bonds.uniform_bending`,
/// [`crate::bonds::beam`]). The paper's beam read literally (`ρ = 0`) has no stiffness for
/// ends turned against each other, so a grain held by a single beam can move sideways while
/// turning at no cost: a mechanism, which makes `K_ff` singular although the load-bearing
/// network is determinate (the loads, from the clamped layers, do no work on it). A floor of
/// 10⁻⁶ of the Euler–Bernoulli stiffness makes `K_ff` positive definite wherever it is for
/// `ρ = 1` (a motion that strains no beam at `ρ > 0` is rigid) and gives the mechanism the
/// displacement of the limit `ρ → 0`; the rest of the solution moves by ≈ 10⁻⁶ of itself, far
/// inside the check's tolerances. For `ρ ≥ 10⁻⁶` nothing changes.
pub const SINGLE_CURVATURE_FLOOR: f64 = 1e-6;

/// The section of beam `b` as the check assembles it: the network's, its single-curvature
/// stiffness raised to [`SINGLE_CURVATURE_FLOOR`].
pub fn assembled_section(net: &BeamNetwork, b: usize) -> crate::bonds::beam::BeamSection {
    let section = net.section(b);
    let rho = section.uniform_bending.max(SINGLE_CURVATURE_FLOOR);
    section.with_uniform_bending(rho)
}

/// The solution of the clamped network at one strain.
#[derive(Debug, Clone)]
pub struct ElasticSolution {
    /// The strain solved for (compression positive).
    pub strain: f64,
    /// Unknowns of the linear system (6 per free, bonded grain; 2 per layer grain, or layer,
    /// that slides sideways).
    pub dofs: usize,
    /// Stored nonzeros of the matrix's lower triangle.
    pub nonzeros: usize,
    /// Grains with no intact beam, held out of the system.
    pub held_out: usize,
    /// Axial force the sample exerts on the top layer, N (positive in compression).
    pub reaction_n: f64,
    /// Implicit Young's modulus `σ/ε`, Pa.
    pub modulus_pa: f64,
    /// Displacement of every grain, m (zero for the held-out and bottom grains).
    pub displacement: Vec<Vector3<f64>>,
    /// Small rotation vector of every grain, rad.
    pub rotation: Vec<Vector3<f64>>,
    /// Whether each grain's displacement was solved for (free and bonded).
    pub unknown: Vec<bool>,
    /// Elastic energy `½ uᵀ K u`, J.
    pub energy_j: f64,
    /// Seconds of the symbolic analysis.
    pub symbolic_secs: f64,
    /// Seconds of the numeric factorisation.
    pub factor_secs: f64,
    /// Seconds of the triangular solves.
    pub solve_secs: f64,
}

/// How the grains of the layers may move sideways and turn, as in the compression
/// (`compression.top_layer_slides`, `compression.frictionless_platens`,
/// `compression.top_layer_tilts`); vertically their layer moves as prescribed.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Sideways {
    /// Both layers clamped, the paper's protocol.
    #[default]
    Clamped,
    /// The top layer translates sideways as one rigid body: two unknowns that its grains share.
    TopLayer,
    /// Every grain of both layers translates sideways on its own (frictionless platens): two
    /// unknowns each. Nothing then holds a bonded cluster from sliding sideways as a whole,
    /// which deforms no beam; the first layer grain of each cluster is held to fix that
    /// translation, and [`solve_compression`] moves each cluster back so that its centre of
    /// mass keeps its place, as in the dynamics, where no sideways force acts from outside.
    Grains,
    /// The top layer turns as one rigid body about its centre of mass (three unknowns its
    /// grains share), and with `slides` translates sideways too (two more); the bottom layer
    /// stays clamped. The centre is the masses' ([`Layers::masses`]), else the grains'
    /// centroid.
    TopBody {
        /// Whether the body also translates sideways.
        slides: bool,
    },
}

impl Sideways {
    /// The sideways freedom of the layers that `c` (a compression section) gives.
    pub fn of(c: &crate::config::CompressionConfig) -> Self {
        if c.frictionless_platens {
            Sideways::Grains
        } else if c.top_layer_tilts {
            Sideways::TopBody {
                slides: c.top_layer_slides,
            }
        } else if c.top_layer_slides {
            Sideways::TopLayer
        } else {
            Sideways::Clamped
        }
    }
}

/// Degrees of freedom of the problem: for each free grain its first unknown (6
/// consecutive), for each layer grain that slides its first sideways unknown (x, then y;
/// shared by the grains of a layer that slides as one body), `None` where clamped or held
/// out. The free grains are numbered first, in grain order.
struct Dofs {
    first: Vec<Option<usize>>,
    sideways: Vec<Option<usize>>,
    /// The top layer's rigid body: its first rotation unknown (3 consecutive), for each of
    /// its grains.
    turns: Vec<Option<usize>>,
    /// The bonded cluster of each grain (a representative grain).
    cluster: Vec<usize>,
    count: usize,
    held_out: usize,
}

impl Dofs {
    /// The unknown of grain `i`'s local degree of freedom `k` (0–2 displacement, 3–5 rotation).
    fn index(&self, i: usize, k: usize) -> Option<usize> {
        match (self.first[i], self.sideways[i]) {
            (Some(f), _) => Some(f + k),
            (None, Some(f)) if k < 2 => Some(f + k),
            _ => None,
        }
    }

    /// The unknowns that grain `i`'s local degree of freedom `k` is made of, with their
    /// coefficients, and whether the degree of freedom also carries a prescribed part: a
    /// single unknown of coefficient 1 unless the grain turns with the top layer, where a
    /// displacement is `u_k + (θ × d)_k` (`d` the grain's offset from the body's centre) and
    /// a rotation `θ_k`.
    fn terms(&self, i: usize, k: usize, d: &Vector3<f64>) -> Terms {
        let mut t = Terms::default();
        let Some(th) = self.turns[i] else {
            if let Some(g) = self.index(i, k) {
                t.push(g, 1.0);
            } else {
                t.prescribed = true;
            }
            return t;
        };
        if k >= 3 {
            t.push(th + k - 3, 1.0);
            return t;
        }
        if k < 2
            && let Some(s) = self.sideways[i]
        {
            t.push(s + k, 1.0);
        }
        // (θ × d)_k = θ_{k+1} d_{k+2} − θ_{k+2} d_{k+1}, indices mod 3.
        let (k1, k2) = ((k + 1) % 3, (k + 2) % 3);
        t.push(th + k1, d[k2]);
        t.push(th + k2, -d[k1]);
        t.prescribed = true;
        t
    }
}

/// The unknowns of one local degree of freedom (at most three), with their coefficients.
#[derive(Debug, Clone, Copy, Default)]
struct Terms {
    items: [(usize, f64); 3],
    len: usize,
    /// Whether the degree of freedom carries a prescribed displacement too (a clamped one, or
    /// one of the turning top layer).
    prescribed: bool,
}

impl Terms {
    fn push(&mut self, g: usize, c: f64) {
        self.items[self.len] = (g, c);
        self.len += 1;
    }

    fn iter(&self) -> impl Iterator<Item = (usize, f64)> + '_ {
        self.items[..self.len].iter().copied()
    }
}

/// Numbers the unknowns and rejects clusters bonded to neither clamped layer.
fn number_dofs(net: &BeamNetwork, roles: &[Role], sideways: Sideways) -> Result<Dofs, Error> {
    let n = roles.len();
    let mut parent: Vec<usize> = (0..n).collect();
    fn find(parent: &mut [usize], mut i: usize) -> usize {
        while parent[i] != i {
            parent[i] = parent[parent[i]];
            i = parent[i];
        }
        i
    }
    let mut bonded = vec![false; n];
    for b in (0..net.len()).filter(|&b| net.intact[b]) {
        let (i, j) = (net.a[b] as usize, net.b[b] as usize);
        bonded[i] = true;
        bonded[j] = true;
        let (ri, rj) = (find(&mut parent, i), find(&mut parent, j));
        if ri != rj {
            parent[ri.max(rj)] = ri.min(rj);
        }
    }
    let mut anchored = vec![false; n];
    for i in (0..n).filter(|&i| roles[i] != Role::Free) {
        let r = find(&mut parent, i);
        anchored[r] = true;
    }
    let mut floating = 0;
    let mut clusters = std::collections::BTreeSet::new();
    for i in (0..n).filter(|&i| roles[i] == Role::Free && bonded[i]) {
        let r = find(&mut parent, i);
        if !anchored[r] {
            floating += 1;
            clusters.insert(r);
        }
    }
    if floating > 0 {
        return Err(Error::Setup(format!(
            "the stiffness matrix is singular: {floating} grains in {} clusters are bonded to \
             neither clamped layer (a floating cluster can move as a rigid body)",
            clusters.len()
        )));
    }
    let mut first = vec![None; n];
    let mut count = 0;
    let mut held_out = 0;
    for i in 0..n {
        if !bonded[i] {
            held_out += 1;
        } else if roles[i] == Role::Free {
            first[i] = Some(count);
            count += 6;
        }
    }
    let mut lateral = vec![None; n];
    let mut turns = vec![None; n];
    // The bonded grains of the top layer, which share its unknowns when it moves as one body.
    let top: Vec<usize> = (0..n)
        .filter(|&i| roles[i] == Role::Top && bonded[i])
        .collect();
    fn share(top: &[usize], slot: &mut [Option<usize>], count: &mut usize, k: usize) {
        if !top.is_empty() {
            for &i in top {
                slot[i] = Some(*count);
            }
            *count += k;
        }
    }
    match sideways {
        Sideways::Clamped => {}
        Sideways::TopBody { slides } => {
            share(&top, &mut turns, &mut count, 3);
            if slides {
                share(&top, &mut lateral, &mut count, 2);
            }
        }
        Sideways::TopLayer => share(&top, &mut lateral, &mut count, 2),
        Sideways::Grains => {
            let mut held = vec![false; n];
            for i in (0..n).filter(|&i| roles[i] != Role::Free && bonded[i]) {
                let r = find(&mut parent, i);
                if held[r] {
                    lateral[i] = Some(count);
                    count += 2;
                } else {
                    held[r] = true;
                }
            }
        }
    }
    let cluster = (0..n).map(|i| find(&mut parent, i)).collect();
    Ok(Dofs {
        first,
        sideways: lateral,
        turns,
        cluster,
        count,
        held_out,
    })
}

/// Solves the intact network of `net` at bonding positions `positions` with the clamped
/// layers of `roles` for the strain `strain` of a sample of height `height_m` and diameter
/// `diameter_m`.
pub fn solve_clamped(
    net: &BeamNetwork,
    positions: &[Vector3<f64>],
    roles: &[Role],
    height_m: f64,
    diameter_m: f64,
    strain: f64,
) -> Result<ElasticSolution, Error> {
    let layers = Layers {
        roles,
        sideways: Sideways::Clamped,
        masses: None,
    };
    solve_layers(net, positions, &layers, height_m, diameter_m, strain)
}

/// The layers of a linear problem: each grain's role, how the layers' grains may move
/// sideways, and (for [`Sideways::Grains`]) the grains' masses, kg, by which each cluster is
/// moved back to keep its centre of mass (`None`: the held grain of each cluster stays put).
#[derive(Debug, Clone, Copy)]
pub struct Layers<'a> {
    /// Each grain's role.
    pub roles: &'a [Role],
    /// How the layers' grains may move sideways.
    pub sideways: Sideways,
    /// The grains' masses, kg.
    pub masses: Option<&'a [f64]>,
}

/// [`solve_clamped`] with the layers' sideways freedom of `layers`.
pub fn solve_layers(
    net: &BeamNetwork,
    positions: &[Vector3<f64>],
    layers: &Layers,
    height_m: f64,
    diameter_m: f64,
    strain: f64,
) -> Result<ElasticSolution, Error> {
    let roles = layers.roles;
    let dofs = number_dofs(net, roles, layers.sideways)?;
    let n = roles.len();
    // Prescribed displacement of each clamped grain (rotations zero).
    let delta = strain * height_m;
    let prescribed = |i: usize| -> Vector3<f64> {
        match roles[i] {
            Role::Top => Vector3::new(0.0, 0.0, -delta),
            _ => Vector3::zeros(),
        }
    };
    let beams: Vec<usize> = (0..net.len()).filter(|&b| net.intact[b]).collect();
    let element = |b: usize| {
        let (i, j) = (net.a[b] as usize, net.b[b] as usize);
        let axis = (positions[j] - positions[i]).normalize();
        stiffness_matrix(&assembled_section(net, b), &axis)
    };
    // The turning top layer's centre: its grains' centre of mass (or centroid).
    let centre = {
        let top = (0..n).filter(|&i| roles[i] == Role::Top);
        let (sum, weight) = top.fold((Vector3::zeros(), 0.0), |(s, w), i| {
            let m = layers.masses.map_or(1.0, |m| m[i]);
            (s + m * positions[i], w + m)
        });
        if weight > 0.0 {
            sum / weight
        } else {
            Vector3::zeros()
        }
    };
    let offset = |g: usize| positions[g] - centre;
    // The unknowns of local DOF k (0..12) of beam b.
    let global = |b: usize, k: usize| -> Terms {
        let g = if k < 6 { net.a[b] } else { net.b[b] } as usize;
        dofs.terms(g, k % 6, &offset(g))
    };
    // The diagonal first, for the Jacobi scaling.
    let mut diag = vec![0.0; dofs.count];
    let mut rhs = vec![0.0; dofs.count];
    let mut triplets = Vec::with_capacity(beams.len() * 78);
    let kes: Vec<_> = beams.iter().map(|&b| element(b)).collect();
    for (&b, ke) in beams.iter().zip(&kes) {
        for k in 0..12 {
            for (g, c) in global(b, k).iter() {
                diag[g] += ke[(k, k)] * c * c;
            }
        }
    }
    let scale: Vec<f64> = diag.iter().map(|&d| 1.0 / d.sqrt()).collect();
    for (&b, ke) in beams.iter().zip(&kes) {
        let known = [prescribed(net.a[b] as usize), prescribed(net.b[b] as usize)];
        let terms: [Terms; 12] = std::array::from_fn(|k| global(b, k));
        for r in 0..12 {
            for (gr, cr) in terms[r].iter() {
                for (c, tc) in terms.iter().enumerate() {
                    for (gc, cc) in tc.iter() {
                        if gc <= gr {
                            triplets.push(Triplet::new(
                                gr,
                                gc,
                                ke[(r, c)] * cr * cc * scale[gr] * scale[gc],
                            ));
                        }
                    }
                    // A prescribed part: translations carry the layer's displacement.
                    if tc.prescribed && c % 6 < 3 {
                        let u = known[c / 6][c % 3];
                        rhs[gr] -= ke[(r, c)] * cr * u * scale[gr];
                    }
                }
            }
        }
    }
    let matrix =
        SparseColMat::<usize, f64>::try_new_from_triplets(dofs.count, dofs.count, &triplets)
            .map_err(|e| Error::Setup(format!("cannot assemble the stiffness matrix: {e:?}")))?;
    drop(triplets);
    let nonzeros = matrix.compute_nnz();
    // From the unknowns (scaled) to the solution: the displacement field, the reaction on the
    // top layer (the force the beams exert on it, −(K u) over its grains) and the energy
    // ½ uᵀ K u, beam by beam.
    let finish = |x: &[f64], nonzeros: usize, (symbolic_secs, factor_secs, solve_secs)| {
        let mut displacement = vec![Vector3::zeros(); n];
        let mut rotation = vec![Vector3::zeros(); n];
        for i in 0..n {
            match dofs.first[i] {
                Some(f) => {
                    displacement[i] = Vector3::from_fn(|k, _| x[f + k] * scale[f + k]);
                    rotation[i] = Vector3::from_fn(|k, _| x[f + 3 + k] * scale[f + 3 + k]);
                }
                None => {
                    displacement[i] = prescribed(i);
                    if let Some(f) = dofs.sideways[i] {
                        displacement[i].x = x[f] * scale[f];
                        displacement[i].y = x[f + 1] * scale[f + 1];
                    }
                    if let Some(f) = dofs.turns[i] {
                        let theta = Vector3::from_fn(|k, _| x[f + k] * scale[f + k]);
                        displacement[i] += theta.cross(&offset(i));
                        rotation[i] = theta;
                    }
                }
            }
        }
        if let (Sideways::Grains, Some(masses)) = (layers.sideways, layers.masses) {
            // Each cluster back to its centre of mass (a rigid translation: no beam changes).
            let mut sums = vec![(Vector3::zeros(), 0.0); n];
            for i in (0..n).filter(|&i| dofs.first[i].is_some() || roles[i] != Role::Free) {
                let e = &mut sums[dofs.cluster[i]];
                e.0 += masses[i] * displacement[i];
                e.1 += masses[i];
            }
            for i in (0..n).filter(|&i| dofs.first[i].is_some() || roles[i] != Role::Free) {
                let (moment, mass) = sums[dofs.cluster[i]];
                displacement[i].x -= moment.x / mass;
                displacement[i].y -= moment.y / mass;
            }
        }
        let mut reaction_n = 0.0;
        let mut energy_j = 0.0;
        for (&b, ke) in beams.iter().zip(&kes) {
            let (i, j) = (net.a[b] as usize, net.b[b] as usize);
            let mut u = nalgebra::SVector::<f64, 12>::zeros();
            u.fixed_rows_mut::<3>(0).copy_from(&displacement[i]);
            u.fixed_rows_mut::<3>(3).copy_from(&rotation[i]);
            u.fixed_rows_mut::<3>(6).copy_from(&displacement[j]);
            u.fixed_rows_mut::<3>(9).copy_from(&rotation[j]);
            let f = ke * u;
            energy_j += 0.5 * u.dot(&f);
            if roles[i] == Role::Top {
                reaction_n -= f[2];
            }
            if roles[j] == Role::Top {
                reaction_n -= f[8];
            }
        }
        let area = 0.25 * std::f64::consts::PI * diameter_m * diameter_m;
        ElasticSolution {
            strain,
            dofs: dofs.count,
            nonzeros,
            held_out: dofs.held_out,
            reaction_n,
            modulus_pa: reaction_n / area / strain,
            displacement,
            rotation,
            unknown: dofs.first.iter().map(Option::is_some).collect(),
            energy_j,
            symbolic_secs,
            factor_secs,
            solve_secs,
        }
    };
    let t = Instant::now();
    if dofs.count == 0 {
        // Every grain is clamped or held out: nothing to solve.
        return Ok(finish(&[], 0, (0.0, 0.0, 0.0)));
    }
    let symbolic = SymbolicLlt::try_new(matrix.symbolic(), Side::Lower)
        .map_err(|e| Error::Setup(format!("symbolic Cholesky analysis failed: {e:?}")))?;
    let symbolic_secs = t.elapsed().as_secs_f64();
    let t = Instant::now();
    let llt = Llt::try_new_with_symbolic(symbolic, matrix.as_ref(), Side::Lower).map_err(|e| {
        Error::Setup(format!(
            "the stiffness matrix is not positive definite ({e}); a grain or cluster may be \
             free to move without deforming a beam"
        ))
    })?;
    let factor_secs = t.elapsed().as_secs_f64();
    let t = Instant::now();
    let b = Mat::from_fn(dofs.count, 1, |i, _| rhs[i]);
    let x = llt.solve(&b);
    let solve_secs = t.elapsed().as_secs_f64();
    let x: Vec<f64> = (0..dofs.count).map(|i| x[(i, 0)]).collect();
    Ok(finish(
        &x,
        nonzeros,
        (symbolic_secs, factor_secs, solve_secs),
    ))
}
impl ElasticSolution {
    /// The same solution at another strain (the problem is linear).
    pub fn scaled(&self, strain: f64) -> ElasticSolution {
        let k = strain / self.strain;
        ElasticSolution {
            strain,
            reaction_n: self.reaction_n * k,
            displacement: self.displacement.iter().map(|u| u * k).collect(),
            rotation: self.rotation.iter().map(|u| u * k).collect(),
            energy_j: self.energy_j * k * k,
            unknown: self.unknown.clone(),
            ..*self
        }
    }
}

/// How far the sample swells sideways as it is shortened, in the linear solution: in each
/// slab of its height, the radial strain of the free grains over the axial strain — the
/// network's Poisson ratio where nothing holds the ends (frictionless platens), and the
/// barrel between clamped layers, which hold the ends' grains and leave the waist free.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct LateralExpansion {
    /// `ε_r / ε` in each tenth of the height (from the lowest grain's underside) at the
    /// grains' initial positions, bottom to top (NaN where a tenth holds fewer than three
    /// free grains).
    pub by_tenth: Vec<f64>,
    /// `ε_r / ε` over the middle fifth of the height (0.4–0.6 `H0`), the waist.
    pub middle: f64,
}

/// The least-squares radial strain `ε_r` of the grains `members` about their own centre:
/// `u⊥ = ε_r (p − p̄) + t` over their horizontal positions `p` and displacements `u⊥`, so that
/// a sideways translation `t` of the set or a turn about the axis (normal to `p − p̄`) does not
/// count. NaN for fewer than three grains. Used for the implicit solution here and for
/// explicit runs alike.
pub fn radial_strain(
    positions: &[Vector3<f64>],
    displacements: &[Vector3<f64>],
    members: &[usize],
) -> f64 {
    if members.len() < 3 {
        return f64::NAN;
    }
    let n = members.len() as f64;
    let flat = |v: &Vector3<f64>| nalgebra::Vector2::new(v.x, v.y);
    let mean = |v: &[Vector3<f64>]| {
        members
            .iter()
            .map(|&i| flat(&v[i]))
            .sum::<nalgebra::Vector2<f64>>()
            / n
    };
    let (p_mean, u_mean) = (mean(positions), mean(displacements));
    let (mut num, mut den) = (0.0, 0.0);
    for &i in members {
        let p = flat(&positions[i]) - p_mean;
        num += (flat(&displacements[i]) - u_mean).dot(&p);
        den += p.norm_squared();
    }
    num / den
}

/// The radial strain, per unit axial strain, of the free grains of `sol` whose initial
/// heights (`positions[i].z`) lie in `[lo, hi)` ([`radial_strain`]).
pub fn radial_strain_ratio(
    sol: &ElasticSolution,
    positions: &[Vector3<f64>],
    lo: f64,
    hi: f64,
) -> f64 {
    let inside: Vec<usize> = (0..positions.len())
        .filter(|&i| sol.unknown[i] && positions[i].z >= lo && positions[i].z < hi)
        .collect();
    radial_strain(positions, &sol.displacement, &inside) / sol.strain
}

impl LateralExpansion {
    /// The profile of `sol` over a sample whose grains started at `positions`, its bottom at
    /// height `bottom` and its height `height` (m).
    pub fn of(sol: &ElasticSolution, positions: &[Vector3<f64>], bottom: f64, height: f64) -> Self {
        let slab = |a: f64, b: f64| {
            radial_strain_ratio(sol, positions, bottom + a * height, bottom + b * height)
        };
        LateralExpansion {
            by_tenth: (0..10)
                .map(|k| slab(k as f64 / 10.0, (k + 1) as f64 / 10.0))
                .collect(),
            middle: slab(0.4, 0.6),
        }
    }
}

/// The implicit side of the check for a compression set up but not yet run: the linear
/// solution at the check strain, `fraction` of the predicted first-break strain (of `ε_th`
/// when no beam would break).
#[derive(Debug, Clone)]
pub struct ImplicitCheck {
    /// The solution at `check_strain`.
    pub solution: ElasticSolution,
    /// Predicted first-break strain and beam.
    pub predicted: Option<(f64, usize)>,
    /// Strain of the comparison.
    pub check_strain: f64,
    /// The sample's sideways swelling in the solution.
    pub lateral: LateralExpansion,
}

impl ImplicitCheck {
    /// Solves the network of `c` and predicts its first break.
    pub fn new(c: &Compression, fraction: f64) -> Result<Self, Error> {
        let thresholds = &c.engine.params().thresholds;
        let unit = solve_compression(c, thresholds.strain)?;
        let predicted =
            predicted_first_break_with(c.engine.net(), &c.initial_positions, &unit, |b| {
                c.engine.beam_thresholds(b)
            });
        let check_strain = fraction * predicted.map_or(thresholds.strain, |p| p.0);
        // The sample's bottom: its lowest grain's underside (as its height is measured).
        let radius = &c.engine.bodies().radius;
        let bottom = c
            .initial_positions
            .iter()
            .zip(radius)
            .map(|(p, r)| p.z - r)
            .fold(f64::INFINITY, f64::min);
        let lateral = LateralExpansion::of(&unit, &c.initial_positions, bottom, c.height_m);
        Ok(ImplicitCheck {
            solution: unit.scaled(check_strain),
            predicted,
            check_strain,
            lateral,
        })
    }

    /// The implicit side alone, before the explicit run `c` has started (its keys NaN or
    /// `None`).
    pub fn implicit_side(&self, c: &Compression) -> ElasticCheck {
        ElasticCheck {
            lateral_expansion: Some(self.lateral.clone()),
            ..compare(
                &self.solution,
                self.predicted,
                &[],
                None,
                None,
                self.check_strain,
                c.strain_at(c.schedule.ramp_steps as f64),
            )
        }
    }

    /// Compares with the explicit run `c`: its stress–strain curve and what `probe` saw.
    pub fn compare(
        &self,
        c: &Compression,
        curve: &[StressPoint],
        probe: &ExplicitProbe,
    ) -> ElasticCheck {
        ElasticCheck {
            lateral_expansion: Some(self.lateral.clone()),
            ..compare(
                &self.solution,
                self.predicted,
                curve,
                probe.at_check.as_ref(),
                probe.first_break,
                self.check_strain,
                c.strain_at(c.schedule.ramp_steps as f64),
            )
        }
    }
}

/// Solves the network of a compression set up but not yet run, its layers held as the
/// compression holds them ([`Sideways::of`]).
pub fn solve_compression(c: &Compression, strain: f64) -> Result<ElasticSolution, Error> {
    check_supported(&c.config().compression)?;
    let layers = Layers {
        roles: &c.roles,
        sideways: Sideways::of(&c.config().compression),
        masses: Some(&c.engine.bodies().mass),
    };
    solve_layers(
        c.engine.net(),
        &c.initial_positions,
        &layers,
        c.height_m,
        c.diameter_m,
        strain,
    )
}

/// Whether the check can solve the layers of `c` (a compression section): not platens with
/// friction, whose stick and slip are not linear.
pub fn check_supported(c: &crate::config::CompressionConfig) -> Result<(), Error> {
    if c.platen_grains_turn {
        return Err(Error::Setup(
            "the elastic check holds the layer grains' orientations; it does not solve layer \
             grains that turn (compression.platen_grains_turn): run with --no-elastic-check"
                .into(),
        ));
    }
    if c.platen_friction > 0.0 {
        return Err(Error::Setup(
            "the elastic check solves clamped or frictionless platens, not platens with \
             friction (compression.platen_friction): run with --no-elastic-check"
                .into(),
        ));
    }
    Ok(())
}

/// A beam's axial strain and larger end angle `Θ` (by `angle`, as the breaking criterion
/// reads it) in the linear solution.
pub fn beam_deformation(
    net: &BeamNetwork,
    positions: &[Vector3<f64>],
    sol: &ElasticSolution,
    b: usize,
    angle: BendingAngle,
) -> (f64, f64) {
    let (i, j) = (net.a[b] as usize, net.b[b] as usize);
    let chord = positions[j] - positions[i];
    let l0 = chord.norm();
    let x = chord / l0;
    let du = sol.displacement[j] - sol.displacement[i];
    let axial = x.dot(&du) / l0;
    // The chord turns by ψ = x̂ × Δu / l0; each end's bending angle is its rotation relative
    // to the chord, perpendicular to the beam (the co-rotated θ of the element).
    let psi = x.cross(&du) / l0;
    let perp = |w: Vector3<f64>| {
        let t = w - psi;
        (t - x * x.dot(&t)).norm()
    };
    let bend = perp(sol.rotation[i]).max(perp(sol.rotation[j]));
    // The relative twist of the two ends about the chord (the element's φ, linearised).
    let twist = x.dot(&(sol.rotation[j] - sol.rotation[i]));
    (axial, angle.end_angle_sq(bend * bend, twist).sqrt())
}

/// The strain (compression positive) at which the first intact beam's criterion reaches 1
/// in the linear solution, and that beam; `None` if no beam can break (none is elongated or
/// bent, as the thresholds' scope requires).
pub fn predicted_first_break(
    net: &BeamNetwork,
    positions: &[Vector3<f64>],
    sol: &ElasticSolution,
    thresholds: &BreakThresholds,
) -> Option<(f64, usize)> {
    predicted_first_break_with(net, positions, sol, |_| *thresholds)
}

/// [`predicted_first_break`] with each beam's own thresholds, `thresholds(beam)`.
pub fn predicted_first_break_with(
    net: &BeamNetwork,
    positions: &[Vector3<f64>],
    sol: &ElasticSolution,
    thresholds: impl Fn(usize) -> BreakThresholds,
) -> Option<(f64, usize)> {
    let mut best: Option<(f64, usize)> = None;
    for b in (0..net.len()).filter(|&b| net.intact[b]) {
        let th = thresholds(b);
        let (axial, bend) = beam_deformation(net, positions, sol, b, th.bending_angle);
        // Per unit strain; the deformation grows in proportion to the strain, so the beam's
        // criterion is `qa s² + qc s` at strain `s`.
        let a = axial / sol.strain;
        let stretch = match th.scope {
            BreakingScope::Elongated if a <= 0.0 => continue,
            BreakingScope::BendingAlways => a.max(0.0),
            _ => a,
        };
        let mut qa = (stretch / th.strain).powi(2);
        if th.scope == BreakingScope::Signed && stretch < 0.0 {
            qa = -qa;
        }
        let qc = bend / sol.strain / th.angle;
        // Under `bending_always` a compressed beam's bending threshold grows with its
        // compression (`bonds.compression_strengthening`), and it has no stretch term:
        // `qc s/(1 + k s) = 1`, reached at `s = 1/(qc − k)` only if the bend outgrows it.
        let k = th.compression_strengthening * (-a) / th.strain;
        if th.scope == BreakingScope::BendingAlways && a < 0.0 && k > 0.0 {
            if qc > k {
                let s = 1.0 / (qc - k);
                if best.is_none_or(|(bs, _)| s < bs) {
                    best = Some((s, b));
                }
            }
            continue;
        }
        let disc = qc * qc + 4.0 * qa;
        if qc <= 0.0 && qa <= 0.0 || disc < 0.0 {
            // Never reaches 1 (a compressed beam strengthened faster than it bends).
            continue;
        }
        // Smallest positive root of qa s² + qc s − 1 = 0 (stable form).
        let s = 2.0 / (qc + disc.sqrt());
        if best.is_none_or(|(bs, _)| s < bs) {
            best = Some((s, b));
        }
    }
    best
}

/// The comparison of the implicit solution with an explicit run (`elastic_check.json`; keys
/// and meanings in docs/outputs.md).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ElasticCheck {
    /// Strain of the comparison (before the first break).
    pub check_strain: f64,
    /// Implicit Young's modulus, Pa.
    pub implicit_modulus_pa: f64,
    /// Explicit modulus: least-squares slope of the run's σ(ε) from the end of the loading
    /// ramp to the first break (the whole elastic stretch, so that it averages over the
    /// elastic waves reverberating between the layers), Pa.
    pub explicit_modulus_pa: f64,
    /// `|E_explicit − E_implicit| / E_implicit`.
    pub modulus_rel_diff: f64,
    /// The modulus of the whole run's curve (`youngs_modulus_pa` of summary.json, fitted
    /// between `modulus_fit_low` and `modulus_fit_high` of the peak stress), Pa; only from
    /// `crackle run`, which goes past the peak.
    pub curve_modulus_pa: Option<f64>,
    /// `|E_curve − E_implicit| / E_implicit`, when `curve_modulus_pa` is known.
    pub curve_modulus_rel_diff: Option<f64>,
    /// `‖u_explicit − u_implicit‖ / ‖u_implicit‖` over the free, bonded grains at the check
    /// strain (translations).
    pub displacement_rel_l2: f64,
    /// Predicted first-break strain from the linear solution.
    pub predicted_first_break_strain: f64,
    /// Beam predicted to break first.
    pub predicted_first_break_beam: Option<usize>,
    /// Strain of the first break in the explicit run (NaN if none broke).
    pub explicit_first_break_strain: f64,
    /// Beam that broke first in the explicit run.
    pub explicit_first_break_beam: Option<usize>,
    /// `(explicit − predicted) / predicted` first-break strain.
    pub first_break_rel_diff: f64,
    /// Unknowns of the linear system.
    pub dofs: usize,
    /// Stored nonzeros of the lower triangle.
    pub nonzeros: usize,
    /// Grains with no beam, held out.
    pub held_out_particles: usize,
    /// Seconds of the symbolic analysis.
    pub symbolic_secs: f64,
    /// Seconds of the numeric factorisation.
    pub factor_secs: f64,
    /// Seconds of the triangular solves.
    pub solve_secs: f64,
    /// The sample's sideways swelling per unit shortening in the implicit solution, by
    /// tenth of the height and at the waist (`None` where only the bare comparison was made).
    pub lateral_expansion: Option<LateralExpansion>,
}

/// Relative L2 difference of the explicit displacements `explicit` (per grain) from the
/// implicit ones scaled to the same strain, over the free grains with a degree of freedom.
pub fn displacement_rel_l2(sol: &ElasticSolution, explicit: &[Vector3<f64>], strain: f64) -> f64 {
    let k = strain / sol.strain;
    let (mut num, mut den) = (0.0, 0.0);
    for i in (0..sol.unknown.len()).filter(|&i| sol.unknown[i]) {
        let u = sol.displacement[i] * k;
        num += (explicit[i] - u).norm_squared();
        den += u.norm_squared();
    }
    (num / den).sqrt()
}

/// Watches an explicit run for the check: the grains' displacements when the strain first
/// reaches `check_strain`, and the first break. Passes everything on to `inner`; asks the
/// run to stop after the first break when `stop_at_first_break` is set.
pub struct ExplicitProbe<'a> {
    inner: &'a mut dyn Observer,
    check_strain: f64,
    stop_at_first_break: bool,
    /// Strain and displacements at the check (`None` until reached).
    pub at_check: Option<(f64, Vec<Vector3<f64>>)>,
    /// Strain and beam of the first break.
    pub first_break: Option<(f64, usize)>,
}

impl<'a> ExplicitProbe<'a> {
    /// A probe capturing the state at `check_strain`, forwarding to `inner`.
    pub fn new(inner: &'a mut dyn Observer, check_strain: f64, stop_at_first_break: bool) -> Self {
        ExplicitProbe {
            inner,
            check_strain,
            stop_at_first_break,
            at_check: None,
            first_break: None,
        }
    }
}

impl Observer for ExplicitProbe<'_> {
    fn step(&mut self, run: &Compression, breaks: &[BeamBreak]) -> Result<(), Error> {
        if self.at_check.is_none() && run.strain() >= self.check_strain {
            let u = run
                .engine
                .bodies()
                .motion
                .pos
                .iter()
                .zip(&run.initial_positions)
                .map(|(p, p0)| p - p0)
                .collect();
            self.at_check = Some((run.strain(), u));
        }
        if self.first_break.is_none()
            && let Some(b) = breaks.first()
        {
            self.first_break = Some((run.strain_at(b.step as f64), b.beam as usize));
        }
        self.inner.step(run, breaks)
    }

    fn record(&mut self, run: &Compression, point: &StressPoint) -> Result<(), Error> {
        self.inner.record(run, point)
    }

    fn stop_requested(&mut self) -> bool {
        (self.stop_at_first_break && self.first_break.is_some() && self.at_check.is_some())
            || self.inner.stop_requested()
    }
}

impl ElasticCheck {
    /// The check in one line: moduli, displacements, first breaks.
    pub fn line(&self) -> String {
        format!(
            "E implicit {:.3} GPa vs explicit {:.3} GPa ({:+.2} %), displacement L2 {:.2} %, first break predicted at ε = {:.6} vs {:.6} ({:+.1} %)",
            self.implicit_modulus_pa * 1e-9,
            self.explicit_modulus_pa * 1e-9,
            100.0 * (self.explicit_modulus_pa / self.implicit_modulus_pa - 1.0),
            100.0 * self.displacement_rel_l2,
            self.predicted_first_break_strain,
            self.explicit_first_break_strain,
            100.0 * self.first_break_rel_diff
        ) + &self.lateral_expansion.as_ref().map_or(String::new(), |l| {
            format!(", radial/axial strain at the waist {:.3}", l.middle)
        })
    }

    /// Adds the modulus of the whole run's curve.
    pub fn with_curve_modulus(mut self, modulus_pa: f64) -> Self {
        self.curve_modulus_pa = Some(modulus_pa);
        self.curve_modulus_rel_diff =
            Some((modulus_pa - self.implicit_modulus_pa).abs() / self.implicit_modulus_pa);
        self
    }
}

/// Compares the implicit solution `sol` (its first-break prediction `predicted`) with the
/// explicit run's curve `curve` and what `probe` saw; the explicit modulus is fitted from
/// `ramp_strain` (the end of the loading ramp) to the first break.
pub fn compare(
    sol: &ElasticSolution,
    predicted: Option<(f64, usize)>,
    curve: &[StressPoint],
    probe_at_check: Option<&(f64, Vec<Vector3<f64>>)>,
    probe_first_break: Option<(f64, usize)>,
    check_strain: f64,
    ramp_strain: f64,
) -> ElasticCheck {
    let end = probe_first_break.map_or(f64::INFINITY, |b| b.0);
    let (x, y): (Vec<f64>, Vec<f64>) = curve
        .iter()
        .filter(|p| p.strain >= ramp_strain && p.strain < end)
        .map(|p| (p.strain, p.stress_pa))
        .unzip();
    let explicit_modulus_pa = fit_line(&x, &y, None).map_or(f64::NAN, |f| f.slope);
    let displacement = probe_at_check.map_or(f64::NAN, |(s, u)| displacement_rel_l2(sol, u, *s));
    let predicted_strain = predicted.map_or(f64::NAN, |p| p.0);
    let explicit_strain = probe_first_break.map_or(f64::NAN, |b| b.0);
    ElasticCheck {
        check_strain,
        implicit_modulus_pa: sol.modulus_pa,
        explicit_modulus_pa,
        modulus_rel_diff: (explicit_modulus_pa - sol.modulus_pa).abs() / sol.modulus_pa,
        curve_modulus_pa: None,
        curve_modulus_rel_diff: None,
        displacement_rel_l2: displacement,
        predicted_first_break_strain: predicted_strain,
        predicted_first_break_beam: predicted.map(|p| p.1),
        explicit_first_break_strain: explicit_strain,
        explicit_first_break_beam: probe_first_break.map(|b| b.1),
        first_break_rel_diff: (explicit_strain - predicted_strain) / predicted_strain,
        dofs: sol.dofs,
        nonzeros: sol.nonzeros,
        held_out_particles: sol.held_out,
        symbolic_secs: sol.symbolic_secs,
        factor_secs: sol.factor_secs,
        solve_secs: sol.solve_secs,
        lateral_expansion: None,
    }
}
