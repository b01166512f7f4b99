//! Maximum-likelihood fits of power laws with a stretched-exponential cutoff (paper §V–§VI,
//! model.md §8).
//!
//! **Discrete** (burst sizes): `p(Δ) = Δ^{−ξ} exp(−λ Δ^c) / Z` on the integers
//! `x_min ≤ Δ ≤ x_max`, `Z` the exact sum over that bounded support (a log-sum-exp), the
//! cutoff `Δ* = λ^{−1/c}`. With `c` fixed the model is an exponential family in `(ξ, λ)`: the
//! per-event log-likelihood `L = −ξ ⟨ln Δ⟩ − λ ⟨Δ^c⟩ − ln Z` is concave, its gradient is
//! `(E[ln Δ] − ⟨ln Δ⟩, E[Δ^c] − ⟨Δ^c⟩)` and its Hessian `−Cov(ln Δ, Δ^c)`, so Newton
//! converges; `λ ≥ 0` is kept by projecting onto the boundary. Standard errors come from the
//! inverse of the observed information `n Cov` (faer Cholesky); `c` is profiled (a grid, then
//! a golden-section refinement). The pure power law is `λ = 0`. The profile-likelihood
//! interval of the exponent is where `n (L_max − L_profile) ≤ 1.92` (95 %).
//!
//! **Continuous** (fragment masses): the same family `p(m) ∝ m^{−τ} exp(−(m/m*)^μ)` on
//! `[m_min, m_max]`, with `Z` an integral by Gauss–Legendre quadrature in `ln m`.
//!
//! Internally the cutoff term is `κ (x/x_ref)^c` with `x_ref` the largest datum, which keeps
//! the two parameters on comparable scales; `λ = κ x_ref^{−c}`.
//!
//! The likelihood-ratio test of "power law" (`λ = 0`, on the boundary of the parameter space)
//! against "with cutoff" has `p = ½ P(χ²₁ > 2 n (L_cut − L_pl))`.

use faer::Mat;
use faer::linalg::solvers::DenseSolveCore;
use serde::Serialize;

/// A fitted power law, with or without cutoff.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct PowerLawFit {
    /// Exponent `ξ` (or `τ`).
    pub exponent: f64,
    /// Standard error of the exponent from the observed information.
    pub exponent_se: f64,
    /// Lower end of the 95 % profile-likelihood interval of the exponent.
    pub exponent_lo: f64,
    /// Upper end of that interval.
    pub exponent_hi: f64,
    /// Cutoff rate `λ` (0 for a pure power law), in units of `x^{−c}`.
    pub lambda: f64,
    /// Stretching exponent `c` (or `μ`) of the cutoff (NaN for a pure power law).
    pub stretch: f64,
    /// Cutoff scale `λ^{−1/c}` (infinite for a pure power law or `λ = 0`).
    pub cutoff: f64,
    /// Whether the cutoff was fitted (`false`: pure power law, or cutoff held fixed).
    pub cutoff_fitted: bool,
    /// Maximised log-likelihood (total, not per event).
    pub log_likelihood: f64,
    /// Events used (those in the support).
    pub events: usize,
    /// Lower end of the support.
    pub x_min: f64,
    /// Upper end of the support.
    pub x_max: f64,
    /// Kolmogorov–Smirnov distance between the data and the fitted CDF on the support.
    pub ks: f64,
}

/// `(ln x, t = (x/x_ref)^c)` at the nodes of a support, with a log-weight per node (0 for the
/// integers, the quadrature weight for a continuous support).
struct Nodes {
    ln_x: Vec<f64>,
    t: Vec<f64>,
    ln_w: Vec<f64>,
}

#[derive(Debug, Clone, Copy)]
struct Moments {
    log_z: f64,
    mean: [f64; 2],
    /// `Var ln x`, `Cov(ln x, t)`, `Var t`.
    cov: [f64; 3],
}

impl Nodes {
    fn discrete(x_min: u64, x_max: u64, c: f64, x_ref: f64) -> Self {
        let xs: Vec<f64> = (x_min..=x_max).map(|x| x as f64).collect();
        Nodes {
            ln_x: xs.iter().map(|x| x.ln()).collect(),
            t: xs.iter().map(|x| (x / x_ref).powf(c)).collect(),
            ln_w: vec![0.0; xs.len()],
        }
    }

