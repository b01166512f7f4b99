//! Analysis of what the simulation produced (paper §IV–§VI): least-squares line fits (faer),
//! the reading of the stress–strain curve, bursts of beam breaks, fragments and the damage
//! band.

pub mod bursts;
pub mod crackling;
pub mod curve;
pub mod fragments;
pub mod lsq;
pub mod powerlaw;
pub mod spatial;
