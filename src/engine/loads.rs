//! The loads of one evaluation (model.md §3 and §4): each beam's elastic element with its
//! dashpots and its breaking criterion (paper Eq. 8), in parallel over fixed chunks of beams,
//! and the gather, in which each grain sums its beams' and contacts' loads in a fixed order
//! (no float atomics), so that one and many threads give the same bits.

use nalgebra::{Matrix3, UnitQuaternion, Vector3};
use rayon::prelude::*;

#[cfg(target_arch = "x86_64")]
use super::lanes;
use super::wide::wide_fn;
use super::{Bodies, EngineParams, GRAIN_CHUNK, grains};
use crate::bonds::beam::{
    BeamLoad, BreakThresholds, Dominant, Kernels, break_criterion, break_criterion_fast,
    deformation_fast, deformation_rotated, elastic_load, elastic_load_fast,
};
use crate::bonds::network::BeamNetwork;
use crate::contacts::ContactList;

/// A contact list with each pair's force on its first grain and moments on both grains.
pub(super) type ContactLoads<'a> = (
    &'a ContactList,
    &'a [Vector3<f64>],
    &'a [(Vector3<f64>, Vector3<f64>)],
);

/// The contacts' loads for the gather, if contacts are on and their loads are current.
pub(super) fn contact_loads<'a>(
    params: &EngineParams,
    cl: &'a ContactList,
    force: &'a [Vector3<f64>],
    moment: &'a [(Vector3<f64>, Vector3<f64>)],
) -> Option<ContactLoads<'a>> {
    (params.contacts.is_some() && force.len() == cl.pairs.len() && moment.len() == cl.pairs.len())
        .then_some((cl, force, moment))
}

/// What the gather needs of a beam's load: the force on end a (end b feels exactly its
/// negative: the element's forces are `±(shear + axial)` and the dashpots' `±axial`, and
/// negation is exact in floating point) and the two ends' moments. Zero for a broken beam.
/// 72 bytes instead of the 104 of an `Option<BeamLoad>`: the step is memory-bound.
/// `repr(C)`: nine f64 in this order, as the four-beam kernel writes them.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
#[repr(C)]
pub(super) struct EndLoads {
    pub(super) force_a: Vector3<f64>,
    pub(super) moment_a: Vector3<f64>,
    pub(super) moment_b: Vector3<f64>,
}

impl From<BeamLoad> for EndLoads {
    fn from(l: BeamLoad) -> Self {
        debug_assert_eq!(l.force_b, -l.force_a);
        EndLoads {
            force_a: l.force_a,
            moment_a: l.moment_a,
            moment_b: l.moment_b,
        }
    }
}

/// Dashpot coefficients of each beam for the damping ratio `zeta` and the Kelvin–Voigt time
/// `time_s`: on the elongation rate (`2ζ√(k m_red) + k A_b`, N·s/m) and on the relative
/// angular velocity (`2ζ√((EI/l0) I_red) + (EI/l0) A_b`, N·m·s), with the reduced mass and
/// moment of inertia of the two grains. Empty when both are zero.
pub(super) fn dashpots(net: &BeamNetwork, b: &Bodies, zeta: f64, time_s: f64) -> Vec<[f64; 2]> {
    if zeta <= 0.0 && time_s <= 0.0 {
        return Vec::new();
    }
    (0..net.len())
        .map(|k| {
            let (i, j) = (net.a[k] as usize, net.b[k] as usize);
            let s = &net.section(k);
            let m_red = b.mass[i] * b.mass[j] / (b.mass[i] + b.mass[j]);
            let i_red = b.inertia[i] * b.inertia[j] / (b.inertia[i] + b.inertia[j]);
            let mut c = [
                2.0 * zeta * (s.axial_stiffness() * m_red).sqrt(),
                2.0 * zeta * (s.bending_stiffness() * i_red).sqrt(),
            ];
            if time_s > 0.0 {
                c[0] += s.axial_stiffness() * time_s;
                c[1] += s.bending_stiffness() * time_s;
            }
            c
        })
        .collect()
}

