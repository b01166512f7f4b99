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

/// The burst rule as the breaks come, step by step: the one grouper that the live recording
/// and the analysis share, so that both see the same bursts. A gap of `t_c` or more between
/// consecutive breaks ends a burst.
#[derive(Debug, Clone)]
pub struct BurstGrouper {
    tc_steps: f64,
    dt: f64,
    open: Option<OpenBurst>,
    /// Bursts closed so far (the next burst's id).
    closed: usize,
    /// The last step of the last closed burst.
    last_closed_step: Option<u64>,
    /// Breaks added so far (the next break's index in the log).
    breaks_seen: usize,
}

/// A burst still collecting breaks.
#[derive(Debug, Clone, Copy)]
struct OpenBurst {
    first: u64,
    last: u64,
    size: usize,
    energy_j: f64,
    centre_sum: [f64; 3],
    first_break: usize,
}

/// What [`BurstGrouper::add`] did with a step's breaks.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Joined {
    /// The id of the burst the breaks joined.
    pub id: usize,
    /// When they opened a burst after a closed one: the closed one's waiting time, s.
    pub waiting_time_s: Option<f64>,
}

impl BurstGrouper {
    /// A grouper with the window `tc_steps` (in steps) for a time step `dt` (s).
    pub fn new(tc_steps: f64, dt: f64) -> Self {
        BurstGrouper {
            tc_steps,
            dt,
            open: None,
            closed: 0,
            last_closed_step: None,
            breaks_seen: 0,
        }
    }

    /// Closes the open burst if `step` is `t_c` or more after its last break, and returns it
    /// (waiting time NaN until the next burst starts); `strain_at` gives the strain after a
    /// (fractional) number of steps. Call it for each step before [`BurstGrouper::add`].
    pub fn close_before(&mut self, step: u64, strain_at: impl Fn(f64) -> f64) -> Option<Burst> {
        let open = self.open?;
        if ((step - open.last) as f64) < self.tc_steps {
            return None;
        }
        self.finish(strain_at)
    }

    /// Adds the breaks of one step (none is a no-op), after [`BurstGrouper::close_before`]
    /// for that step.
    pub fn add(&mut self, step: u64, breaks: &[BeamBreak]) -> Option<Joined> {
        if breaks.is_empty() {
            return None;
        }
        let mut waiting_time_s = None;
        let first_break = self.breaks_seen;
        let open = self.open.get_or_insert_with(|| {
            waiting_time_s = self
                .last_closed_step
                .map(|last| (step - last) as f64 * self.dt);
            OpenBurst {
                first: step,
                last: step,
                size: 0,
                energy_j: 0.0,
                centre_sum: [0.0; 3],
                first_break,
            }
        });
        open.last = step;
        for b in breaks {
            open.energy_j += b.energy_j;
            for (c, m) in open.centre_sum.iter_mut().zip(b.midpoint) {
                *c += m;
            }
        }
        open.size += breaks.len();
        self.breaks_seen += breaks.len();
        Some(Joined {
            id: self.closed,
            waiting_time_s,
        })
    }

    /// Closes the open burst, if any, at the end of the log.
    pub fn finish(&mut self, strain_at: impl Fn(f64) -> f64) -> Option<Burst> {
        let b = self.open.take()?;
        let n = b.size as f64;
        let mid_step = 0.5 * (b.first + b.last) as f64;
        let burst = Burst {
            id: self.closed,
            size: b.size,
            first_step: b.first,
            last_step: b.last,
            time_s: mid_step * self.dt,
            duration_s: (b.last - b.first) as f64 * self.dt,
            energy_j: b.energy_j,
            waiting_time_s: f64::NAN,
            position: b.centre_sum.map(|c| c / n),
            strain: strain_at(mid_step),
            first_break: b.first_break,
        };
        self.closed += 1;
        self.last_closed_step = Some(b.last);
        Some(burst)
    }
}

/// Groups `breaks` (sorted by step) into bursts with the window `tc_steps` (in steps), for
/// a time step `dt` (s) and the strain after a (fractional) number of steps `strain_at`:
/// the [`BurstGrouper`] over a finished log.
pub fn group_bursts(
    breaks: &[BeamBreak],
    tc_steps: f64,
    dt: f64,
    strain_at: impl Fn(f64) -> f64,
) -> Vec<Burst> {
    debug_assert!(breaks.windows(2).all(|w| w[0].step <= w[1].step));
    let mut grouper = BurstGrouper::new(tc_steps, dt);
    let mut bursts: Vec<Burst> = Vec::new();
    for same_step in breaks.chunk_by(|a, b| a.step == b.step) {
        let step = same_step[0].step;
        bursts.extend(grouper.close_before(step, &strain_at));
        let joined = grouper.add(step, same_step);
        if let (
            Some(Joined {
                waiting_time_s: Some(w),
                ..
            }),
            Some(prev),
        ) = (joined, bursts.last_mut())
        {
            prev.waiting_time_s = w;
        }
    }
    bursts.extend(grouper.finish(&strain_at));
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

    /// Fed step by step as a run feeds it (every step, most without breaks, with the last
    /// burst closed at the end), the grouper gives the bursts of the finished log exactly,
    /// waiting times and the ids that join them included.
    #[test]
    fn the_live_grouper_gives_the_tables_bursts() {
        let steps = [3u64, 3, 5, 40, 41, 41, 90, 114, 139, 139, 200];
        let breaks: Vec<BeamBreak> = steps
            .iter()
            .enumerate()
            .map(|(k, &n)| at(n, k as f64))
            .collect();
        let strain = |n: f64| n * 2e-4;
        let table = group_bursts(&breaks, 25.0, 0.1, strain);
        let mut live: Vec<Burst> = Vec::new();
        let mut ids = Vec::new();
        let mut g = BurstGrouper::new(25.0, 0.1);
        for step in 0..=260u64 {
            live.extend(g.close_before(step, strain));
            let here: Vec<BeamBreak> = breaks.iter().filter(|b| b.step == step).copied().collect();
            if let Some(j) = g.add(step, &here) {
                if let (Some(w), Some(prev)) = (j.waiting_time_s, live.last_mut()) {
                    prev.waiting_time_s = w;
                }
                ids.push(j.id);
            }
        }
        live.extend(g.finish(strain));
        // 3–5 (gap 35 ends it), 40–41, 90–139 (gaps of 24 and 25: 114 joins, 139 does not),
        // 200.
        let sizes: Vec<usize> = table.iter().map(|b| b.size).collect();
        assert_eq!(sizes, [3, 3, 2, 2, 1]);
        assert_eq!(ids, [0, 0, 1, 1, 2, 2, 3, 4]);
        assert_eq!(live.len(), table.len());
        for (l, t) in live.iter().zip(&table) {
            assert_eq!(
                format!("{l:?}"),
                format!("{t:?}"),
                "the live burst differs from the table's"
            );
        }
    }
}
