//! Analysis of what the simulation produced (paper §IV–§VI). For now: least-squares line
//! fits (faer), used by the packing statistics; the burst and fragment statistics build on it.

pub mod lsq;
