//! Fragments and the damage band (paper §IV, model.md §8).
//!
//! A fragment is a connected component of the grains over the intact beams: a single grain
//! whose beams all broke (or that never had one) is a fragment too. Fragments are listed by
//! decreasing mass; the first two are the "residues".
//!
//! The damage band is the slab between the two residues, taken at the grains' initial
//! positions (the reassembled sample of the paper's Fig. 4): its plane is the one across which
//! the residues lie farthest apart, its angle to the load axis `z` is `asin |n_z|` (0° for a
//! vertical band, 90° for a horizontal one), its width the distance across the plane over
//! which the grains outside the residues hold at least half the mass ([`damage_band`];
//! docs/model-choices.md, "How the band is measured"). Each residue's own face is measured too
//! ([`face_angles`]): on rough faces the plane of greatest gap is set by the few grains nearest
//! each other, and lies steeper than the faces (docs/model-choices.md, Question 51).

use nalgebra::{Matrix3, SymmetricEigen, Vector3};
use serde::Serialize;

use crate::bonds::network::BeamNetwork;
use crate::sample::grid::Grid;

/// The beams as the fragment analysis sees them: each beam's two grains and whether it is
/// intact (a run's record, or a live network).
#[derive(Debug, Clone, Copy)]
pub struct Links<'a> {
    /// Each beam's first grain.
    pub a: &'a [u32],
    /// Each beam's second grain.
    pub b: &'a [u32],
    /// Whether each beam is intact.
    pub intact: &'a [bool],
}

impl<'a> From<&'a BeamNetwork> for Links<'a> {
    fn from(net: &'a BeamNetwork) -> Self {
        Links {
            a: &net.a,
            b: &net.b,
            intact: &net.intact,
        }
    }
}

/// One fragment.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Fragment {
    /// Rank by mass, from 0 (the largest).
    pub id: usize,
    /// Grains in it.
    pub particles: usize,
    /// Mass, kg.
    pub mass_kg: f64,
    /// Mass over the sample's mass.
    pub mass_fraction: f64,
    /// Centre of mass at the grains' initial positions, m.
    pub centre: [f64; 3],
}

/// The fragments of a network, and each grain's fragment id.
#[derive(Debug, Clone, PartialEq)]
pub struct Fragments {
    /// By decreasing mass (ties by smallest grain index).
    pub list: Vec<Fragment>,
    /// Fragment id of each grain.
    pub of_grain: Vec<usize>,
}

/// How far the runs and `crackle analyze` count [`bridge_beams`]: the count matters where it is
/// small (halves tied by a beam or two; the most a study has reported is 91), and each unit of
/// flow is a breadth-first search over every intact beam, so an intact million-grain sample
/// counted to 1 000 took minutes after its run had stopped.
pub const BRIDGE_COUNT_CAP: usize = 100;

/// The fewest intact beams whose removal would separate, within fragment `fragment`, the
/// grains of the top layer `top` from those of the bottom layer `bottom` (a unit-capacity
/// max-flow between them, augmenting paths found breadth first), counted up to `cap`; `None`
/// if the fragment does not hold grains of both layers. A sample whose largest fragment holds
/// both layers by one beam has failed into two pieces that one beam still ties together: the
/// paper's definition (clusters "still connected by at least one beam") counts them as one.
pub fn bridge_beams(
    net: Links<'_>,
    of_grain: &[usize],
    fragment: usize,
    top: &[u32],
    bottom: &[u32],
    cap: usize,
) -> Option<usize> {
    let n = of_grain.len();
    let inside = |i: u32| of_grain[i as usize] == fragment;
    if !top.iter().any(|&i| inside(i)) || !bottom.iter().any(|&i| inside(i)) {
        return None;
    }
    // Nodes: the grains, a source (n) tied to the top grains, a sink (n + 1) to the bottom
    // ones, with a capacity the count never reaches; each intact beam inside the fragment two
    // arcs of capacity 1. Arc 2j is the j-th of `arcs()`, arc 2j + 1 its reverse. Built in
    // two passes, in 32-bit indices (12 bytes an arc pair and 12 more for its order, where a
    // list of the arcs first took 48 more: ≈ 0.35 GB at the end of a million-grain run).
    let (source, sink) = (n as u32, n as u32 + 1);
    let ample = i32::try_from(cap.saturating_add(1)).unwrap_or(i32::MAX);
    let arcs = || {
        let top = top
            .iter()
            .filter(|&&i| inside(i))
            .map(move |&i| (source, i, ample));
        let bottom = bottom
            .iter()
            .filter(|&&i| inside(i))
            .map(move |&i| (i, sink, ample));
        let beams = (0..net.a.len())
            .filter(|&k| net.intact[k] && inside(net.a[k]) && inside(net.b[k]))
            .map(|k| (net.a[k], net.b[k], 1));
        top.chain(bottom).chain(beams)
    };
    let mut start = vec![0u32; n + 3];
    let mut arc_count = 0usize;
    for (u, v, _) in arcs() {
        start[u as usize + 1] += 1;
        start[v as usize + 1] += 1;
        arc_count += 1;
    }
    for i in 0..n + 2 {
        start[i + 1] += start[i];
    }
    // The residual capacities and heads of the arcs, and each node's arcs in CSR order.
    let mut cap_of = Vec::with_capacity(2 * arc_count);
    let mut head = Vec::with_capacity(2 * arc_count);
    let mut order = vec![0u32; 2 * arc_count];
    let mut fill = start.clone();
    for (j, (u, v, c)) in arcs().enumerate() {
        // An undirected beam carries flow either way: its reverse arc has capacity 1 too.
        cap_of.extend([c, if c == 1 { 1 } else { 0 }]);
        head.extend([v, u]);
        let j = j as u32;
        order[fill[u as usize] as usize] = 2 * j;
        fill[u as usize] += 1;
        order[fill[v as usize] as usize] = 2 * j + 1;
        fill[v as usize] += 1;
    }
    drop(fill);
    let (source, sink) = (source as usize, sink as usize);
    let mut flow = 0;
    let mut via = vec![u32::MAX; n + 2];
    let mut queue = std::collections::VecDeque::new();
    while flow < cap {
        via.fill(u32::MAX);
        queue.clear();
        queue.push_back(source);
        via[source] = u32::MAX - 1;
        while let Some(u) = queue.pop_front() {
            if u == sink {
                break;
            }
            for &arc in &order[start[u] as usize..start[u + 1] as usize] {
                let v = head[arc as usize] as usize;
                if cap_of[arc as usize] > 0 && via[v] == u32::MAX {
                    via[v] = arc;
                    queue.push_back(v);
                }
            }
        }
        if via[sink] == u32::MAX {
            break;
        }
        // Unit capacities on the beams: each path carries one.
        let mut v = sink;
        while v != source {
            let arc = via[v] as usize;
            cap_of[arc] -= 1;
            cap_of[arc ^ 1] += 1;
            v = head[arc ^ 1] as usize;
        }
        flow += 1;
    }
    Some(flow)
}