/// The dashpots added to a beam's elastic load: on the elongation rate (`dv = v_b − v_a`
/// along the beam's `axis`) and, when given, on the relative angular velocity
/// `dw = ω_b − ω_a`, with the coefficients `[c_axial, c_spin]` of [`dashpots`].
#[inline(always)]
pub(super) fn add_dashpots(
    load: &mut BeamLoad,
    axis: &Vector3<f64>,
    dv: Vector3<f64>,
    dw: Option<Vector3<f64>>,
    [c_axial, c_spin]: [f64; 2],
) {
    let axial = axis * (c_axial * dv.dot(axis));
    let spin = match dw {
        Some(dw) => dw * c_spin,
        None => Vector3::zeros(),
    };
    load.force_a += axial;
    load.force_b -= axial;
    load.moment_a += spin;
    load.moment_b -= spin;
}

/// Beam `b`'s thresholds: the run's, scaled by the beam's draw of the threshold disorder when
/// there is one (`factors` empty otherwise).
#[inline(always)]
fn thresholds_of(params: &EngineParams, factors: &[[f64; 2]], b: usize) -> BreakThresholds {
    match factors.get(b) {
        Some(&[fs, fa]) => params.thresholds.scaled(fs, fa),
        None => params.thresholds,
    }
}

/// How many beams ahead the beam loop asks for its upper grain's state.
const PREFETCH_AHEAD: usize = 8;

/// Beams computed together by the kernel element (lanes.rs).
const LANES: usize = 4;

/// Asks the CPU to bring `x`'s cache line closer; changes nothing else.
#[inline(always)]
fn prefetch<T>(x: *const T) {
    #[cfg(target_arch = "x86_64")]
    // SAFETY: a prefetch is a hint: it neither reads nor writes memory as far as the program
    // is concerned, and does not fault whatever the address.
    unsafe {
        std::arch::x86_64::_mm_prefetch::<{ std::arch::x86_64::_MM_HINT_T0 }>(x.cast::<i8>());
    }
    #[cfg(not(target_arch = "x86_64"))]
    let _ = x;
}

/// What the beam pass reads: the network, the grains' state at the evaluation point and the
/// per-beam constants.
struct BeamInputs<'a> {
    net: &'a BeamNetwork,
    params: &'a EngineParams,
    dashpot: &'a [[f64; 2]],
    threshold_factors: &'a [[f64; 2]],
    kernels: &'a Kernels,
    pos: &'a [Vector3<f64>],
    rot: &'a [Matrix3<f64>],
    vel: &'a [Vector3<f64>],
    w: &'a [Vector3<f64>],
    /// Whether the CPU has AVX2 (the engine's `Simd`): the four-beam kernel runs only then.
    avx2: bool,
}

