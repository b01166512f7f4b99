//! Sequential sedimentation (paper §II.A, Eqs. 1, 2 and 4; model.md §1).
//!
//! Grains fall one at a time, with zero initial velocity, from a random lateral position,
//! released `release_height_radii` radii above the top of the packing below them. Only the falling grain moves (paper Eq. 4 solved
//! for one grain with all others frozen), so the cost is linear in the number of grains. It
//! collides with the settled grains and the bottom plate by the damped Hertz law (Eq. 1,
//! normal force only, as in the paper) and with the side wall by the linear wall force
//! (Eq. 2, plus a dashpot so that it settles against the wall too). The equation of motion
//! is integrated with the third-order Gear predictor–corrector.
//!
//! Two exact shortcuts keep it fast without changing the trajectory:
//! - the first fall is vertical free fall, so the grain is put straight onto the first grain
//!   it would touch, with the speed `√(2 g h)` it would have there;
//! - later free flights (bounces) are advanced along their parabola in large exact steps,
//!   each at most half the distance to the nearest surface.
//!
//! A grain stops when its kinetic energy is below `kinetic_threshold · m g R` while the sum
//! of forces on it is below `force_threshold · m g` (at the top of a bounce the kinetic energy
//! vanishes too, but the force is the full weight). It is then moved along the sum of its
//! contact forces until it overlaps nothing (radius unchanged), and frozen. Filling stops
//! when the packing's surface lies `R_max` above `H0` along every vertical line of a grid
//! `R_max/2` apart; the sample is cut there, keeping the grains that lie wholly below `H0`.
//!
//! Grains are independent unless they meet, so they are followed in parallel batches with a
//! deterministic commit (see [`sediment`]): the packing is the same for any thread count.
//!
//! Units: lengths in `R_min`, density 1, gravity 1, time in `√(R_min/g)` (see
//! [`crate::config::SedimentationConfig`]); the result is scaled to metres.

use nalgebra::Vector3;
use rand::{Rng, RngExt, SeedableRng};
use rayon::prelude::*;
use serde::Serialize;

use super::Packing;
use super::grid::Grid;
use super::radii::RadiusDistribution;
use crate::config::Config;
use crate::contacts::hertz_normal;
use crate::integrate::gear::GearState;
use crate::progress::Progress;

/// What the sedimentation did, for the record.
#[derive(Debug, Clone, Default, PartialEq, Serialize)]
pub struct SedimentationReport {
    /// Grains dropped in all.
    pub dropped: usize,
    /// Grains kept in the sample (wholly below `H0`).
    pub kept: usize,
    /// Grains removed by the cut at `H0`.
    pub cut: usize,
    /// Grains stopped after `max_steps_per_grain` steps without coming to rest.
    pub forced_stops: usize,
    /// Grains whose overlaps could not be removed along their contact force and that were
    /// lifted straight up instead.
    pub lifted: usize,
    /// Grains of a parallel batch that came near a grain settled before them in the same
    /// batch and were followed again against the updated packing.
    pub refollowed: usize,
    /// Integration steps (including free-flight jumps) over all grains.
    pub total_steps: u64,
    /// Most steps taken by one grain.
    pub max_steps_one_grain: u64,
}

/// Everything the falling grain needs to know about its surroundings and the container.
struct World<'a> {
    pos: &'a [Vector3<f64>],
    rad: &'a [f64],
    grid: &'a Grid,
    half_width: f64,
    r_max: f64,
}

impl<'a> World<'a> {
    fn new(
        pos: &'a [Vector3<f64>],
        rad: &'a [f64],
        grid: &'a Grid,
        half_width: f64,
        r_max: f64,
    ) -> Self {
        World {
            pos,
            rad,
            grid,
            half_width,
            r_max,
        }
    }
}

/// A settled grain close to the falling one.
#[derive(Debug, Clone, Copy)]
struct Neighbour {
    p: Vector3<f64>,
    r_sum: f64,
    /// Hertz stiffness `k_p = 2E √R_eff / (3(1−ν²))` of the pair.
    k: f64,
}