    /// Gauss–Legendre nodes in `u = ln x` on `[x_min, x_max]` (`dx = x du` in the weight).
    fn continuous(x_min: f64, x_max: f64, c: f64, x_ref: f64) -> Self {
        let (a, b) = (x_min.ln(), x_max.ln());
        let panels = (((b - a) * 4.0).ceil() as usize).clamp(8, 400);
        let (gx, gw) = gauss_legendre_8();
        let h = (b - a) / panels as f64;
        let mut nodes = Nodes {
            ln_x: Vec::new(),
            t: Vec::new(),
            ln_w: Vec::new(),
        };
        for p in 0..panels {
            let mid = a + (p as f64 + 0.5) * h;
            for (x, w) in gx.iter().zip(&gw) {
                let u = mid + 0.5 * h * x;
                nodes.ln_x.push(u);
                nodes.t.push((u - x_ref.ln()).mul_add(c, 0.0).exp());
                nodes.ln_w.push((0.5 * h * w).ln() + u);
            }
        }
        nodes
    }

    fn log_weight(&self, k: usize, xi: f64, kappa: f64) -> f64 {
        self.ln_w[k] - xi * self.ln_x[k] - kappa * self.t[k]
    }

    fn moments(&self, xi: f64, kappa: f64) -> Moments {
        use rayon::prelude::*;
        // Fixed chunks summed in order: the same bits for any number of threads.
        const CHUNK: usize = 8192;
        let n = self.ln_x.len();
        let chunks: Vec<usize> = (0..n.div_ceil(CHUNK)).collect();
        let max = chunks
            .par_iter()
            .map(|&c| {
                (c * CHUNK..((c + 1) * CHUNK).min(n))
                    .map(|k| self.log_weight(k, xi, kappa))
                    .fold(f64::NEG_INFINITY, f64::max)
            })
            .collect::<Vec<f64>>()
            .into_iter()
            .fold(f64::NEG_INFINITY, f64::max);
        let partial: Vec<[f64; 6]> = chunks
            .par_iter()
            .map(|&c| {
                let mut acc = [0.0; 6];
                for k in c * CHUNK..((c + 1) * CHUNK).min(n) {
                    let w = (self.log_weight(k, xi, kappa) - max).exp();
                    let (a, b) = (self.ln_x[k], self.t[k]);
                    acc[0] += w;
                    acc[1] += w * a;
                    acc[2] += w * b;
                    acc[3] += w * a * a;
                    acc[4] += w * a * b;
                    acc[5] += w * b * b;
                }
                acc
            })
            .collect();
        let mut t = [0.0; 6];
        for p in partial {
            for (t, p) in t.iter_mut().zip(p) {
                *t += p;
            }
        }
        let [s, s1, s2, s11, s12, s22] = t;
        let (m1, m2) = (s1 / s, s2 / s);
        Moments {
            log_z: max + s.ln(),
            mean: [m1, m2],
            cov: [
                (s11 / s - m1 * m1).max(0.0),
                s12 / s - m1 * m2,
                (s22 / s - m2 * m2).max(0.0),
            ],
        }
    }

    /// The model's CDF at every node (nodes are in increasing order of x).
    fn cdf(&self, xi: f64, kappa: f64) -> Vec<f64> {
        let log_z = self.moments(xi, kappa).log_z;
        let mut acc = 0.0;
        (0..self.ln_x.len())
            .map(|k| {
                acc += (self.log_weight(k, xi, kappa) - log_z).exp();
                acc.min(1.0)
            })
            .collect()
    }
}

fn gauss_legendre_8() -> ([f64; 8], [f64; 8]) {
    (
        [
            -0.960_289_856_497_536_3,
            -0.796_666_477_413_626_7,
            -0.525_532_409_916_329,
            -0.183_434_642_495_649_8,
            0.183_434_642_495_649_8,
            0.525_532_409_916_329,
            0.796_666_477_413_626_7,
            0.960_289_856_497_536_3,
        ],
        [
            0.101_228_536_290_376_26,
            0.222_381_034_453_374_5,
            0.313_706_645_877_887_3,
            0.362_683_783_378_362,
            0.362_683_783_378_362,
            0.313_706_645_877_887_3,
            0.222_381_034_453_374_5,
            0.101_228_536_290_376_26,
        ],
    )
}