wide_fn! {
    /// The loads of the beams `first..first + loads.len()` into `loads`, and the beams among
    /// them over their breaking criterion (in beam order) into `over`.
    fn beam_chunk(
        simd: Simd,
        inp: &BeamInputs,
        first: usize,
        loads: &mut [EndLoads],
        over: &mut Vec<(usize, Dominant)>,
    ) {
        let BeamInputs {
            net,
            params,
            dashpot,
            threshold_factors,
            kernels,
            pos,
            rot,
            vel,
            w,
            avx2,
        } = *inp;
        let damped = dashpot.len() == net.len();
        let disorder = threshold_factors.len() == net.len();
        let fast = kernels.beams.len() == net.len();
        let bend = kernels.bend;
        // Four beams at a time where the CPU has AVX2 and every beam has a kernel.
        let quads = avx2 && fast;
        #[cfg(target_arch = "x86_64")]
        let quad_grains = lanes::Grains {
            pos,
            rot,
            vel,
            w,
            spin: params.beam_damping_rotation,
            // The criterion packed with the loads where it has the plain form and one
            // threshold.
            plain: params
                .thresholds
                .plain_bending_always()
                .filter(|_| params.breaking && !disorder),
        };
        // Every per-beam slice cut to the chunk and every per-grain one to the grain count,
        // so that the loop checks only the two grain indices of each beam.
        let n = loads.len();
        let beams = first..first + n;
        let (ends_a, ends_b, intact) = (
            &net.a[beams.clone()],
            &net.b[beams.clone()],
            &net.intact[beams.clone()],
        );
        let kernels = if fast {
            &kernels.beams[beams.clone()]
        } else {
            &[]
        };
        let dashpot = if damped { &dashpot[beams.clone()] } else { &[] };
        let factors = if disorder {
            &threshold_factors[beams]
        } else {
            &[]
        };
        let grains = pos.len();
        let (rot, vel, w) = (&rot[..grains], &vel[..grains], &w[..grains]);
        let mut o = 0;
        while o < n {
            // The upper grains of the beams a few beams on are anywhere in the next layer up,
            // out of the caches in a large sample: ask for them now.
            let step = if quads && o + LANES <= n { LANES } else { 1 };
            if let Some(ahead) = ends_b.get(o + PREFETCH_AHEAD..o + PREFETCH_AHEAD + step) {
                for &j in ahead {
                    let j = j as usize;
                    prefetch(rot.as_ptr().wrapping_add(j));
                    prefetch(rot.as_ptr().wrapping_add(j).cast::<f64>().wrapping_add(8));
                    prefetch(pos.as_ptr().wrapping_add(j));
                    if damped {
                        prefetch(vel.as_ptr().wrapping_add(j));
                        prefetch(w.as_ptr().wrapping_add(j));
                    }
                }
            }
            #[cfg(target_arch = "x86_64")]
            if step == LANES {
                // Four beams at once (lanes.rs), the same bits as one at a time below.
                let beams = o..o + LANES;
                let (out, _) = loads[o..].split_first_chunk_mut().expect("four beams left");
                if intact[beams.clone()].iter().any(|&b| b) {
                    let quad_in = lanes::Quad {
                        kernels: kernels[o..].first_chunk().expect("four beams left"),
                        ends_a: ends_a[o..].first_chunk().expect("four beams left"),
                        ends_b: ends_b[o..].first_chunk().expect("four beams left"),
                        dashpot: if damped {
                            dashpot[o..].first_chunk()
                        } else {
                            None
                        },
                    };
                    // SAFETY: `quads` holds only where the engine's `Simd` found AVX2.
                    let q = unsafe { lanes::quad(&quad_grains, quad_in, bend, out) };
                    for (l, out) in out.iter_mut().enumerate() {
                        let b = o + l;
                        if !intact[b] {
                            *out = EndLoads::default();
                            continue;
                        }
                        if params.breaking && q.candidates >> l & 1 == 1 {
                            let thresholds = thresholds_of(params, factors, b);
                            let theta_sq = q.theta_a_sq[l].max(q.theta_b_sq[l]);
                            if let Some((v, dominant)) =
                                thresholds.criterion_at(q.strain[l], theta_sq, q.twist[l])
                                && v > 1.0
                            {
                                over.push((first + b, dominant));
                            }
                        }
                    }
                } else {
                    out.fill(EndLoads::default());
                }
                o += LANES;
                continue;
            }
            // One beam at a time: the chunk's last beams, or the general element.
            let (b, k) = (o, first + o);
            o += 1;
            let load_out = &mut loads[b];
            if !intact[b] {
                *load_out = EndLoads::default();
                continue;
            }
            let (i, j) = (ends_a[b] as usize, ends_b[b] as usize);
            let thresholds = &thresholds_of(params, factors, b);
            // The kernel when every beam has one (grains bonded in their reference
            // orientation), the general element otherwise.
            let (d, mut load, criterion) = if fast {
                let kernel = &kernels[b];
                let d = deformation_fast(kernel, pos[i], &rot[i], pos[j], &rot[j]);
                let criterion = params
                    .breaking
                    .then(|| break_criterion_fast(kernel, &d, thresholds))
                    .flatten();
                (d, elastic_load_fast(kernel, bend, &d), criterion)
            } else {
                let s = &net.section(k);
                let d = deformation_rotated(s, &net.frames(k), pos[i], &rot[i], pos[j], &rot[j]);
                let criterion = params
                    .breaking
                    .then(|| break_criterion(s, &d, thresholds))
                    .flatten();
                (d, elastic_load(s, &d), criterion)
            };
            if damped {
                let dw = params.beam_damping_rotation.then(|| w[j] - w[i]);
                add_dashpots(&mut load, &d.axis, vel[j] - vel[i], dw, dashpot[b]);
            }
            *load_out = EndLoads::from(load);
            if let Some((v, dominant)) = criterion
                && v > 1.0
            {
                over.push((k, dominant));
            }
        }
    }
}