/// Physical constants of one falling grain.
struct GrainParams {
    r: f64,
    m: f64,
    /// `2E / (3(1−ν²))`: the Hertz stiffness is this times `√R_eff`.
    hertz: f64,
    damping: f64,
    k_floor: f64,
    k_wall: f64,
    c_wall: f64,
}

/// What a sample of `config` will take, estimated before it is built.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Footprint {
    /// Grains: the cylinder's volume at a packing fraction of 0.65 (above the 0.59–0.63
    /// sedimentation reaches, so that the estimate errs high) over the mean grain volume
    /// `4π⟨R³⟩/3` of the radius distribution.
    pub grains: f64,
    /// Bytes of the sedimentation's neighbour grid (one `Vec` per cell of `2 R_max + 2 R_min`).
    pub grid_bytes: f64,
    /// Bytes of a compression run, `RUN_BYTES_PER_GRAIN` per grain (measured: 130 MB for the
    /// 19 348 grains of `paper`, 797 MB for 196 048 grains; docs/performance.md), without the
    /// elastic check.
    pub run_bytes: f64,
}

/// Skin of the sedimentation's neighbour grid and lists beyond a grain diameter, `R_min`.
const GRID_SKIN: f64 = 2.0;

/// Peak memory of a compression run per grain, bytes (docs/performance.md: 797 MB at
/// 196 048 grains, 4.1 kB a grain).
pub const RUN_BYTES_PER_GRAIN: f64 = 4200.0;

/// The [`Footprint`] of a sample of `config` (validated).
pub fn footprint(config: &Config) -> Footprint {
    let s = &config.sample;
    let r_max = s.radius_ratio;
    let dist = RadiusDistribution::new(1.0, r_max, s.mean_radius_rmin, s.sigma_r);
    let half = 0.5 * s.diameter_rmin;
    let cylinder = std::f64::consts::PI * half * half * s.height_rmin;
    let grain = 4.0 / 3.0 * std::f64::consts::PI * dist.moment(3.0);
    let grains = 0.65 * cylinder / grain;
    // The same box as `sediment_on_this_thread` builds.
    let cells = Grid::cells_for(half, s.height_rmin + 8.0 * r_max, 2.0 * r_max + GRID_SKIN);
    Footprint {
        grains,
        grid_bytes: cells * std::mem::size_of::<Vec<u32>>() as f64,
        run_bytes: grains * RUN_BYTES_PER_GRAIN,
    }
}

/// Builds the sample by sequential sedimentation, for the configuration's seed. The
/// packing depends on the configuration alone, not on the number of threads.
///
/// It runs on a worker of the current thread pool (every batch of grains is a parallel
/// loop, which from outside the pool would wait each time for a worker to wake).
pub fn sediment(config: &Config, progress: &mut dyn Progress) -> (Packing, SedimentationReport) {
    rayon::scope(|_| sediment_on_this_thread(config, progress))
}