fn find(parent: &mut [u32], mut i: u32) -> u32 {
    while parent[i as usize] != i {
        let p = parent[i as usize];
        parent[i as usize] = parent[p as usize];
        i = p;
    }
    i
}

/// Connected components of the grains over the intact beams of `net`, with masses `mass`
/// (kg) and positions `pos` (m) for the centres.
pub fn fragments(net: Links<'_>, mass: &[f64], pos: &[Vector3<f64>]) -> Fragments {
    let n = mass.len();
    let mut parent: Vec<u32> = (0..n as u32).collect();
    for k in 0..net.a.len() {
        if !net.intact[k] {
            continue;
        }
        let (ra, rb) = (find(&mut parent, net.a[k]), find(&mut parent, net.b[k]));
        if ra != rb {
            // The smaller index as root: the result does not depend on the beam order.
            let (lo, hi) = (ra.min(rb), ra.max(rb));
            parent[hi as usize] = lo;
        }
    }
    let root: Vec<u32> = (0..n as u32).map(|i| find(&mut parent, i)).collect();
    // Components in order of their smallest grain (the root), then sorted by mass.
    let mut slot = vec![usize::MAX; n];
    let mut comps: Vec<(usize, f64, Vector3<f64>)> = Vec::new();
    for i in 0..n {
        let r = root[i] as usize;
        if slot[r] == usize::MAX {
            slot[r] = comps.len();
            comps.push((0, 0.0, Vector3::zeros()));
        }
        let c = &mut comps[slot[r]];
        c.0 += 1;
        c.1 += mass[i];
        c.2 += pos[i] * mass[i];
    }
    let mut order: Vec<usize> = (0..comps.len()).collect();
    order.sort_by(|&a, &b| comps[b].1.total_cmp(&comps[a].1).then(a.cmp(&b)));
    let mut rank = vec![0; comps.len()];
    for (r, &c) in order.iter().enumerate() {
        rank[c] = r;
    }
    let total: f64 = mass.iter().sum();
    let list = order
        .iter()
        .enumerate()
        .map(|(r, &c)| {
            let (particles, m, mp) = comps[c];
            let centre = mp / m;
            Fragment {
                id: r,
                particles,
                mass_kg: m,
                mass_fraction: m / total,
                centre: [centre.x, centre.y, centre.z],
            }
        })
        .collect();
    let of_grain = (0..n).map(|i| rank[slot[root[i] as usize]]).collect();
    Fragments { list, of_grain }
}

/// Orientation, width and contents of the damage band: the slab between the two residues.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Band {
    /// Angle between the band's plane and the load axis, degrees (0 = vertical, 90 =
    /// horizontal).
    pub angle_deg: f64,
    /// Width of the slab, m: the distance across the plane over which the grains outside the
    /// two residues hold at least half the mass.
    pub width_m: f64,
    /// Width in mean grain diameters.
    pub width_diameters: f64,
    /// Unit normal of the plane (sign chosen with `n_z ≥ 0`).
    pub normal: [f64; 3],
    /// A point of the mid-plane of the slab, m.
    pub centre: [f64; 3],
    /// The gap between the residues across the plane, m: the distance between their faces,
    /// each the mean position across the plane of the 5 % of the residue's grains nearest
    /// the other (negative where they interlock).
    pub gap_m: f64,
    /// The gap in mean grain diameters.
    pub gap_diameters: f64,
    /// Mass fraction of the two residues' grains on the wrong side of the mid-plane: 0 for
    /// residues that a plane separates cleanly.
    pub misplaced_fraction: f64,
    /// Grains outside the two residues.
    pub particles: usize,
    /// The median, over the band, of the local angle of its mid-surface to the load axis,
    /// degrees: the surface half-way between the residues' facing faces, on columns of two
    /// mean diameters across the plane, each column's slope fitted over the columns within
    /// six diameters (see [`surface_angle`]). The plane's `angle_deg` for a flat band; the
    /// flanks' angle for a curved one (a cone reads as a layer across the load in
    /// `angle_deg`). NaN with fewer than [`SURFACE_MIN_COLUMNS`] columns.
    pub surface_angle_deg: f64,
    /// Angle of each residue's own face to the load axis, degrees, the upper residue's first:
    /// the least-squares plane of its grains facing the band (see [`face_angles`]). Both the
    /// plane's `angle_deg` for a band between parallel planar faces; NaN for a face of fewer
    /// than [`FACE_MIN_GRAINS`] grains.
    pub face_angles_deg: [f64; 2],
}