/// Loads of every beam for grains at `pos` with orientations `q`, velocities `vel` and
/// angular velocities `w`, computed in parallel into `loads`; returns the beams whose breaking
/// criterion exceeds 1, in beam order, with the term that dominated (found in the same pass,
/// so that no per-beam criterion is stored and read again). `rot` holds the grains' rotation
/// matrices if `rot_ready`, else it is filled with them first.
#[allow(clippy::too_many_arguments)]
pub(super) fn beam_loads(
    net: &BeamNetwork,
    params: &EngineParams,
    dashpot: &[[f64; 2]],
    threshold_factors: &[[f64; 2]],
    kernels: &Kernels,
    pos: &[Vector3<f64>],
    q: &[UnitQuaternion<f64>],
    vel: &[Vector3<f64>],
    w: &[Vector3<f64>],
    rot: &mut Vec<Matrix3<f64>>,
    rot_ready: bool,
    loads: &mut [EndLoads],
) -> Vec<(usize, Dominant)> {
    // Each grain's orientation as a matrix once, not once per beam end.
    if !rot_ready {
        rot.resize(q.len(), Matrix3::identity());
        rot.par_chunks_mut(GRAIN_CHUNK)
            .zip(q.par_chunks(GRAIN_CHUNK))
            .for_each(|(rot, q)| grains::rotation_matrices(params.simd, rot, q));
    }
    let inp = BeamInputs {
        net,
        params,
        dashpot,
        threshold_factors,
        kernels,
        pos,
        rot,
        vel,
        w,
        avx2: params.simd.avx2(),
    };
    // Fixed chunks, each a plain loop; the chunks' lists concatenated in chunk order are the
    // same for any thread count.
    const CHUNK: usize = 1024;
    let per_chunk: Vec<Vec<(usize, Dominant)>> = loads
        .par_chunks_mut(CHUNK)
        .enumerate()
        .map(|(c, chunk)| {
            let mut over = Vec::new();
            beam_chunk(params.simd, &inp, c * CHUNK, chunk, &mut over);
            over
        })
        .collect();
    per_chunk.into_iter().flatten().collect()
}

wide_fn! {
    /// The gather of the grains `first..first + force.len()`: each grain's beams' loads in
    /// incidence order, then its contacts' in theirs (`contacts`: the
    /// list and each pair's force on its first grain and moments on both).
    pub(super) fn gather_chunk(
        simd: Simd,
        first: usize,
        force: &mut [Vector3<f64>],
        moment: &mut [Vector3<f64>],
        loads: &[EndLoads],
        offsets: &[usize],
        incidence: &[(u32, bool)],
        contacts: Option<ContactLoads>,
    ) {
        for (o, (f_out, m_out)) in force.iter_mut().zip(moment.iter_mut()).enumerate() {
            let i = first + o;
            let mut f = Vector3::zeros();
            let mut m = Vector3::zeros();
            for &(k, is_a) in &incidence[offsets[i]..offsets[i + 1]] {
                // Without a branch (which end a grain is has no pattern to predict): end b's
                // `f − F` as `f + (−1·F)`, the same bits.
                let load = &loads[k as usize];
                let sign = if is_a { 1.0 } else { -1.0 };
                f += load.force_a * sign;
                m += if is_a { load.moment_a } else { load.moment_b };
            }
            if let Some((cl, contact_force, contact_moment)) = contacts {
                for &(k, first) in &cl.incidence[cl.offsets[i]..cl.offsets[i + 1]] {
                    let c = contact_force[k as usize];
                    let (m_first, m_second) = contact_moment[k as usize];
                    if first {
                        f += c;
                        m += m_first;
                    } else {
                        f -= c;
                        m += m_second;
                    }
                }
            }
            *f_out = f;
            *m_out = m;
        }
    }
}