/// [`sediment`] on the calling thread.
fn sediment_on_this_thread(
    config: &Config,
    progress: &mut dyn Progress,
) -> (Packing, SedimentationReport) {
    let s = &config.sample;
    let d = &config.sedimentation;
    let r_max = s.radius_ratio;
    let half = 0.5 * s.diameter_rmin;
    let h0 = s.height_rmin;
    let dist = RadiusDistribution::new(1.0, r_max, s.mean_radius_rmin, s.sigma_r);
    let mut rng = rand_pcg::Pcg64::seed_from_u64(config.seed);

    let grid_height = h0 + 8.0 * r_max;
    let mut grid = Grid::new(half, grid_height, 2.0 * r_max + GRID_SKIN);
    let mut pos: Vec<Vector3<f64>> = Vec::new();
    let mut rad: Vec<f64> = Vec::new();
    let mut report = SedimentationReport::default();

    // Filling stops when the packing's surface lies `R_max` above `H0` along every vertical
    // line of a grid `R_max/2` apart within `D0/2 − R_max` of the axis.
    let columns = Columns::new(half, r_max, h0 + r_max);
    let mut columns = columns;
    let hertz = crate::contacts::hertz_prefactor(d.stiffness, d.poisson);

    // Grains are dropped in batches of a fixed size that depends only on the cylinder's
    // cross-section (never on the thread count). All grains of a batch are followed in
    // parallel against the packing as it stood before the batch; they are then committed in
    // order, and a grain whose path came near a grain committed before it in the same batch
    // is followed again, alone, against the packing as it now is. So every grain settles on
    // all grains before it that it could have felt, and the result is the same for any
    // number of threads.
    let area = std::f64::consts::PI * half * half;
    let batch = ((area / BATCH_AREA_RMIN2) as usize).clamp(1, 64);
    progress.start("sedimentation", 1000);
    let grain_params = |r: f64| {
        let m = 4.0 / 3.0 * std::f64::consts::PI * r * r * r;
        let k_wall = d.wall_stiffness * r;
        GrainParams {
            r,
            m,
            hertz,
            damping: d.damping,
            k_floor: hertz * r.sqrt(),
            k_wall,
            c_wall: 2.0 * d.wall_damping_ratio * (k_wall * m).sqrt(),
        }
    };
    while !columns.full() {
        let drops: Vec<(f64, f64, f64)> = (0..batch)
            .map(|_| {
                let r = dist.sample(&mut rng);
                let (x, y) = lateral_position(&mut rng, half - r);
                (r, x, y)
            })
            .collect();
        let batch_start = pos.len();
        let results: Vec<Settled> = {
            let world = World::new(&pos, &rad, &grid, half, r_max);
            drops
                .par_iter()
                .map(|&(r, x, y)| drop_grain(&world, &grain_params(r), config, x, y, GRID_SKIN))
                .collect()
        };
        for (k, (settled, &(r, x, y))) in results.into_iter().zip(&drops).enumerate() {
            let conflict = k > 0
                && (batch_start..pos.len())
                    .any(|j| settled.near_path(pos[j], rad[j], r + GRID_SKIN));
            let settled = if conflict {
                report.refollowed += 1;
                let world = World::new(&pos, &rad, &grid, half, r_max);
                drop_grain(&world, &grain_params(r), config, x, y, GRID_SKIN)
            } else {
                settled
            };
            let p = settled.position;
            report.dropped += 1;
            report.total_steps += settled.steps;
            report.max_steps_one_grain = report.max_steps_one_grain.max(settled.steps);
            report.forced_stops += settled.forced as usize;
            report.lifted += settled.lifted as usize;
            columns.add(p, r);
            grid.insert(pos.len() as u32, [p.x, p.y, p.z]);
            pos.push(p);
            rad.push(r);
        }
        progress.set(
            (columns.progress() * 1000.0) as u64,
            &format!("{} grains", pos.len()),
        );
    }
    progress.finish();

    // The cut at H0: keep the grains wholly inside the cylinder.
    let unit = s.r_min_m;
    let mut packing = Packing {
        positions: Vec::new(),
        radii: Vec::new(),
        diameter_m: s.diameter_rmin * unit,
        height_m: h0 * unit,
        r_min_m: unit,
    };
    for (p, &r) in pos.iter().zip(&rad) {
        if p.z + r <= h0 {
            packing.positions.push(p * unit);
            packing.radii.push(r * unit);
        }
    }
    report.kept = packing.len();
    report.cut = report.dropped - report.kept;
    (packing, report)
}

/// A point uniformly distributed in the disk of radius `r_disk`.
fn lateral_position<R: Rng>(rng: &mut R, r_disk: f64) -> (f64, f64) {
    loop {
        let x: f64 = rng.random_range(-1.0..1.0);
        let y: f64 = rng.random_range(-1.0..1.0);
        if x * x + y * y <= 1.0 {
            return (x * r_disk, y * r_disk);
        }
    }
}