/// The mean of the smallest fraction `q` of `x` (reordered in place; at least one value).
fn low_mean(x: &mut [f64], q: f64) -> f64 {
    let k = ((x.len() as f64 * q).ceil() as usize).clamp(1, x.len());
    if k < x.len() {
        x.select_nth_unstable_by(k, |a, b| a.total_cmp(b));
    }
    x[..k].iter().sum::<f64>() / k as f64
}

/// The fraction of each residue, on the side facing the other, whose mean position sets the
/// residue's face: enough grains that the face of a rough residue is not one grain's.
const FACE_FRACTION: f64 = 0.05;

/// The faces of the point sets `a` and `b` across direction `n` (the mean projection of the
/// `FACE_FRACTION` of each nearest the other), and the gap between them: `(gap, a above b,
/// lower face, upper face)`.
fn gap_along(
    n: &Vector3<f64>,
    a: &[Vector3<f64>],
    b: &[Vector3<f64>],
    buf: &mut Vec<f64>,
) -> (f64, bool, f64, f64) {
    let mut face = |set: &[Vector3<f64>], sign: f64| {
        buf.clear();
        buf.extend(set.iter().map(|p| sign * n.dot(p)));
        sign * low_mean(buf, FACE_FRACTION)
    };
    // a above b: a's lowest against b's highest; and the other way round.
    let (a_lo, b_hi) = (face(a, 1.0), face(b, -1.0));
    let (b_lo, a_hi) = (face(b, 1.0), face(a, -1.0));
    let (up, down) = (a_lo - b_hi, b_lo - a_hi);
    if up >= down {
        (up, true, b_hi, a_lo)
    } else {
        (down, false, a_hi, b_lo)
    }
}

/// The unit vector at polar angle `theta` from `z` and azimuth `phi`.
fn direction(theta: f64, phi: f64) -> Vector3<f64> {
    Vector3::new(
        theta.sin() * phi.cos(),
        theta.sin() * phi.sin(),
        theta.cos(),
    )
}

/// The least mass fraction of the second residue for a band to be measured between it and the
/// first.
pub const MIN_SECOND_RESIDUE: f64 = 0.05;

