//! The dynamic state of an engine, what a checkpoint keeps (see [`Engine::state`]), apart
//! from what [`Engine::new`] rebuilds from the bonded sample.

use super::{Engine, Motion};

/// The dynamic state of an [`Engine`] (see [`Engine::state`]).
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct EngineState {
    /// Steps taken.
    pub step: u64,
    /// Whether the Gear derivatives have been started.
    pub started: bool,
    /// Contact list rebuilds so far.
    pub contact_rebuilds: u64,
    /// The grains' positions, orientations and their Gear derivatives.
    pub motion: Motion,
    /// Which beams are intact.
    pub intact: Vec<bool>,
    /// The contact candidates with their tangential history.
    pub contacts: crate::contacts::ContactList,
}

/// An [`EngineState`] borrowed from the engine (or from an owned state): it serializes to the
/// same bytes, field for field, without copying the grains' motion, so that writing a
/// checkpoint of a million grains costs no memory beside the engine's.
#[derive(Debug, Clone, Copy, serde::Serialize)]
pub struct EngineStateView<'a> {
    /// Steps taken.
    pub step: u64,
    /// Whether the Gear derivatives have been started.
    pub started: bool,
    /// Contact list rebuilds so far.
    pub contact_rebuilds: u64,
    /// The grains' positions, orientations and their Gear derivatives.
    pub motion: &'a Motion,
    /// Which beams are intact.
    pub intact: &'a [bool],
    /// The contact candidates with their tangential history.
    pub contacts: &'a crate::contacts::ContactList,
}

impl EngineStateView<'_> {
    /// The state, copied.
    pub fn to_state(&self) -> EngineState {
        EngineState {
            step: self.step,
            started: self.started,
            contact_rebuilds: self.contact_rebuilds,
            motion: self.motion.clone(),
            intact: self.intact.to_vec(),
            contacts: self.contacts.clone(),
        }
    }
}

impl EngineState {
    /// This state, borrowed.
    pub fn view(&self) -> EngineStateView<'_> {
        EngineStateView {
            step: self.step,
            started: self.started,
            contact_rebuilds: self.contact_rebuilds,
            motion: &self.motion,
            intact: &self.intact,
            contacts: &self.contacts,
        }
    }
}

impl Engine {
    /// The dynamic state, borrowed (what [`Engine::state`] copies).
    pub fn state_view(&self) -> EngineStateView<'_> {
        EngineStateView {
            step: self.step,
            started: self.started,
            contact_rebuilds: self.contact_rebuilds,
            motion: &self.bodies.motion,
            intact: &self.net.intact,
            contacts: &self.contact_list,
        }
    }

    /// The dynamic state (what a checkpoint keeps): everything that the next steps depend on
    /// and that [`Engine::new`] does not rebuild from the bonded sample.
    pub fn state(&self) -> EngineState {
        self.state_view().to_state()
    }

    /// Puts the engine (made by [`Engine::new`] for the same sample) into `state`; an error
    /// names what does not fit.
    pub fn restore(&mut self, state: EngineState) -> Result<(), String> {
        let n = self.bodies.len();
        let lens = state.motion.lengths();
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
        self.bodies.motion = state.motion;
        self.net.intact = state.intact;
        self.step = state.step;
        self.started = state.started;
        self.contact_rebuilds = state.contact_rebuilds;
        self.contact_list = state.contacts;
        self.touch_stale = true;
        Ok(())
    }
}