/// One grain dropped and come to rest.
struct Settled {
    position: Vector3<f64>,
    steps: u64,
    forced: bool,
    lifted: bool,
    /// Bounding box of everything the grain's centre passed through, release point included.
    path_lo: Vector3<f64>,
    path_hi: Vector3<f64>,
}

impl Settled {
    /// Whether a grain at `p` with radius `r` lies within `reach` (plus `r`) of the path: such
    /// a grain could have changed what this one felt or listed.
    fn near_path(&self, p: Vector3<f64>, r: f64, reach: f64) -> bool {
        // Neighbour lists reach `R_i + R_j + skin` from any point of the path.
        let margin = reach + r + 1e-9;
        (0..3).all(|k| p[k] > self.path_lo[k] - margin && p[k] < self.path_hi[k] + margin)
    }
}

/// Drops a grain above `(x, y)`, follows it to rest and removes its overlaps.
fn drop_grain(w: &World, g: &GrainParams, config: &Config, x: f64, y: f64, skin: f64) -> Settled {
    let mut s = settle(w, g, config, x, y, skin);
    s.lifted = remove_overlaps(w, g, &mut s.position);
    s.path_lo = s.path_lo.inf(&s.position);
    s.path_hi = s.path_hi.sup(&s.position);
    s
}

/// Follows one grain released above `(x, y)`, `release_height_radii` radii above the point
/// where it first touches the packing, until it is at rest.
fn settle(w: &World, g: &GrainParams, config: &Config, x: f64, y: f64, skin: f64) -> Settled {
    let d = &config.sedimentation;
    let r = g.r;
    let gravity = Vector3::new(0.0, 0.0, -1.0);

    // Vertical free fall to the first contact, done exactly.
    let mut z_touch = r;
    let fall = config.sedimentation.release_height_radii * r;
    w.grid.for_each_in_column_downward(x, y, |j, layer_top| {
        if layer_top + r + w.r_max < z_touch {
            return false;
        }
        let j = j as usize;
        let (dx, dy) = (x - w.pos[j].x, y - w.pos[j].y);
        let l = r + w.rad[j];
        let d2 = dx * dx + dy * dy;
        if d2 < l * l {
            z_touch = z_touch.max(w.pos[j].z + (l * l - d2).sqrt());
        }
        true
    });
    let z_release = z_touch + fall;
    let v_touch = (2.0 * fall).sqrt();

    // Time step: a fraction of the Hertz contact time against the smallest grain,
    // `t = 2.87 (m*²/(R* E*² v))^(1/5)` with the settled grain's mass infinite, at a speed
    // bound `v_cap` (and of the wall spring's half period). The bound starts at the speed a
    // grain reaches falling `2 R_max` below its first contact; should the grain ever move
    // faster (dropping into a deep hole), the step is shortened and the Gear state rescaled.
    let r_star = r / (r + 1.0);
    let e_star = 0.75 * g.hertz; // k_p = (4/3) E* √R*
    let t_wall = std::f64::consts::PI * (g.m / g.k_wall).sqrt();
    let step_for = |v_cap: f64| {
        let t_hertz = 2.87 * (g.m * g.m / (r_star * e_star * e_star * v_cap)).powf(0.2);
        t_hertz.min(t_wall) / d.steps_per_contact
    };
    let mut v_cap = (v_touch * v_touch + 4.0 * w.r_max).sqrt();
    let mut dt = step_for(v_cap);

    let p0 = Vector3::new(x, y, z_touch);
    let mut state = GearState::new(p0, Vector3::new(0.0, 0.0, -v_touch), gravity, dt);
    let mut nbs: Vec<Neighbour> = Vec::with_capacity(64);
    let mut built_at = p0;
    build_neighbours(w, g, p0, skin, &mut nbs);
    let mut steps: u64 = 0;
    let mut gap = 0.0;
    let mut lo = p0.inf(&Vector3::new(x, y, z_release));
    let mut hi = p0.sup(&Vector3::new(x, y, z_release));
    let done =
        |p: Vector3<f64>, steps: u64, forced: bool, lo: Vector3<f64>, hi: Vector3<f64>| Settled {
            position: p,
            steps,
            forced,
            lifted: false,
            path_lo: lo,
            path_hi: hi,
        };
    loop {
        lo = lo.inf(&state.x0);
        hi = hi.sup(&state.x0);
        if steps >= d.max_steps_per_grain {
            return done(state.x0, steps, true, lo, hi);
        }
        if (state.x0 - built_at).norm_squared() > 0.25 * skin * skin {
            built_at = state.x0;
            build_neighbours(w, g, built_at, skin, &mut nbs);
        }
        steps += 1;
        let v = state.velocity(dt);
        let speed = v.norm();
        if speed > v_cap {
            v_cap = 1.5 * speed;
            let new_dt = step_for(v_cap);
            state.rescale(new_dt / dt);
            dt = new_dt;
        }
        let step_move = speed * dt + 0.5 * dt * dt;
        if gap > 8.0 * step_move {
            // Free flight: an exact parabola over at most half the gap.
            let reach = 0.5 * gap;
            let tau = -speed + (speed * speed + 2.0 * reach).sqrt();
            let p = state.x0 + v * tau + gravity * (0.5 * tau * tau);
            if v.z > 0.0 {
                // The apex of the parabola may lie above both ends.
                hi.z = hi.z.max(state.x0.z + 0.5 * v.z * v.z);
            }
            state = GearState::new(p, v + gravity * tau, gravity, dt);
            let skin_left = skin - (p - built_at).norm();
            gap = min_gap(w, g, p, &nbs).min(skin_left);
            continue;
        }
        state.predict();
        let v = state.velocity(dt);
        let (mut force, contacts, min_gap) = contact_force(w, g, state.x0, v, &nbs);
        if contacts > 0 {
            force -= v * (d.contact_drag * g.m);
        }
        let skin_left = skin - (state.x0 - built_at).norm();
        gap = min_gap.min(skin_left);
        let total = force + gravity * g.m;
        state.correct(total / g.m, dt);
        if contacts > 0 {
            let v = state.velocity(dt);
            let kinetic = 0.5 * g.m * v.norm_squared();
            if kinetic < d.kinetic_threshold * g.m * r && total.norm() < d.force_threshold * g.m {
                return done(state.x0, steps, false, lo, hi);
            }
        }
    }
}

