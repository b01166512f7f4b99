//! Time integration (model.md §5): the third-order Gear predictor–corrector.
//!
//! The state of a second-order equation `r̈ = a(r, ṙ)` is kept as scaled derivatives
//! `x0 = r, x1 = Δt ṙ, x2 = Δt²/2 r̈, x3 = Δt³/6 r⃛` (Allen & Tildesley, *Computer
//! Simulation of Liquids*, §3.2). The predictor is the Taylor step (Pascal's triangle); forces
//! are evaluated at the predicted state; the corrector adds `c_k (Δt²/2 a_new − x2)` with
//! `c = (1/6, 5/6, 1, 1/3)`.

pub mod gear;