/// A data set on a support with a fixed `c`.
struct Problem {
    nodes: Nodes,
    /// `⟨ln x⟩`, `⟨(x/x_ref)^c⟩` of the data.
    d: [f64; 2],
    n: usize,
}

impl Problem {
    fn new(nodes: Nodes, data: &[f64], c: f64, x_ref: f64) -> Self {
        let n = data.len();
        let d = [
            data.iter().map(|x| x.ln()).sum::<f64>() / n as f64,
            data.iter().map(|x| (x / x_ref).powf(c)).sum::<f64>() / n as f64,
        ];
        Problem { nodes, d, n }
    }

    /// Per-event log-likelihood.
    fn ll(&self, xi: f64, kappa: f64) -> f64 {
        self.eval(xi, kappa).0
    }

    /// Per-event log-likelihood and the model's moments.
    fn eval(&self, xi: f64, kappa: f64) -> (f64, Moments) {
        let m = self.nodes.moments(xi, kappa);
        (-xi * self.d[0] - kappa * self.d[1] - m.log_z, m)
    }

    /// Maximises over ξ with κ fixed.
    fn fit_xi(&self, mut xi: f64, kappa: f64) -> f64 {
        for _ in 0..200 {
            let m = self.nodes.moments(xi, kappa);
            if m.cov[0] <= 0.0 {
                break;
            }
            let step = ((m.mean[0] - self.d[0]) / m.cov[0]).clamp(-1.0, 1.0);
            xi += step;
            if step.abs() < 1e-11 * (1.0 + xi.abs()) {
                break;
            }
        }
        xi
    }

    /// Maximises over κ ≥ 0 with ξ fixed.
    fn fit_kappa(&self, xi: f64, mut kappa: f64) -> f64 {
        for _ in 0..200 {
            let m = self.nodes.moments(xi, kappa);
            let g = m.mean[1] - self.d[1];
            if kappa == 0.0 && g <= 0.0 {
                return 0.0;
            }
            if m.cov[2] <= 0.0 {
                break;
            }
            let next = (kappa + g / m.cov[2]).max(0.0);
            let done = (next - kappa).abs() < 1e-11 * (1.0 + kappa);
            kappa = next;
            if done {
                break;
            }
        }
        kappa
    }

    /// Maximises over (ξ, κ ≥ 0) by projected Newton with backtracking.
    fn fit_both(&self, mut xi: f64, mut kappa: f64) -> (f64, f64) {
        let (mut f, mut m) = self.eval(xi, kappa);
        for _ in 0..300 {
            let g = [m.mean[0] - self.d[0], m.mean[1] - self.d[1]];
            if kappa == 0.0 && g[1] <= 0.0 {
                // The likelihood pushes κ below its bound: optimise ξ alone there.
                let x = self.fit_xi(xi, 0.0);
                let m0 = self.nodes.moments(x, 0.0);
                if m0.mean[1] - self.d[1] <= 0.0 {
                    return (x, 0.0);
                }
                xi = x;
                (f, m) = self.eval(xi, kappa);
                continue;
            }
            let [v11, v12, v22] = m.cov;
            let det = v11 * v22 - v12 * v12;
            if det <= 0.0 || !det.is_finite() {
                break;
            }
            let dx = (v22 * g[0] - v12 * g[1]) / det;
            let dk = (v11 * g[1] - v12 * g[0]) / det;
            let mut t = 1.0;
            let mut moved = false;
            for _ in 0..60 {
                let (nx, nk) = (xi + t * dx, (kappa + t * dk).max(0.0));
                let (nf, nm) = self.eval(nx, nk);
                if nf >= f - 1e-14 * f.abs() {
                    moved = (nx - xi).abs() > 1e-11 * (1.0 + xi.abs())
                        || (nk - kappa).abs() > 1e-11 * (1.0 + kappa.abs());
                    xi = nx;
                    kappa = nk;
                    f = nf;
                    m = nm;
                    break;
                }
                t *= 0.5;
            }
            if !moved {
                break;
            }
        }
        (xi, kappa)
    }