/// Lists the settled grains whose surfaces lie within `skin` of the grain at `p`.
fn build_neighbours(
    w: &World,
    g: &GrainParams,
    p: Vector3<f64>,
    skin: f64,
    out: &mut Vec<Neighbour>,
) {
    out.clear();
    w.grid.for_each_near([p.x, p.y, p.z], |j| {
        let j = j as usize;
        let r_sum = g.r + w.rad[j];
        let reach = r_sum + skin;
        if (p - w.pos[j]).norm_squared() < reach * reach {
            let r_eff = g.r * w.rad[j] / r_sum;
            out.push(Neighbour {
                p: w.pos[j],
                r_sum,
                k: g.hertz * r_eff.sqrt(),
            });
        }
    });
}

/// The smallest surface gap to any listed grain, the floor or the wall.
fn min_gap(w: &World, g: &GrainParams, p: Vector3<f64>, nbs: &[Neighbour]) -> f64 {
    let r_perp = (p.x * p.x + p.y * p.y).sqrt();
    let mut gap = (p.z - g.r).min(w.half_width - g.r - r_perp);
    for nb in nbs {
        gap = gap.min((p - nb.p).norm() - nb.r_sum);
    }
    gap
}

/// Damped Hertz forces from the grains and the floor (paper Eq. 1) and the wall force
/// (Eq. 2, with a dashpot), at position `p` and velocity `v`. Returns the force, the number of
/// contacts and the smallest surface gap (negative when overlapping).
fn contact_force(
    w: &World,
    g: &GrainParams,
    p: Vector3<f64>,
    v: Vector3<f64>,
    nbs: &[Neighbour],
) -> (Vector3<f64>, u32, f64) {
    let mut f = Vector3::zeros();
    let mut contacts = 0;
    let mut gap = f64::INFINITY;
    for nb in nbs {
        let d = p - nb.p;
        let dist2 = d.norm_squared();
        if dist2 >= nb.r_sum * nb.r_sum {
            gap = gap.min(dist2.sqrt() - nb.r_sum);
            continue;
        }
        let dist = dist2.sqrt();
        let n = d / dist;
        let xi = nb.r_sum - dist;
        gap = gap.min(-xi);
        contacts += 1;
        // The dashpot may not pull: the normal force of a separating pair is clipped at 0.
        let fn_ = hertz_normal(nb.k, g.damping, xi, -v.dot(&n));
        if fn_ > 0.0 {
            f += n * fn_;
        }
    }
    let xi = g.r - p.z;
    gap = gap.min(-xi);
    if xi > 0.0 {
        contacts += 1;
        let fn_ = hertz_normal(g.k_floor, g.damping, xi, -v.z);
        if fn_ > 0.0 {
            f.z += fn_;
        }
    }
    let r_perp = (p.x * p.x + p.y * p.y).sqrt();
    let xi = g.r + r_perp - w.half_width;
    gap = gap.min(-xi);
    if xi > 0.0 && r_perp > 0.0 {
        contacts += 1;
        let out = Vector3::new(p.x / r_perp, p.y / r_perp, 0.0);
        let fn_ = g.k_wall * xi + g.c_wall * v.dot(&out);
        if fn_ > 0.0 {
            f -= out * fn_;
        }
    }
    (f, contacts, gap)
}

