//! The dynamic state of an engine, what a checkpoint keeps (see [`Engine::state`]), apart
//! from what [`Engine::new`] rebuilds from the bonded sample.

use nalgebra::{UnitQuaternion, Vector3};

use super::Engine;

/// The dynamic state of an [`Engine`] (see [`Engine::state`]).
#[derive(Debug, Clone, PartialEq)]
pub struct EngineState {
    /// Steps taken.
    pub step: u64,
    /// Whether the Gear derivatives have been started.
    pub started: bool,
    /// Contact list rebuilds so far.
    pub contact_rebuilds: u64,
    /// Positions, m.
    pub pos: Vec<Vector3<f64>>,
    /// Scaled Gear derivatives of the positions.
    pub x1: Vec<Vector3<f64>>,
    /// See `x1`.
    pub x2: Vec<Vector3<f64>>,
    /// See `x1`.
    pub x3: Vec<Vector3<f64>>,
    /// Orientations.
    pub q: Vec<UnitQuaternion<f64>>,
    /// Angular velocities, rad/s, and their scaled Gear derivatives.
    pub w0: Vec<Vector3<f64>>,
    /// See `w0`.
    pub w1: Vec<Vector3<f64>>,
    /// See `w0`.
    pub w2: Vec<Vector3<f64>>,
    /// See `w0`.
    pub w3: Vec<Vector3<f64>>,
    /// Which beams are intact.
    pub intact: Vec<bool>,
    /// The contact candidates with their tangential history.
    pub contacts: crate::contacts::ContactList,
}

impl Engine {
    /// The dynamic state (what a checkpoint keeps): everything that the next steps depend on
    /// and that [`Engine::new`] does not rebuild from the bonded sample.
    pub fn state(&self) -> EngineState {
        let b = &self.bodies;
        EngineState {
            step: self.step,
            started: self.started,
            contact_rebuilds: self.contact_rebuilds,
            pos: b.pos.clone(),
            x1: b.x1.clone(),
            x2: b.x2.clone(),
            x3: b.x3.clone(),
            q: b.q.clone(),
            w0: b.w0.clone(),
            w1: b.w1.clone(),
            w2: b.w2.clone(),
            w3: b.w3.clone(),
            intact: self.net.intact.clone(),
            contacts: self.contact_list.clone(),
        }
    }

    /// Puts the engine (made by [`Engine::new`] for the same sample) into `state`; an error
    /// names what does not fit.
    pub fn restore(&mut self, state: EngineState) -> Result<(), String> {
        let n = self.bodies.len();
        let lens = [
            state.pos.len(),
            state.x1.len(),
            state.x2.len(),
            state.x3.len(),
            state.q.len(),
            state.w0.len(),
            state.w1.len(),
            state.w2.len(),
            state.w3.len(),
        ];
        if lens.iter().any(|&l| l != n) {
            return Err(format!("state of {lens:?} grains for a sample of {n}"));
        }
        if state.intact.len() != self.net.len() {
            return Err(format!(
                "state of {} beams for a sample of {}",
                state.intact.len(),
                self.net.len()
            ));
        }
        let c = &state.contacts;
        let pairs_ok = c.pairs.len() == c.history.len()
            && c.pairs.iter().all(|&(i, j)| i < j && (j as usize) < n)
            && (c.built_at.is_empty() || c.built_at.len() == n)
            && (c.offsets.is_empty() || c.offsets.len() == n + 1)
            && c.incidence
                .iter()
                .all(|&(k, _)| (k as usize) < c.pairs.len());
        if !pairs_ok {
            return Err("inconsistent contact list".into());
        }
        let b = &mut self.bodies;
        b.pos = state.pos;
        b.x1 = state.x1;
        b.x2 = state.x2;
        b.x3 = state.x3;
        b.q = state.q;
        b.w0 = state.w0;
        b.w1 = state.w1;
        b.w2 = state.w2;
        b.w3 = state.w3;
        self.net.intact = state.intact;
        self.bonded = (0..self.net.len())
            .filter(|&k| self.net.intact[k])
            .map(|k| (self.net.a[k], self.net.b[k]))
            .collect();
        self.step = state.step;
        self.started = state.started;
        self.contact_rebuilds = state.contact_rebuilds;
        self.contact_list = state.contacts;
        Ok(())
    }
}