    /// Standard errors of (ξ, κ) from the inverse observed information `n Cov` (faer); only
    /// ξ's when κ is not free.
    fn standard_errors(&self, xi: f64, kappa: f64, kappa_free: bool) -> (f64, f64) {
        let m = self.nodes.moments(xi, kappa);
        let n = self.n as f64;
        if !kappa_free {
            return ((1.0 / (n * m.cov[0])).sqrt(), f64::NAN);
        }
        let info = Mat::<f64>::from_fn(2, 2, |i, j| {
            n * match (i, j) {
                (0, 0) => m.cov[0],
                (1, 1) => m.cov[2],
                _ => m.cov[1],
            }
        });
        match info.llt(faer::Side::Lower) {
            Ok(llt) => {
                let inv = llt.inverse();
                (inv[(0, 0)].max(0.0).sqrt(), inv[(1, 1)].max(0.0).sqrt())
            }
            Err(_) => ((1.0 / (n * m.cov[0])).sqrt(), f64::NAN),
        }
    }

    /// The 95 % profile-likelihood interval of ξ: where `n (L_max − L_prof(ξ)) = 1.92`, with κ
    /// re-maximised when `kappa_free` (else held).
    fn profile_interval(&self, xi: f64, kappa: f64, se: f64, kappa_free: bool) -> (f64, f64) {
        let best = self.ll(xi, kappa);
        let n = self.n as f64;
        let drop = |x: f64| -> f64 {
            let k = if kappa_free {
                self.fit_kappa(x, kappa)
            } else {
                kappa
            };
            n * (best - self.ll(x, k)) - 1.92
        };
        let side = |dir: f64| -> f64 {
            let mut step = if se.is_finite() && se > 0.0 {
                2.0 * se
            } else {
                0.1
            };
            // Bracket: drop < 0 inside, ≥ 0 outside.
            let (mut inner, mut f_in) = (xi, drop(xi));
            let mut outer = xi + dir * step;
            let mut f_out = drop(outer);
            let mut tries = 0;
            while f_out < 0.0 && tries < 40 {
                (inner, f_in) = (outer, f_out);
                step *= 2.0;
                outer = xi + dir * step;
                f_out = drop(outer);
                tries += 1;
            }
            // Regula falsi with the Illinois rule: the profile is nearly quadratic, so a few
            // evaluations reach the root to 1e-9 of the exponent.
            let mut last_side = 0;
            for _ in 0..60 {
                let x = outer - f_out * (outer - inner) / (f_out - f_in);
                if !x.is_finite() || (outer - inner).abs() < 1e-9 * (1.0 + xi.abs()) {
                    break;
                }
                let f = drop(x);
                if f.abs() < 1e-9 {
                    return x;
                }
                if f < 0.0 {
                    (inner, f_in) = (x, f);
                    if last_side == -1 {
                        f_out *= 0.5;
                    }
                    last_side = -1;
                } else {
                    (outer, f_out) = (x, f);
                    if last_side == 1 {
                        f_in *= 0.5;
                    }
                    last_side = 1;
                }
            }
            0.5 * (inner + outer)
        };
        (side(-1.0), side(1.0))
    }
}

/// Kolmogorov–Smirnov distance of sorted integer data against a discrete CDF on
/// `x_min..=x_max` (the largest gap at the integers of the support).
fn ks_discrete(sorted: &[f64], cdf: &[f64], x_min: u64) -> f64 {
    let n = sorted.len() as f64;
    let mut j = 0;
    let mut d: f64 = 0.0;
    for (k, f) in cdf.iter().enumerate() {
        let x = (x_min + k as u64) as f64;
        while j < sorted.len() && sorted[j] <= x {
            j += 1;
        }
        d = d.max((j as f64 / n - f).abs());
    }
    d
}

/// Kolmogorov–Smirnov distance of sorted continuous data against a CDF known at the nodes
/// `ln x` (linear interpolation in between).
fn ks_continuous(sorted: &[f64], ln_x: &[f64], cdf: &[f64], x_min: f64) -> f64 {
    let n = sorted.len() as f64;
    let f_at = |x: f64| -> f64 {
        let u = x.ln();
        let k = ln_x.partition_point(|&v| v < u);
        if k == 0 {
            let u0 = x_min.ln();
            return cdf[0] * ((u - u0) / (ln_x[0] - u0)).clamp(0.0, 1.0);
        }
        if k >= ln_x.len() {
            return 1.0;
        }
        let s = (u - ln_x[k - 1]) / (ln_x[k] - ln_x[k - 1]);
        cdf[k - 1] + s * (cdf[k] - cdf[k - 1])
    };
    let mut d: f64 = 0.0;
    for (i, &x) in sorted.iter().enumerate() {
        let f = f_at(x);
        d = d
            .max((f - i as f64 / n).abs())
            .max(((i + 1) as f64 / n - f).abs());
    }
    d
}