/// Moves the grain at `p` along the sum of its elastic contact forces until it overlaps no
/// settled grain, the floor or the wall (paper §II.A): it steps along that sum far enough to
/// clear the contacts it leads away from, and the direction is re-evaluated after each step.
/// A grain wedged between neighbours on opposite sides takes, after 8 steps, the least
/// displacement that clears every nearby contact at once. Where the grain touches the side
/// wall, the direction is kept from pointing out of the wall. Returns `true` when all this
/// failed and the grain had to be lifted straight up instead (counted in the report).
fn remove_overlaps(w: &World, g: &GrainParams, p: &mut Vector3<f64>) -> bool {
    let r = g.r;
    let lw = w.half_width - r;
    let mut near: Vec<(Vector3<f64>, f64)> = Vec::new();
    for attempt in 0..96 {
        // Past the first attempts, lift straight up: that always ends, above the packing.
        let lift = attempt >= 64;
        let r_perp = (p.x * p.x + p.y * p.y).sqrt();
        if r_perp > lw {
            // The wall force is radial: moving along it is a radial projection.
            let s = lw * (1.0 - 1e-15) / r_perp;
            p.x *= s;
            p.y *= s;
        }
        let r_perp = (p.x * p.x + p.y * p.y).sqrt();
        near.clear();
        let mut deepest: f64 = 0.0;
        w.grid.for_each_near([p.x, p.y, p.z], |j| {
            let j = j as usize;
            let l = r + w.rad[j];
            let d = *p - w.pos[j];
            let xi = l - d.norm();
            // Overlaps below OVERLAP_TOL count as touching: the relaxation approaches a wedged
            // contact geometrically and need not chase it below round-off.
            if xi > OVERLAP_TOL {
                deepest = deepest.max(xi);
            }
            near.push((d, l));
        });
        let floor = r - p.z;
        let overlapping = deepest > 0.0 || floor > OVERLAP_TOL;
        // The direction: the sum of the Hertz forces of the overlaps, with every contact that is
        // closer than the deepest overlap counted as touching, so that a grain between two
        // neighbours moves away from both at once instead of bouncing from one to the other.
        let mut u = Vector3::zeros();
        for (d, l) in &near {
            let dist = d.norm();
            let xi = l - dist;
            if xi > -deepest {
                let k = g.hertz * (r * (l - r) / l).sqrt();
                let w = (xi.max(0.0) + 0.25 * deepest).powf(1.5);
                u += d * (k * w / dist);
            }
        }
        let floor = r - p.z;
        if floor > OVERLAP_TOL {
            u.z += g.k_floor * floor * floor.sqrt();
        }
        if !overlapping {
            return attempt >= 64;
        }
        if attempt >= 8 && !lift {
            // The force direction alone keeps bouncing between neighbours on opposite sides:
            // take the smallest displacement that clears every nearby contact at once
            // (linearised), then check again.
            let reach = 4.0 * deepest.max(floor) + 1e-9;
            let mut constraints: Vec<(Vector3<f64>, f64)> = near
                .iter()
                .filter(|(d, l)| l - d.norm() > -reach)
                .map(|(d, l)| (d / d.norm(), l - d.norm() + 1e-12))
                .collect();
            if floor > -reach {
                constraints.push((Vector3::z(), floor + 1e-12));
            }
            if r_perp > lw - reach && r_perp > 0.0 {
                let inward = Vector3::new(-p.x / r_perp, -p.y / r_perp, 0.0);
                constraints.push((inward, r_perp - lw + 1e-12));
            }
            if let Some(delta) = least_displacement(&constraints) {
                *p += delta;
                continue;
            }
        }
        if lift || u.norm_squared() < 1e-300 {
            u = Vector3::z();
        }
        if r_perp > lw - 1e-6 * r && r_perp > 0.0 {
            let radial = Vector3::new(p.x / r_perp, p.y / r_perp, 0.0);
            let out = u.dot(&radial);
            if out > 0.0 {
                u -= radial * out;
            }
        }
        let Some(u) = u.try_normalize(1e-300) else {
            continue;
        };
        // Step along u far enough to clear the contacts u leads away from, but never more
        // than a few times the deepest overlap: a contact that u leads into (a grain wedged
        // under another) then weighs more in the next direction, so the grain relaxes out of
        // the wedge instead of jumping through a neighbour.
        let deepest = deepest.max(floor);
        let mut s: f64 = 0.0;
        if floor > OVERLAP_TOL && u.z > 1e-12 {
            s = floor / u.z;
        }
        for (d, l) in &near {
            let c = d.norm_squared() - l * l;
            if c < 0.0 && d.norm() < l - OVERLAP_TOL {
                let b = d.dot(&u);
                if b >= 0.0 {
                    // Land a hair clear of the contact rather than exactly on it.
                    s = s.max((-b + (b * b - c).sqrt()) * (1.0 + 1e-14) + 1e-13);
                }
            }
        }
        let s = if s > 0.0 {
            s.min(4.0 * deepest)
        } else {
            0.5 * deepest
        };
        *p += u * s;
    }
    // Still overlapping after all attempts: lift until clear (always ends above the top).
    loop {
        let mut clear = true;
        w.grid.for_each_near([p.x, p.y, p.z], |j| {
            let j = j as usize;
            let l = r + w.rad[j];
            let d = *p - w.pos[j];
            if d.norm_squared() < l * l {
                clear = false;
                let b = d.z;
                let c = d.norm_squared() - l * l;
                let exit = -b + (b * b - c).sqrt();
                p.z += exit.max(0.0) + 1e-12;
            }
        });
        if clear && p.z >= r {
            return true;
        }
        p.z = p.z.max(r);
    }
}

