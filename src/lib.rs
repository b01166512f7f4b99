//! # crackle
//!
//! A discrete element simulator of porous sedimentary rock failing under uniaxial
//! compression, after Kun, Varga, Lennartz-Sassinek & Main, "Approach to failure in porous
//! granular materials under compression", PRE 88, 062207 (2013).
//!
//! The flow: `sample` (sequential sedimentation) → bonds → simulation → bursts → analysis →
//! outputs. Physics modules take and return plain data; [`io`], [`session`] (a whole run
//! with its files) and the command line are the outer ring that touches files, and
//! [`telemetry`] is the only place that knows Rerun.

#![warn(missing_docs)]

pub mod analysis;
pub mod bonds;
pub mod checkpoint;
pub mod compression;
pub mod config;
pub mod contacts;
pub mod engine;
pub mod ensemble;
pub mod error;
pub mod experiment;
pub mod implicit;
pub mod integrate;
pub mod io;
pub mod outdir;
pub mod progress;
pub mod reproduction;
pub mod sample;
pub mod session;
pub mod telemetry;

pub use config::{Config, Overrides, Preset};
pub use error::{ConfigError, Error, Result};
