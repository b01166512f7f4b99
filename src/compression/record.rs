//! What a compression run leaves behind, apart from the live simulation: the loading schedule
//! (paper Eq. 9, `ε = ΔH/H0` with the top layer's ramp), the sample as it was bonded, the
//! stress–strain curve and the break log. The analysis, the tables and the recording's final
//! part read a [`RunRecord`], so that none of them depends on the state of a run in progress.

use nalgebra::Vector3;
use serde::{Deserialize, Serialize};

use super::{Role, StopReason, StressPoint};
use crate::Config;
use crate::engine::BeamBreak;

/// The top layer's motion: from rest to `v0` in a linear ramp over `ramp_steps` steps, then
/// at `v0`, so that each step after the ramp adds `strain_per_step` to the strain.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Schedule {
    /// Strain per step `ε̇Δt`.
    pub strain_per_step: f64,
    /// Speed of the top layer `v0`, m/s.
    pub v0: f64,
    /// Steps over which the top layer speeds up from rest to `v0`.
    pub ramp_steps: u64,
}

impl Schedule {
    /// The strain after `step` steps (fractional steps interpolate): `ε̇Δt · n(n+1)/(2 n_r)`
    /// during the ramp of `n_r` steps, `ε̇Δt · ((n_r + 1)/2 + n − n_r)` after it.
    pub fn strain_at(&self, step: f64) -> f64 {
        let r = self.ramp_steps as f64;
        let steps = if step <= r {
            step * (step + 1.0) / (2.0 * r)
        } else {
            0.5 * (r + 1.0) + step - r
        };
        self.strain_per_step * steps
    }

    /// The steps after which the strain first reaches `strain` ([`Schedule::strain_at`]
    /// inverted, ramp included).
    pub fn steps_to(&self, strain: f64) -> u64 {
        let r = self.ramp_steps as f64;
        let s = strain / self.strain_per_step;
        let steps = if s <= 0.5 * (r + 1.0) {
            // n(n+1)/(2 n_r) = s during the ramp.
            0.5 * ((1.0 + 8.0 * r * s).sqrt() - 1.0)
        } else {
            s + 0.5 * (r - 1.0)
        };
        steps.max(0.0).ceil() as u64
    }

    /// The top layer's speed during step `step`, counted from 1: a linear ramp to `v0`.
    pub fn top_speed(&self, step: u64) -> f64 {
        if step >= self.ramp_steps {
            self.v0
        } else {
            self.v0 * step as f64 / self.ramp_steps as f64
        }
    }
}

/// A finished (or stopped) compression run, self-contained: what the analysis
/// ([`crate::experiment::analyze`]), the tables and the recording's final part need.
#[derive(Debug, Clone, PartialEq)]
pub struct RunRecord {
    /// The resolved settings of the run.
    pub config: Config,
    /// `t_c` of the burst grouping, in steps, as the run was set up with it.
    pub tc_steps: f64,
    /// The top layer's schedule.
    pub schedule: Schedule,
    /// Time step, s.
    pub dt_secs: f64,
    /// Sample height `H0`, m.
    pub height_m: f64,
    /// Sample diameter `D0`, m.
    pub diameter_m: f64,
    /// Each beam's first grain (beam ids are indices).
    pub beam_a: Vec<u32>,
    /// Each beam's second grain.
    pub beam_b: Vec<u32>,
    /// Whether each beam is intact at the end: every beam but those of the break log.
    pub intact: Vec<bool>,
    /// Each grain's position at the start of the loading, m (the reassembled sample).
    pub initial_positions: Vec<Vector3<f64>>,
    /// Each grain's id in the sample it was set up from (what the tables call it).
    pub original_ids: Vec<u32>,
    /// Each grain's position at the end, m.
    pub final_positions: Vec<Vector3<f64>>,
    /// Grain masses, kg.
    pub mass: Vec<f64>,
    /// Grain radii, m.
    pub radius: Vec<f64>,
    /// Each grain's part in the loading.
    pub roles: Vec<Role>,
    /// Grains of the bottom layer.
    pub bottom: Vec<u32>,
    /// Grains of the top layer.
    pub top: Vec<u32>,
    /// Steps taken.
    pub steps: u64,
    /// Rebuilds of the contact candidate list.
    pub contact_rebuilds: u64,
    /// The stress–strain curve, a row every `compression.record_every` steps and at the end.
    pub curve: Vec<StressPoint>,
    /// Every beam break, in time order (beam order within a step).
    pub breaks: Vec<BeamBreak>,
    /// Why the run ended.
    pub stop: StopReason,
}