/// The damage band as the slab between the two residues (the two largest fragments), at the
/// grains' initial positions `pos` (the reassembled sample of the paper's Fig. 4), with masses
/// `mass` and radii `radius`.
///
/// The plane is the one across which the residues lie farthest apart: the normal `n`
/// maximises the gap between the residues' faces, each face the mean projection on `n` of
/// the 5 % of the residue's grains nearest the other (a maximum-margin plane that a few
/// stray grains cannot tip, and that a rough face does not make jitter), found on a grid of
/// directions over the hemisphere and refined by pattern search. The
/// band's angle to the load axis is `asin |n_z|`. Across the plane, in bins of half a mean
/// diameter, the band is where the grains outside the two residues hold at least half the
/// mass, walking out from the middle of the gap; its width is the distance between the two
/// crossings of one half (interpolated). `None` with fewer than two fragments, a residue of
/// fewer than ten grains, or a second residue lighter than [`MIN_SECOND_RESIDUE`] of the
/// sample.
pub fn damage_band(
    frags: &Fragments,
    pos: &[Vector3<f64>],
    mass: &[f64],
    radius: &[f64],
) -> Option<Band> {
    let (a, b): (Vec<Vector3<f64>>, Vec<Vector3<f64>>) = {
        let pick = |id: usize| -> Vec<Vector3<f64>> {
            (0..pos.len())
                .filter(|&i| frags.of_grain[i] == id)
                .map(|i| pos[i])
                .collect()
        };
        (pick(0), pick(1))
    };
    if frags.list.len() < 2 || a.len() < 10 || b.len() < 10 {
        return None;
    }
    // A crumb beside one residue is no band (its "plane" would be noise).
    let total: f64 = mass.iter().sum();
    let second: f64 = (0..pos.len())
        .filter(|&i| frags.of_grain[i] == 1)
        .map(|i| mass[i])
        .sum();
    if second < MIN_SECOND_RESIDUE * total {
        return None;
    }
    let mut buf = Vec::with_capacity(a.len().max(b.len()));
    // A grid of directions over the hemisphere, about 3° apart, then a pattern search.
    let mut best = (f64::NEG_INFINITY, 0.0, 0.0);
    let step = 3f64.to_radians();
    let rings = (std::f64::consts::FRAC_PI_2 / step).ceil() as usize;
    for r in 0..=rings {
        let theta = r as f64 * step;
        let around = ((2.0 * std::f64::consts::PI * theta.sin() / step).ceil() as usize).max(1);
        for k in 0..around {
            let phi = 2.0 * std::f64::consts::PI * k as f64 / around as f64;
            let (g, ..) = gap_along(&direction(theta, phi), &a, &b, &mut buf);
            if g > best.0 {
                best = (g, theta, phi);
            }
        }
    }
    let mut h = step;
    while h > 0.01f64.to_radians() {
        let mut moved = false;
        for (dt, dp) in [(h, 0.0), (-h, 0.0), (0.0, h), (0.0, -h)] {
            let (theta, phi) = (best.1 + dt, best.2 + dp / best.1.sin().max(h));
            let (g, ..) = gap_along(&direction(theta, phi), &a, &b, &mut buf);
            if g > best.0 {
                best = (g, theta, phi);
                moved = true;
            }
        }
        if !moved {
            h *= 0.5;
        }
    }
    let mut n = direction(best.1, best.2);
    let (gap, a_up, lower, upper) = gap_along(&n, &a, &b, &mut buf);
    let mut mid = 0.5 * (lower + upper);
    if !a_up {
        // Residue 0 on the + side from here on.
        n = -n;
        mid = -mid;
    }
    let mean_d = 2.0 * radius.iter().sum::<f64>() / radius.len() as f64;
    // The profile across the plane: mass of the residues and of the rest per bin.
    let bin = 0.5 * mean_d;
    let s: Vec<f64> = pos.iter().map(|p| n.dot(p) - mid).collect();
    let (lo, hi) = s
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), &x| {
            (l.min(x), h.max(x))
        });
    let first = (lo / bin).floor() as i64;
    let bins = ((hi / bin).floor() as i64 - first + 1) as usize;
    let mut rest = vec![0.0; bins];
    let mut all = vec![0.0; bins];
    let mut misplaced = 0.0;
    let mut residues = 0.0;
    for i in 0..pos.len() {
        let k = ((s[i] / bin).floor() as i64 - first) as usize;
        all[k] += mass[i];
        match frags.of_grain[i] {
            0 | 1 => {
                residues += mass[i];
                if (frags.of_grain[i] == 0) != (s[i] >= 0.0) {
                    misplaced += mass[i];
                }
            }
            _ => rest[k] += mass[i],
        }
    }
    let fraction = |k: usize| {
        if all[k] > 0.0 { rest[k] / all[k] } else { 0.0 }
    };
    let centre_of = |k: usize| (first + k as i64) as f64 * bin + 0.5 * bin;
    // The band's middle: the bin near the middle of the gap (within two diameters of it, or
    // of the gap's half-width) where the rest holds the largest share of the mass.
    let reach = 0.5 * gap.max(0.0) + 2.0 * mean_d;
    let k_of = |x: f64| ((x / bin).floor() as i64 - first).clamp(0, bins as i64 - 1) as usize;
    let k0 = (k_of(-reach)..=k_of(reach))
        .max_by(|&a, &b| fraction(a).total_cmp(&fraction(b)).then(b.cmp(&a)))
        .unwrap_or(k_of(0.0));
    let peak = fraction(k0);
    let half = 0.5 * peak;
    // Walk out from there while the rest holds at least half its peak share; the edge is
    // where the share crosses that half, interpolated between bin centres (for a clean band,
    // where the rest is all the mass in the middle, where it crosses one half). No band where
    // the rest holds less than a fifth of the mass anywhere between the residues.
    let edge = |dir: i64| -> f64 {
        let mut k = k0 as i64;
        if peak < 0.2 {
            return 0.0;
        }
        loop {
            let next = k + dir;
            if next < 0 || next >= bins as i64 {
                return centre_of(k as usize) + dir as f64 * 0.5 * bin;
            }
            let (fk, fnext) = (fraction(k as usize), fraction(next as usize));
            if fnext < half {
                let t = (fk - half) / (fk - fnext);
                return centre_of(k as usize) + dir as f64 * t * bin;
            }
            k = next;
        }
    };
    let (up, down) = (edge(1), edge(-1));
    let width = (up - down).max(0.0);
    let centre_s = if width > 0.0 { 0.5 * (up + down) } else { 0.0 };
    // A point on the mid-plane: the centroid of all grains moved onto it.
    let centroid = pos.iter().sum::<Vector3<f64>>() / pos.len() as f64;
    let centre = centroid + n * (mid + centre_s - n.dot(&centroid));
    let surface_angle_deg = surface_angle(&n, &a, &b, mean_d);
    let mut normal = n;
    if normal.z < 0.0 {
        normal = -normal;
    }
    // The faces are looked for within four diameters beyond the band's half-width of its
    // mid-plane, so that a crack inside a residue is not taken for its face.
    let window = (normal, centre, 0.5 * width + FACE_WINDOW_DIAMETERS * mean_d);
    let faces = face_angles(frags, pos, radius, window);
    let mean_z = |set: &[Vector3<f64>]| set.iter().map(|p| p.z).sum::<f64>() / set.len() as f64;
    let face_angles_deg = if mean_z(&a) >= mean_z(&b) {
        faces
    } else {
        [faces[1], faces[0]]
    };
    Some(Band {
        surface_angle_deg,
        face_angles_deg,
        angle_deg: normal.z.abs().min(1.0).asin().to_degrees(),
        width_m: width,
        width_diameters: width / mean_d,
        normal: [normal.x, normal.y, normal.z],
        centre: [centre.x, centre.y, centre.z],
        gap_m: gap,
        gap_diameters: gap / mean_d,
        misplaced_fraction: if residues > 0.0 {
            misplaced / residues
        } else {
            f64::NAN
        },
        particles: frags.of_grain.iter().filter(|&&f| f >= 2).count(),
    })
}