/// The smallest displacement `δ` with `n_j · δ ≥ b_j` for every constraint `(n_j, b_j)`
/// (unit normals): an active-set solve of the least-norm problem with the binding
/// constraints as equalities, `δ = Σ λ_k n_k`, `λ ≥ 0`.
fn least_displacement(constraints: &[(Vector3<f64>, f64)]) -> Option<Vector3<f64>> {
    let mut active: Vec<usize> = Vec::new();
    let mut delta = Vector3::zeros();
    for _ in 0..32 {
        // The most violated constraint joins the active set.
        let worst = (0..constraints.len())
            .filter(|j| !active.contains(j))
            .map(|j| (j, constraints[j].1 - constraints[j].0.dot(&delta)))
            .filter(|&(_, v)| v > 1e-15)
            .max_by(|a, b| a.1.total_cmp(&b.1));
        let Some((j, _)) = worst else {
            return Some(delta);
        };
        active.push(j);
        loop {
            let m = active.len();
            let gram = nalgebra::DMatrix::from_fn(m, m, |i, k| {
                constraints[active[i]].0.dot(&constraints[active[k]].0)
            });
            let rhs = nalgebra::DVector::from_fn(m, |i, _| constraints[active[i]].1);
            let lambda = gram.svd(true, true).solve(&rhs, 1e-12).ok()?;
            match (0..m)
                .filter(|&k| lambda[k] < 0.0)
                .min_by(|&a, &b| lambda[a].total_cmp(&lambda[b]))
            {
                Some(k) => {
                    active.remove(k);
                }
                None => {
                    delta = (0..m).map(|k| constraints[active[k]].0 * lambda[k]).sum();
                    break;
                }
            }
        }
    }
    None
}

