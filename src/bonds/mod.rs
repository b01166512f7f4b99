//! Cohesion (paper §II.B, model.md §2–§3): breakable Euler–Bernoulli beams between grains.
//!
//! Second stage of the flow: `Packing → beams`. So far the beam element itself
//! ([`beam`]); the Delaunay network that places the beams comes with the engine.

pub mod beam;
pub mod delaunay;
pub mod network;