/// Grains a residue's face needs for its plane; fewer give NaN.
pub const FACE_MIN_GRAINS: usize = 20;

/// How far beyond the band's half-width a face's grains are looked for, in mean diameters.
const FACE_WINDOW_DIAMETERS: f64 = 4.0;

/// A grain faces another fragment when one of its grains is nearer than this many times
/// their contact distance.
const FACE_NEAR: f64 = 1.2;

/// A face's grains further than this from its first fit, in mean diameters, are dropped
/// before the second.
const FACE_OUTLIER_DIAMETERS: f64 = 2.0;

/// The angles to the load axis (`z`, through `x = y = 0`), degrees, of the faces of residues 0
/// and 1, each the least-squares plane of the residue's grains that have a grain of another fragment nearer
/// than [`FACE_NEAR`] times their contact distance, leaving out those within a mean diameter
/// of the cylinder's side (the cylinder's radius the grains' largest reach from the axis) and
/// those outside `window` = (unit normal, point, half-width), a slab around the band's plane;
/// fitted again after dropping the grains more than [`FACE_OUTLIER_DIAMETERS`] off the first
/// fit. NaN for a face of fewer than [`FACE_MIN_GRAINS`] grains.
pub fn face_angles(
    frags: &Fragments,
    pos: &[Vector3<f64>],
    radius: &[f64],
    window: (Vector3<f64>, Vector3<f64>, f64),
) -> [f64; 2] {
    let (wn, wc, half) = window;
    let mean_d = 2.0 * radius.iter().sum::<f64>() / radius.len() as f64;
    let r_max = radius.iter().fold(0.0f64, |m, &r| m.max(r));
    let axis = |p: &Vector3<f64>| p.x.hypot(p.y);
    let r_cyl = (0..pos.len()).fold(0.0f64, |m, i| m.max(axis(&pos[i]) + radius[i]));
    let cell = 2.0 * FACE_NEAR * r_max;
    let z_top = pos.iter().fold(0.0f64, |m, p| m.max(p.z));
    let mut grid = Grid::new(r_cyl.max(cell), z_top.max(cell), cell);
    for (i, p) in pos.iter().enumerate() {
        grid.insert(i as u32, [p.x, p.y, p.z]);
    }
    let faces_other = |i: usize, k: usize| {
        let mut found = false;
        grid.for_each_near([pos[i].x, pos[i].y, pos[i].z], |j| {
            let j = j as usize;
            found |= frags.of_grain[j] != k
                && (pos[j] - pos[i]).norm() < FACE_NEAR * (radius[i] + radius[j]);
        });
        found
    };
    let face_of = |k: usize| -> Vec<Vector3<f64>> {
        (0..pos.len())
            .filter(|&i| frags.of_grain[i] == k)
            .filter(|&i| axis(&pos[i]) <= r_cyl - mean_d)
            .filter(|&i| wn.dot(&(pos[i] - wc)).abs() <= half)
            .filter(|&i| faces_other(i, k))
            .map(|i| pos[i])
            .collect()
    };
    // The normal of the least-squares plane: the covariance's least eigenvector.
    let fit = |pts: &[Vector3<f64>]| {
        let c = pts.iter().sum::<Vector3<f64>>() / pts.len() as f64;
        let cov = pts
            .iter()
            .fold(Matrix3::zeros(), |m, p| m + (p - c) * (p - c).transpose());
        let e = SymmetricEigen::new(cov);
        let low = (0..3)
            .min_by(|&a, &b| e.eigenvalues[a].total_cmp(&e.eigenvalues[b]))
            .unwrap_or(0);
        (c, e.eigenvectors.column(low).into_owned())
    };
    [0, 1].map(|k| {
        let face = face_of(k);
        if face.len() < FACE_MIN_GRAINS {
            return f64::NAN;
        }
        let (c, n) = fit(&face);
        let kept: Vec<Vector3<f64>> = face
            .iter()
            .copied()
            .filter(|p| n.dot(&(p - c)).abs() < FACE_OUTLIER_DIAMETERS * mean_d)
            .collect();
        let (_, n) = if kept.len() >= FACE_MIN_GRAINS {
            fit(&kept)
        } else {
            (c, n)
        };
        n.z.abs().min(1.0).asin().to_degrees()
    })
}

/// Columns of the band's mid-surface a local angle needs; fewer give NaN.
pub const SURFACE_MIN_COLUMNS: usize = 10;

/// Width of the columns across the band's plane, in mean diameters.
const SURFACE_COLUMN_DIAMETERS: f64 = 2.0;

/// Radius over which a column's slope is fitted, in mean diameters.
const SURFACE_FIT_DIAMETERS: f64 = 6.0;