/// Cross-section (in `R_min²`) per grain of a parallel batch: large enough that grains of one
/// batch seldom come near each other.
const BATCH_AREA_RMIN2: f64 = 25_000.0;

/// Largest overlap (in `R_min`) that overlap removal leaves: far below the 1e-9 `R_min`
/// promised for a sample.
const OVERLAP_TOL: f64 = 1e-11;

/// Column heights of the packing, for the rule that ends the filling.
struct Columns {
    width: f64,
    n: usize,
    half: f64,
    target: f64,
    height: Vec<f64>,
    counted: Vec<bool>,
    below: usize,
    sum: f64,
    total: usize,
}

impl Columns {
    fn new(half: f64, r_max: f64, target: f64) -> Self {
        let width = 0.5 * r_max;
        let n = ((2.0 * half) / width).ceil() as usize;
        let mut counted = vec![false; n * n];
        let mut below = 0;
        for iy in 0..n {
            for ix in 0..n {
                let cx = -half + (ix as f64 + 0.5) * width;
                let cy = -half + (iy as f64 + 0.5) * width;
                if (cx * cx + cy * cy).sqrt() <= half - r_max {
                    counted[iy * n + ix] = true;
                    below += 1;
                }
            }
        }
        Columns {
            width,
            n,
            half,
            target,
            height: vec![0.0; n * n],
            counted,
            below,
            sum: 0.0,
            total: below.max(1),
        }
    }

    /// Raises the height map under the grain at `p`: every column whose centre line passes
    /// through the grain now reaches at least the grain's upper surface there.
    fn add(&mut self, p: Vector3<f64>, r: f64) {
        let lo = |c: f64| (((c - r + self.half) / self.width - 0.5).ceil().max(0.0)) as usize;
        let hi = |c: f64| {
            ((((c + r + self.half) / self.width - 0.5).floor()) as isize).min(self.n as isize - 1)
        };
        let (x0, y0) = (lo(p.x), lo(p.y));
        let (x1, y1) = (hi(p.x), hi(p.y));
        if x1 < x0 as isize || y1 < y0 as isize {
            return;
        }
        for iy in y0..=y1 as usize {
            for ix in x0..=x1 as usize {
                let i = iy * self.n + ix;
                if !self.counted[i] {
                    continue;
                }
                let cx = -self.half + (ix as f64 + 0.5) * self.width;
                let cy = -self.half + (iy as f64 + 0.5) * self.width;
                let d2 = (p.x - cx).powi(2) + (p.y - cy).powi(2);
                if d2 > r * r {
                    continue;
                }
                let old = self.height[i].min(self.target);
                let new = (p.z + (r * r - d2).sqrt()).max(self.height[i]);
                self.height[i] = new;
                self.sum += new.min(self.target) - old;
                if old < self.target && new >= self.target {
                    self.below -= 1;
                }
            }
        }
    }

    fn full(&self) -> bool {
        self.below == 0
    }

    fn progress(&self) -> f64 {
        (self.sum / (self.total as f64 * self.target)).clamp(0.0, 1.0)
    }
}