/// How the cutoff enters a fit.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Cutoff {
    /// Pure power law.
    None,
    /// Fitted: λ free, c profiled over `[c_min, c_max]`.
    Fitted {
        /// Smallest stretching exponent tried.
        c_min: f64,
        /// Largest.
        c_max: f64,
    },
    /// Held at a given `λ` and `c` (e.g. the pooled fit's, in a 200-event window).
    Fixed {
        /// λ, in units of `x^{−c}`.
        lambda: f64,
        /// c.
        c: f64,
    },
}

/// The support: integers or a continuous range.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Domain {
    /// Integers `x_min..=x_max`.
    Discrete {
        /// Smallest value.
        x_min: u64,
        /// Largest value (e.g. the number of beams).
        x_max: u64,
    },
    /// Reals in `[x_min, x_max]`.
    Continuous {
        /// Smallest value.
        x_min: f64,
        /// Largest value.
        x_max: f64,
    },
}

/// Fits `p(x) ∝ x^{−ξ} exp(−λ x^c)` to the data inside `domain` (data outside are left out).
/// `None` with fewer than 2 events in the domain or all of them equal.
pub fn fit(data: &[f64], domain: Domain, cutoff: Cutoff) -> Option<PowerLawFit> {
    let (lo, hi) = match domain {
        Domain::Discrete { x_min, x_max } => (x_min.max(1) as f64, x_max as f64),
        Domain::Continuous { x_min, x_max } => (x_min, x_max),
    };
    let mut inside: Vec<f64> = data
        .iter()
        .cloned()
        .filter(|x| x.is_finite() && *x >= lo && *x <= hi)
        .collect();
    if inside.len() < 2 || hi.is_nan() || lo.is_nan() || hi <= lo {
        return None;
    }
    inside.sort_by(f64::total_cmp);
    if inside[0] == inside[inside.len() - 1] {
        return None;
    }
    let x_ref = inside[inside.len() - 1];
    let problem = |c: f64| -> Problem {
        let nodes = match domain {
            Domain::Discrete { x_min, x_max } => Nodes::discrete(x_min.max(1), x_max, c, x_ref),
            Domain::Continuous { x_min, x_max } => Nodes::continuous(x_min, x_max, c, x_ref),
        };
        Problem::new(nodes, &inside, c, x_ref)
    };
    // A pure power law first: the start of every other fit.
    let (c, xi, kappa, p, kappa_free) = match cutoff {
        Cutoff::None => {
            let p = problem(1.0);
            let xi = p.fit_xi(1.5, 0.0);
            (f64::NAN, xi, 0.0, p, false)
        }
        Cutoff::Fixed { lambda, c } => {
            let p = problem(c);
            let kappa = lambda * x_ref.powf(c);
            let xi = p.fit_xi(1.5, kappa);
            (c, xi, kappa, p, false)
        }
        Cutoff::Fitted { c_min, c_max } => {
            let start = problem(1.0).fit_xi(1.5, 0.0);
            let at = |c: f64| -> (f64, f64, f64) {
                let p = problem(c);
                let (xi, kappa) = p.fit_both(start, 0.0);
                (p.ll(xi, kappa), xi, kappa)
            };
            // Grid, then golden section around the best grid point.
            let grid: Vec<f64> = (0..=12)
                .map(|k| c_min * (c_max / c_min).powf(k as f64 / 12.0))
                .collect();
            let scores: Vec<f64> = grid.iter().map(|&c| at(c).0).collect();
            let best = (0..grid.len())
                .max_by(|&a, &b| scores[a].total_cmp(&scores[b]))
                .unwrap_or(0);
            let (mut a, mut b) = (
                grid[best.saturating_sub(1)],
                grid[(best + 1).min(grid.len() - 1)],
            );
            let g = 0.618_033_988_75;
            let (mut c1, mut c2) = (b - g * (b - a), a + g * (b - a));
            let (mut f1, mut f2) = (at(c1).0, at(c2).0);
            for _ in 0..25 {
                if f1 >= f2 {
                    b = c2;
                    c2 = c1;
                    f2 = f1;
                    c1 = b - g * (b - a);
                    f1 = at(c1).0;
                } else {
                    a = c1;
                    c1 = c2;
                    f1 = f2;
                    c2 = a + g * (b - a);
                    f2 = at(c2).0;
                }
            }
            let c = if f1 >= f2 { c1 } else { c2 };
            let c = if scores[best] > f1.max(f2) {
                grid[best]
            } else {
                c
            };
            let p = problem(c);
            let (xi, kappa) = p.fit_both(start, 0.0);
            (c, xi, kappa, p, true)
        }
    };
    let free = kappa_free && kappa > 0.0;
    let (mut se, _) = p.standard_errors(xi, kappa, free);
    if free {
        // c was fitted too: the error of ξ from the full (ξ, κ, c) information, by central
        // differences of the log-likelihood, so that the correlation of ξ with c counts.
        let total = |t: [f64; 3]| problem(t[2]).ll(t[0], t[1]) * inside.len() as f64;
        if let Some(full) = hessian_se(&total, [xi, kappa, c]) {
            se = full;
        }
    }
    let (ci_lo, ci_hi) = p.profile_interval(xi, kappa, se, free);
    let cdf = p.nodes.cdf(xi, kappa);
    let ks = match domain {
        Domain::Discrete { x_min, .. } => ks_discrete(&inside, &cdf, x_min.max(1)),
        Domain::Continuous { x_min, .. } => ks_continuous(&inside, &p.nodes.ln_x, &cdf, x_min),
    };
    let lambda = if c.is_finite() {
        kappa / x_ref.powf(c)
    } else {
        0.0
    };
    Some(PowerLawFit {
        exponent: xi,
        exponent_se: se,
        exponent_lo: ci_lo,
        exponent_hi: ci_hi,
        lambda,
        stretch: c,
        cutoff: if lambda > 0.0 {
            lambda.powf(-1.0 / c)
        } else {
            f64::INFINITY
        },
        cutoff_fitted: kappa_free,
        log_likelihood: p.ll(xi, kappa) * p.n as f64,
        events: p.n,
        x_min: lo,
        x_max: hi,
        ks,
    })
}