/// The median local angle of the mid-surface between the point sets `upper` (on the `+n`
/// side) and `lower` to the load axis (`z`), degrees; `mean_d` the mean grain diameter.
///
/// The plane `n` is divided into square columns of [`SURFACE_COLUMN_DIAMETERS`]; in each
/// column holding grains of both, the mid-surface lies half-way (along `n`) between the
/// lowest grain of `upper` and the highest of `lower`. Each column's slope is the
/// least-squares plane through the mid-surface heights of the columns within
/// [`SURFACE_FIT_DIAMETERS`], so that a rough face does not read as a steep one; its normal
/// `m` is at `asin |m_z|` to the load axis.
pub fn surface_angle(
    n: &Vector3<f64>,
    upper: &[Vector3<f64>],
    lower: &[Vector3<f64>],
    mean_d: f64,
) -> f64 {
    use std::collections::HashMap;
    // A right-handed frame (t1, t2, n).
    let helper = if n.x.abs() < 0.9 {
        Vector3::x()
    } else {
        Vector3::y()
    };
    let t1 = n.cross(&helper).normalize();
    let t2 = n.cross(&t1);
    let w = SURFACE_COLUMN_DIAMETERS * mean_d;
    let key = |p: &Vector3<f64>| {
        (
            (t1.dot(p) / w).floor() as i64,
            (t2.dot(p) / w).floor() as i64,
        )
    };
    let mut low: HashMap<(i64, i64), f64> = HashMap::new();
    for p in upper {
        let e = low.entry(key(p)).or_insert(f64::INFINITY);
        *e = e.min(n.dot(p));
    }
    let mut high: HashMap<(i64, i64), f64> = HashMap::new();
    for p in lower {
        let e = high.entry(key(p)).or_insert(f64::NEG_INFINITY);
        *e = e.max(n.dot(p));
    }
    let mut columns: Vec<((i64, i64), f64)> = low
        .iter()
        .filter_map(|(k, &lo)| high.get(k).map(|&hi| (*k, 0.5 * (lo + hi))))
        .collect();
    // Deterministic order (hash maps iterate in any order).
    columns.sort_by_key(|c| c.0);
    if columns.len() < SURFACE_MIN_COLUMNS {
        return f64::NAN;
    }
    let reach = SURFACE_FIT_DIAMETERS / SURFACE_COLUMN_DIAMETERS;
    let mut angles: Vec<f64> = Vec::with_capacity(columns.len());
    for &((i, j), _) in &columns {
        // Least squares h = c + g1 u + g2 v over the neighbours (u, v in metres).
        let (mut su, mut sv, mut sh, mut suu, mut svv, mut suv, mut suh, mut svh, mut k) =
            (0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0);
        for &((i2, j2), h) in &columns {
            let (du, dv) = ((i2 - i) as f64, (j2 - j) as f64);
            if du * du + dv * dv > reach * reach {
                continue;
            }
            let (u, v) = (du * w, dv * w);
            su += u;
            sv += v;
            sh += h;
            suu += u * u;
            svv += v * v;
            suv += u * v;
            suh += u * h;
            svh += v * h;
            k += 1.0;
        }
        if k < 6.0 {
            continue;
        }
        // Centred normal equations for the two slopes.
        let (cuu, cvv, cuv) = (suu - su * su / k, svv - sv * sv / k, suv - su * sv / k);
        let (cuh, cvh) = (suh - su * sh / k, svh - sv * sh / k);
        let det = cuu * cvv - cuv * cuv;
        if det.abs() <= 1e-12 * (cuu * cvv).abs().max(f64::MIN_POSITIVE) {
            continue;
        }
        let g1 = (cuh * cvv - cvh * cuv) / det;
        let g2 = (cvh * cuu - cuh * cuv) / det;
        let m = (n - t1 * g1 - t2 * g2).normalize();
        angles.push(m.z.abs().min(1.0).asin().to_degrees());
    }
    if angles.len() < SURFACE_MIN_COLUMNS {
        return f64::NAN;
    }
    angles.sort_by(|a, b| a.total_cmp(b));
    let m = angles.len();
    if m % 2 == 1 {
        angles[m / 2]
    } else {
        0.5 * (angles[m / 2 - 1] + angles[m / 2])
    }
}