impl RunRecord {
    /// The strain after `step` steps (see [`Schedule::strain_at`]).
    pub fn strain_at(&self, step: f64) -> f64 {
        self.schedule.strain_at(step)
    }

    /// Grains.
    pub fn grains(&self) -> usize {
        self.mass.len()
    }

    /// Beams at the start.
    pub fn beams(&self) -> usize {
        self.beam_a.len()
    }

    /// The beams as the fragment analysis sees them.
    pub fn links(&self) -> crate::analysis::fragments::Links<'_> {
        crate::analysis::fragments::Links {
            a: &self.beam_a,
            b: &self.beam_b,
            intact: &self.intact,
        }
    }

    /// Each broken beam's two grains, in the order of the break log.
    pub fn broken_pairs(&self) -> Vec<(usize, usize)> {
        self.breaks
            .iter()
            .map(|x| {
                let k = x.beam as usize;
                (self.beam_a[k] as usize, self.beam_b[k] as usize)
            })
            .collect()
    }
}

/// Every beam intact but those of `breaks`, of `beams` beams.
pub(super) fn intact_after(beams: usize, breaks: &[BeamBreak]) -> Vec<bool> {
    let mut intact = vec![true; beams];
    for b in breaks {
        intact[b.beam as usize] = false;
    }
    intact
}

#[cfg(test)]
mod tests {
    use super::*;

    fn schedule() -> Schedule {
        Schedule {
            strain_per_step: 1e-6,
            v0: 2.0,
            ramp_steps: 10,
        }
    }

    #[test]
    fn the_strain_is_the_sum_of_the_top_layers_steps() {
        // ΔH/H0 after n steps is Σ v_k Δt / H0 over the speeds of the steps taken, each step
        // k (from 1) at top_speed(k): the closed form must equal that sum, ramp and after.
        let s = schedule();
        let per_speed = s.strain_per_step / s.v0;
        let mut sum = 0.0;
        for n in 1..=40u64 {
            sum += s.top_speed(n) * per_speed;
            assert!(
                (s.strain_at(n as f64) - sum).abs() < 1e-18,
                "step {n}: {} against {sum}",
                s.strain_at(n as f64)
            );
        }
        assert_eq!(s.strain_at(0.0), 0.0);
        assert_eq!(s.top_speed(10), 2.0);
        assert_eq!(s.top_speed(5), 1.0);
    }

    #[test]
    fn the_steps_to_a_strain_are_the_first_that_reach_it() {
        let s = schedule();
        // Inside the ramp (10 steps, 5.5e-6 of strain), at its end and after it.
        for k in 1..400 {
            let strain = k as f64 * 1.3e-7;
            let n = s.steps_to(strain);
            assert!(
                s.strain_at(n as f64) >= strain * (1.0 - 1e-12),
                "{strain}: {n} steps reach {}",
                s.strain_at(n as f64)
            );
            assert!(
                s.strain_at(n as f64 - 1.0) < strain,
                "{strain}: {} steps already reach it",
                n - 1
            );
        }
        assert_eq!(s.steps_to(0.0), 0);
        assert_eq!(s.steps_to(5.5e-6), 10);
        assert_eq!(s.steps_to(5.5e-6 + 3e-6), 13);
    }

    #[test]
    fn a_broken_beam_is_not_intact() {
        let brk = |beam| BeamBreak {
            beam,
            step: 1,
            midpoint: [0.0; 3],
            dominant: crate::bonds::beam::Dominant::Bending,
            energy_j: 0.0,
        };
        assert_eq!(
            intact_after(4, &[brk(2), brk(0)]),
            vec![false, true, false, true]
        );
    }
}