/// The standard error of the first parameter from the inverse of the negated Hessian of `f`
/// at its maximum `t` (central differences, faer Cholesky); `None` if that is not positive
/// definite.
fn hessian_se(f: &dyn Fn([f64; 3]) -> f64, t: [f64; 3]) -> Option<f64> {
    let h: Vec<f64> = t.iter().map(|v| 1e-4 * (1.0 + v.abs())).collect();
    let at = |di: [f64; 3]| {
        let mut x = t;
        for k in 0..3 {
            x[k] += di[k];
        }
        f(x)
    };
    let f0 = f(t);
    let mut hess = Mat::<f64>::zeros(3, 3);
    for i in 0..3 {
        for j in i..3 {
            let v = if i == j {
                let mut e = [0.0; 3];
                e[i] = h[i];
                let mut m = [0.0; 3];
                m[i] = -h[i];
                (at(e) - 2.0 * f0 + at(m)) / (h[i] * h[i])
            } else {
                let mut pp = [0.0; 3];
                pp[i] = h[i];
                pp[j] = h[j];
                let mut pm = pp;
                pm[j] = -h[j];
                let mut mp = pp;
                mp[i] = -h[i];
                let mut mm = [0.0; 3];
                mm[i] = -h[i];
                mm[j] = -h[j];
                (at(pp) - at(pm) - at(mp) + at(mm)) / (4.0 * h[i] * h[j])
            };
            hess[(i, j)] = -v;
            hess[(j, i)] = -v;
        }
    }
    let inv = hess.llt(faer::Side::Lower).ok()?.inverse();
    let var = inv[(0, 0)];
    (var.is_finite() && var > 0.0).then(|| var.sqrt())
}

/// The boundary-corrected likelihood-ratio test of a pure power law against one with a
/// cutoff (both fitted to the same data and support): the statistic `2 (ℓ_cut − ℓ_pl)` and
/// its p-value `½ P(χ²₁ > statistic)` (small: the cutoff is needed).
pub fn likelihood_ratio(pure: &PowerLawFit, with_cutoff: &PowerLawFit) -> (f64, f64) {
    let stat = (2.0 * (with_cutoff.log_likelihood - pure.log_likelihood)).max(0.0);
    // P(χ²₁ > s) = erfc(√(s/2)).
    (stat, 0.5 * crate::sample::radii::erfc((0.5 * stat).sqrt()))
}
