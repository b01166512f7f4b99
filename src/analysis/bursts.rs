//! Bursts of beam breaks (paper §V, model.md §7): the breaking times sorted, consecutive breaks
//! closer than `t_c` belong to the same burst. Per burst: size `Δ` (beams), time
//! `t = (t_first + t_last)/2`, duration `T = t_last − t_first`, energy `E = Σ` of the beams'
//! stored energies, waiting time to the next burst `t_w = t_first(next) − t_last`, position
//! (mean of the broken beams' midpoints) and the strain at `t`.
//!
//! Times are counted in steps (a break happens at a step), so `t_c = 25 Δt` means that two
//! breaks 24 steps apart are in one burst and 25 steps apart are not.

use serde::Serialize;

use crate::engine::BeamBreak;

/// One burst.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Burst {
    /// Index in time order, from 0.
    pub id: usize,
    /// Size `Δ`: beams broken.
    pub size: usize,
    /// Step of the first break.
    pub first_step: u64,
    /// Step of the last break.
    pub last_step: u64,
    /// Time `t = (t_first + t_last)/2`, s.
    pub time_s: f64,
    /// Duration `T = t_last − t_first`, s.
    pub duration_s: f64,
    /// Energy released: the sum of the broken beams' stored energies, J.
    pub energy_j: f64,
    /// Waiting time to the next burst, s (NaN for the last burst).
    pub waiting_time_s: f64,
    /// Mean of the broken beams' midpoints, m.
    pub position: [f64; 3],
    /// Strain at `t`.
    pub strain: f64,
    /// Index in `breaks` of the burst's first break (its breaks are `first_break..first_break + size`).
    pub first_break: usize,
}

/// Groups `breaks` (sorted by step) into bursts with the window `tc_steps` (in steps), for
/// a time step `dt` (s) and the strain after a (fractional) number of steps `strain_at`.
pub fn group_bursts(
    breaks: &[BeamBreak],
    tc_steps: f64,
    dt: f64,
    strain_at: impl Fn(f64) -> f64,
) -> Vec<Burst> {
    debug_assert!(breaks.windows(2).all(|w| w[0].step <= w[1].step));
    let mut bursts: Vec<Burst> = Vec::new();
    let mut start = 0;
    for i in 1..=breaks.len() {
        let split = i == breaks.len() || ((breaks[i].step - breaks[i - 1].step) as f64) >= tc_steps;
        if !split {
            continue;
        }
        let members = &breaks[start..i];
        let first = members[0].step;
        let last = members[members.len() - 1].step;
        let mut centre = [0.0; 3];
        for b in members {
            for (c, m) in centre.iter_mut().zip(b.midpoint) {
                *c += m;
            }
        }
        let n = members.len() as f64;
        let mid_step = 0.5 * (first + last) as f64;
        bursts.push(Burst {
            id: bursts.len(),
            size: members.len(),
            first_step: first,
            last_step: last,
            time_s: mid_step * dt,
            duration_s: (last - first) as f64 * dt,
            energy_j: members.iter().map(|b| b.energy_j).sum(),
            waiting_time_s: f64::NAN,
            position: centre.map(|c| c / n),
            strain: strain_at(mid_step),
            first_break: start,
        });
        start = i;
    }
    for k in 1..bursts.len() {
        bursts[k - 1].waiting_time_s = (bursts[k].first_step - bursts[k - 1].last_step) as f64 * dt;
    }
    bursts
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::bonds::beam::Dominant;

    fn at(step: u64, x: f64) -> BeamBreak {
        BeamBreak {
            step,
            beam: 0,
            midpoint: [x, 0.0, 0.0],
            dominant: Dominant::Stretching,
            energy_j: 1.0,
        }
    }

    #[test]
    fn gaps_of_tc_split_and_shorter_gaps_join() {
        let breaks = [
            at(10, 0.0),
            at(10, 2.0),
            at(34, 4.0),
            at(59, 0.0),
            at(100, 1.0),
        ];
        let b = group_bursts(&breaks, 25.0, 0.5, |n| n * 1e-3);
        let sizes: Vec<usize> = b.iter().map(|b| b.size).collect();
        assert_eq!(sizes, [3, 1, 1]);
        assert_eq!(b[0].first_step, 10);
        assert_eq!(b[0].last_step, 34);
        assert_eq!(b[0].duration_s, 12.0);
        assert_eq!(b[0].time_s, 11.0);
        assert_eq!(b[0].position, [2.0, 0.0, 0.0]);
        assert_eq!(b[0].energy_j, 3.0);
        assert_eq!(b[0].waiting_time_s, 12.5);
        assert_eq!(b[1].waiting_time_s, 20.5);
        assert!(b[2].waiting_time_s.is_nan());
        assert!((b[0].strain - 0.022).abs() < 1e-15);
        assert!(group_bursts(&[], 25.0, 1.0, |n| n).is_empty());
    }
}
