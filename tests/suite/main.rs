//! crackle's integration tests, one binary (rerun is linked once, not once per file): each
//! module proves one family of known answers or guarantees, named for what it proves;
//! `common` holds the shared fixtures (the tiny configuration, the cached packings).

#[macro_use]
mod common;
mod beam_element_known_answers;
mod blueprints_match_code;
mod bonded_dynamics_conserves;
mod broken_contact;
mod cli_writes_documented_files;
mod compare_recordings;
mod compression_experiment;
mod config_rejects_bad_values;
mod contact_friction;
mod correlation_dimension;
mod crackling_statistics;
mod delaunay_is_exact;
mod ensemble_resume_and_shards;
mod grain_order_is_a_layout;
mod hertz_impact;
mod implicit_known_answers;
mod packing_has_no_overlaps;
mod powerlaw_fits;
mod radius_density_matches_analytic;
mod reliability;
mod session_keeps_a_failed_run;
mod thread_count_determinism;