impl Band {
    /// Whether a point lies inside the band's slab.
    pub fn contains(&self, p: &Vector3<f64>) -> bool {
        let n = Vector3::from(self.normal);
        let c = Vector3::from(self.centre);
        (n.dot(&(p - c))).abs() <= 0.5 * self.width_m
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn components_follow_intact_beams() {
        // 0-1-2 chain, 3-4 pair (beam broken), 5 alone.
        let pos: Vec<Vector3<f64>> = (0..6).map(|i| Vector3::new(i as f64, 0.0, 0.0)).collect();
        let radii = vec![0.5; 6];
        let mut net = BeamNetwork::from_edges(&pos, &radii, &[(0, 1), (1, 2), (3, 4)], 1e9, 0.2);
        net.intact[2] = false;
        let mass = [1.0, 1.0, 1.0, 2.0, 0.5, 0.25];
        let f = fragments((&net).into(), &mass, &pos);
        assert_eq!(f.list.len(), 4);
        assert_eq!(f.list[0].particles, 3);
        assert_eq!(f.list[0].mass_kg, 3.0);
        assert_eq!(f.list[0].centre, [1.0, 0.0, 0.0]);
        assert_eq!(f.list[1].mass_kg, 2.0);
        assert_eq!(f.of_grain, vec![0, 0, 0, 1, 2, 3]);
        let total: f64 = f.list.iter().map(|x| x.mass_fraction).sum();
        assert!((total - 1.0).abs() < 1e-15);
    }

    /// Two blocks of a chain ladder tied by `k` beams: the bridge is `k`; a fragment holding
    /// one layer only has none; the count stops at its cap.
    #[test]
    fn bridge_beams_count_the_fewest_beams_holding_the_layers_together() {
        // Lower block grains 0..4 (bottom layer 0, 1), upper block 4..8 (top layer 6, 7),
        // each block a complete graph; bridges between grain 2+j and 4+j.
        let pos: Vec<Vector3<f64>> = (0..8).map(|i| Vector3::new(0.0, 0.0, i as f64)).collect();
        let radii = vec![0.5; 8];
        let mut edges = Vec::new();
        for block in [0u32, 4] {
            for i in block..block + 4 {
                for j in i + 1..block + 4 {
                    edges.push((i, j));
                }
            }
        }
        let blocks = edges.len();
        for j in 0..2u32 {
            edges.push((2 + j, 4 + j));
        }
        let mut net = BeamNetwork::from_edges(&pos, &radii, &edges, 1e9, 0.2);
        let mass = vec![1.0; 8];
        let (top, bottom) = ([6u32, 7], [0u32, 1]);
        let f = fragments((&net).into(), &mass, &pos);
        assert_eq!(
            bridge_beams((&net).into(), &f.of_grain, 0, &top, &bottom, 64),
            Some(2)
        );
        assert_eq!(
            bridge_beams((&net).into(), &f.of_grain, 0, &top, &bottom, 1),
            Some(1)
        );
        net.intact[blocks] = false;
        let f = fragments((&net).into(), &mass, &pos);
        assert_eq!(
            bridge_beams((&net).into(), &f.of_grain, 0, &top, &bottom, 64),
            Some(1)
        );
        net.intact[blocks + 1] = false;
        let f = fragments((&net).into(), &mass, &pos);
        assert_eq!(f.list.len(), 2);
        assert_eq!(
            bridge_beams((&net).into(), &f.of_grain, 0, &top, &bottom, 64),
            None
        );
    }

    /// A cylinder of grains (radius 10, height 46) on a lattice of spacing 0.5 jittered by
    /// `jitter` of it.
    fn cylinder_lattice(jitter: f64) -> Vec<Vector3<f64>> {
        let (r, h, a) = (10.0, 46.0, 0.5);
        let mut pos = Vec::new();
        let mut seed = 12345u64;
        let mut rnd = || {
            seed = seed
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (seed >> 11) as f64 / (1u64 << 53) as f64 - 0.5
        };
        let steps = (2.0 * r / a) as i64;
        for i in -steps..=steps {
            for j in -steps..=steps {
                for k in 0..=(h / a) as i64 {
                    let p = Vector3::new(
                        i as f64 * a + jitter * a * rnd(),
                        j as f64 * a + jitter * a * rnd(),
                        k as f64 * a + jitter * a * rnd(),
                    );
                    if p.x * p.x + p.y * p.y <= r * r {
                        pos.push(p);
                    }
                }
            }
        }
        pos
    }

    /// The fragments of grains `pos` cut by the surface where `side` vanishes (`side` ≈ the
    /// signed distance to it): those within `width/2` of it single grains, the rest residue 0
    /// (`side > 0`) or 1.
    fn cut_by(pos: &[Vector3<f64>], side: impl Fn(&Vector3<f64>) -> f64, width: f64) -> Fragments {
        let of_grain: Vec<usize> = (0..pos.len())
            .map(|i| {
                let s = side(&pos[i]);
                if s.abs() <= 0.5 * width {
                    2 + i
                } else if s > 0.0 {
                    0
                } else {
                    1
                }
            })
            .collect();
        let mut list: Vec<Fragment> = (0..2)
            .map(|id| Fragment {
                id,
                particles: 0,
                mass_kg: 0.0,
                mass_fraction: 0.0,
                centre: [0.0; 3],
            })
            .collect();
        list.extend((0..pos.len()).map(|i| Fragment {
            id: 2 + i,
            particles: 1,
            mass_kg: 1.0,
            mass_fraction: 0.0,
            centre: [0.0; 3],
        }));
        Fragments { list, of_grain }
    }

    /// The band of grains of unit mass and radius 0.25 (mean diameter 0.5).
    fn unit_band(pos: &[Vector3<f64>], frags: &Fragments) -> Band {
        let n = pos.len();
        damage_band(frags, pos, &vec![1.0; n], &vec![0.25; n]).unwrap()
    }

    /// The cylinder cut by a plane through its middle at `angle` to the axis, the grains
    /// within `width/2` of the plane outside the two residues.
    fn cut_cylinder(angle_deg: f64, width: f64, jitter: f64) -> (Vec<Vector3<f64>>, Fragments) {
        let pos = cylinder_lattice(jitter);
        // The plane's normal makes 90° − angle with z.
        let tilt = (90.0 - angle_deg).to_radians();
        let n = Vector3::new(tilt.sin(), 0.0, tilt.cos());
        let centre = Vector3::new(0.0, 0.0, 23.0);
        let frags = cut_by(&pos, |p| n.dot(&(p - centre)), width);
        (pos, frags)
    }

    #[test]
    fn the_band_between_two_residues_cut_by_a_known_plane() {
        // Mean diameter 0.5 (radii 0.25): widths in diameters are twice the lengths.
        for (angle, width) in [(35.0, 3.0), (60.0, 2.0), (90.0, 4.0), (10.0, 2.5)] {
            let (pos, frags) = cut_cylinder(angle, width, 0.3);
            let band = unit_band(&pos, &frags);
            assert!(
                (band.angle_deg - angle).abs() < 1.5,
                "angle {} for {angle}",
                band.angle_deg
            );
            // Within one bin (half a diameter, 0.25 here) of the true width.
            assert!(
                (band.width_m - width).abs() < 0.25,
                "width {} for {width} at {angle}°",
                band.width_m
            );
            assert!((band.width_diameters - band.width_m / 0.5).abs() < 1e-12);
            assert_eq!(band.misplaced_fraction, 0.0);
            // The centre lies on the mid-plane through the cylinder's middle.
            let c = Vector3::from(band.centre) - Vector3::new(0.0, 0.0, 23.0);
            assert!(Vector3::from(band.normal).dot(&c).abs() < 0.2);
            // Every grain of the cut slab is inside the band's slab, no residue grain far
            // from it is.
            let inside = (0..pos.len())
                .filter(|&i| frags.of_grain[i] >= 2)
                .filter(|&i| band.contains(&pos[i]))
                .count();
            let cut = (0..pos.len()).filter(|&i| frags.of_grain[i] >= 2).count();
            assert!(inside as f64 >= 0.9 * cut as f64, "{inside} of {cut}");
        }
    }

    #[test]
    fn the_surface_angle_of_a_plane_is_the_planes() {
        for (angle, width) in [(35.0, 3.0), (60.0, 2.0), (90.0, 4.0)] {
            let (pos, frags) = cut_cylinder(angle, width, 0.3);
            let band = unit_band(&pos, &frags);
            assert!(
                (band.surface_angle_deg - angle).abs() < 3.0,
                "surface {} for a plane at {angle}°",
                band.surface_angle_deg
            );
        }
    }

    #[test]
    fn rough_faces_do_not_read_as_a_steep_surface() {
        // A band across the load (90°) and one at 45°, each grain's side shifted at random by
        // up to ±2 mean diameters (uncorrelated from grain to grain): the faces are rough,
        // the surface is still flat.
        let pos = cylinder_lattice(0.3);
        for angle in [90.0f64, 45.0] {
            let tilt = (90.0 - angle).to_radians();
            let normal = Vector3::new(tilt.sin(), 0.0, tilt.cos());
            let frags = cut_by(
                &pos,
                |p| {
                    let hash =
                        ((p.x * 12.9898 + p.y * 78.233 + p.z * 37.719).sin() * 43758.5453).fract();
                    normal.dot(&(p - Vector3::new(0.0, 0.0, 23.0))) + 2.0 * (hash - 0.5)
                },
                2.0,
            );
            let band = unit_band(&pos, &frags);
            assert!(
                (band.surface_angle_deg - angle).abs() < 4.0,
                "surface {} for a rough band at {angle}°",
                band.surface_angle_deg
            );
        }
    }

    #[test]
    fn a_cone_reads_as_its_flanks_angle_not_as_a_layer() {
        // A cone with its apex down, its flanks at 40° to the axis (z rises by ρ cot 40°
        // over a radius ρ), a band of 2 across: no single plane follows it, but its surface
        // does.
        let pos = cylinder_lattice(0.3);
        let beta = 40f64.to_radians();
        let frags = cut_by(
            &pos,
            |p| (p.z - 12.0 - (p.x * p.x + p.y * p.y).sqrt() / beta.tan()) * beta.sin(),
            2.0,
        );
        let band = unit_band(&pos, &frags);
        assert!(band.angle_deg > 70.0, "plane {}", band.angle_deg);
        assert!(
            (band.surface_angle_deg - 40.0).abs() < 5.0,
            "surface {} for flanks at 40°",
            band.surface_angle_deg
        );
    }

    #[test]
    fn the_faces_of_a_cut_are_its_planes() {
        // Parallel faces: both read the plane's angle.
        for (angle, width) in [(35.0, 3.0), (60.0, 2.0), (90.0, 4.0)] {
            let (pos, frags) = cut_cylinder(angle, width, 0.3);
            let band = unit_band(&pos, &frags);
            for face in band.face_angles_deg {
                assert!(
                    (face - angle).abs() < 1.0,
                    "face {face} for a plane at {angle}°"
                );
            }
        }
        // A wedge: the upper residue's face at 45°, the lower's at 60°, a band of 3 between
        // them on the axis; each face its own angle, the upper one first.
        let pos = cylinder_lattice(0.3);
        let normal = |deg: f64| {
            let tilt = (90.0 - deg).to_radians();
            Vector3::new(tilt.sin(), 0.0, tilt.cos())
        };
        let (up, low, centre) = (normal(45.0), normal(60.0), Vector3::new(0.0, 0.0, 23.0));
        let mut frags = cut_by(&pos, |p| up.dot(&(p - centre)), 0.0);
        for (i, p) in pos.iter().enumerate() {
            frags.of_grain[i] = if up.dot(&(p - centre)) > 1.5 {
                0
            } else if low.dot(&(p - centre)) < -1.5 {
                1
            } else {
                2 + i
            };
        }
        let band = unit_band(&pos, &frags);
        let [upper, lower] = band.face_angles_deg;
        assert!((upper - 45.0).abs() < 1.0, "upper face {upper} for 45°");
        assert!((lower - 60.0).abs() < 1.0, "lower face {lower} for 60°");
    }

    #[test]
    fn residues_that_no_plane_separates_are_reported_as_such() {
        // An inner core (residue 0) inside an outer shell (residue 1): no plane separates
        // them, the gap is negative and many grains lie on the wrong side.
        let (pos, mut frags) = cut_cylinder(90.0, 0.0, 0.3);
        for (i, p) in pos.iter().enumerate() {
            frags.of_grain[i] = if p.x * p.x + p.y * p.y < 40.0 { 0 } else { 1 };
        }
        let band = unit_band(&pos, &frags);
        assert!(band.gap_m < 0.0, "gap {}", band.gap_m);
        assert!(band.misplaced_fraction > 0.1, "{}", band.misplaced_fraction);
        assert_eq!(band.width_m, 0.0);
    }
}
