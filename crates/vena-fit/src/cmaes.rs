//! CMA-ES (covariance matrix adaptation evolution strategy, Hansen's (mu/mu_w, lambda)
//! formulation: N. Hansen, "The CMA Evolution Strategy: A Tutorial", arXiv:1604.00772, with
//! its default constants), restarted from a random point of the unit cube with a doubled
//! population (IPOP, Auger & Hansen, CEC 2005).
//!
//! Deterministic: the samples come from a fixed seed, and a generation's points are evaluated
//! in parallel but ranked by cost, then by index. Written here (about 200 lines) because the
//! crates that offer it (`cmaes` 0.2, `fcmaes-core` 0.1, `haru_cmaes` 1.0) bring nalgebra, and
//! `fcmaes-core` a second copy of rand, for it.

use rand::{RngExt, SeedableRng};
use rand_distr::{Distribution, StandardNormal};

/// Settings of a minimisation.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CmaesConfig {
    /// Initial step size, in the units of x (default 0.3: the fit's unit cube).
    pub sigma0: f64,
    /// Budget of objective evaluations over all restarts (default 6000).
    pub max_evaluations: usize,
    /// Most restarts after the first run (default 3), each from a random point of the unit
    /// cube with twice the population of the one before.
    pub restarts: usize,
    /// Seed of the samples (default 7).
    pub seed: u64,
    /// A run stops when sigma times the largest axis falls below this (default 1e-5).
    pub tol_x: f64,
}

impl Default for CmaesConfig {
    fn default() -> Self {
        Self {
            sigma0: 0.3,
            max_evaluations: 6000,
            restarts: 3,
            seed: 7,
            tol_x: 1e-5,
        }
    }
}

/// The best point found.
#[derive(Clone, Debug, PartialEq)]
pub struct Minimum {
    /// Where.
    pub x: Vec<f64>,
    /// Its cost.
    pub cost: f64,
    /// Evaluations used.
    pub evaluations: usize,
    /// Runs done (1 + restarts).
    pub runs: usize,
}

/// Eigen-decomposition of the symmetric matrix `a` (n x n, row-major) by cyclic Jacobi
/// rotations: (eigenvalues, eigenvectors as the columns of a row-major matrix).
pub fn symmetric_eigen(a: &[f64], n: usize) -> (Vec<f64>, Vec<f64>) {
    let mut a = a.to_vec();
    let mut v = vec![0.0; n * n];
    for i in 0..n {
        v[i * n + i] = 1.0;
    }
    for _sweep in 0..60 {
        let off: f64 = (0..n)
            .flat_map(|i| (0..n).filter(move |&j| j != i).map(move |j| (i, j)))
            .map(|(i, j)| a[i * n + j] * a[i * n + j])
            .sum();
        if off < 1e-30 {
            break;
        }
        for p in 0..n {
            for q in p + 1..n {
                let apq = a[p * n + q];
                if apq.abs() < 1e-300 {
                    continue;
                }
                let theta = (a[q * n + q] - a[p * n + p]) / (2.0 * apq);
                let sign = if theta >= 0.0 { 1.0 } else { -1.0 };
                let t = sign / (theta.abs() + (theta * theta + 1.0).sqrt());
                let c = 1.0 / (t * t + 1.0).sqrt();
                let s = t * c;
                for k in 0..n {
                    let (akp, akq) = (a[k * n + p], a[k * n + q]);
                    a[k * n + p] = c * akp - s * akq;
                    a[k * n + q] = s * akp + c * akq;
                }
                for k in 0..n {
                    let (apk, aqk) = (a[p * n + k], a[q * n + k]);
                    a[p * n + k] = c * apk - s * aqk;
                    a[q * n + k] = s * apk + c * aqk;
                }
                for k in 0..n {
                    let (vkp, vkq) = (v[k * n + p], v[k * n + q]);
                    v[k * n + p] = c * vkp - s * vkq;
                    v[k * n + q] = s * vkp + c * vkq;
                }
            }
        }
    }
    ((0..n).map(|i| a[i * n + i]).collect(), v)
}

/// Minimises `f` from `x0` (evaluated in parallel within a generation); `on_run` is called
/// after each run.
pub fn minimise(
    f: &(dyn Fn(&[f64]) -> f64 + Sync),
    x0: &[f64],
    config: &CmaesConfig,
    on_run: &(dyn Fn() + Sync),
) -> Minimum {
    let n = x0.len();
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(config.seed);
    let mut best = Minimum {
        x: x0.to_vec(),
        cost: f(x0),
        evaluations: 1,
        runs: 0,
    };
    let base_lambda = 4 + (3.0 * (n as f64).ln()).floor() as usize;
    for run in 0..=config.restarts {
        if best.evaluations >= config.max_evaluations {
            break;
        }
        let lambda = base_lambda << run;
        // IPOP: a restart begins anywhere in the unit cube, with a larger population.
        let start: Vec<f64> = if run == 0 {
            x0.to_vec()
        } else {
            (0..n).map(|_| rng.random::<f64>()).collect()
        };
        one_run(f, &start, lambda, config, &mut rng, &mut best);
        best.runs += 1;
        on_run();
    }
    best
}

/// One CMA-ES run of population `lambda` from `m`, updating `best`.
fn one_run(
    f: &(dyn Fn(&[f64]) -> f64 + Sync),
    m: &[f64],
    lambda: usize,
    config: &CmaesConfig,
    rng: &mut rand_chacha::ChaCha8Rng,
    best: &mut Minimum,
) {
    use rayon::prelude::*;
    let n = m.len();
    let nf = n as f64;
    let mu = lambda / 2;
    let raw: Vec<f64> = (0..mu)
        .map(|i| ((mu as f64) + 0.5).ln() - ((i + 1) as f64).ln())
        .collect();
    let total: f64 = raw.iter().sum();
    let w: Vec<f64> = raw.iter().map(|x| x / total).collect();
    let mueff = 1.0 / w.iter().map(|x| x * x).sum::<f64>();
    let cc = (4.0 + mueff / nf) / (nf + 4.0 + 2.0 * mueff / nf);
    let cs = (mueff + 2.0) / (nf + mueff + 5.0);
    let c1 = 2.0 / ((nf + 1.3).powi(2) + mueff);
    let cmu = (1.0 - c1).min(2.0 * (mueff - 2.0 + 1.0 / mueff) / ((nf + 2.0).powi(2) + mueff));
    let damps = 1.0 + 2.0 * (((mueff - 1.0) / (nf + 1.0)).sqrt() - 1.0).max(0.0) + cs;
    let chi_n = nf.sqrt() * (1.0 - 1.0 / (4.0 * nf) + 1.0 / (21.0 * nf * nf));

    let mut mean = m.to_vec();
    let mut sigma = config.sigma0;
    let mut c = vec![0.0; n * n];
    for i in 0..n {
        c[i * n + i] = 1.0;
    }
    let (mut pc, mut ps) = (vec![0.0; n], vec![0.0; n]);
    let mut history: Vec<f64> = Vec::new();
    for generation in 0.. {
        if best.evaluations + lambda > config.max_evaluations {
            return;
        }
        let (d2, b) = symmetric_eigen(&c, n);
        let d: Vec<f64> = d2.iter().map(|x| x.max(1e-20).sqrt()).collect();
        // y = B D z for each offspring.
        let ys: Vec<Vec<f64>> = (0..lambda)
            .map(|_| {
                let z: Vec<f64> = (0..n).map(|_| StandardNormal.sample(rng)).collect();
                (0..n)
                    .map(|i| (0..n).map(|j| b[i * n + j] * d[j] * z[j]).sum())
                    .collect()
            })
            .collect();
        let xs: Vec<Vec<f64>> = ys
            .iter()
            .map(|y| mean.iter().zip(y).map(|(m, y)| m + sigma * y).collect())
            .collect();
        let costs: Vec<f64> = xs.par_iter().map(|x| f(x)).collect();
        best.evaluations += lambda;
        let mut order: Vec<usize> = (0..lambda).collect();
        order.sort_by(|&i, &j| costs[i].total_cmp(&costs[j]).then(i.cmp(&j)));
        if costs[order[0]] < best.cost {
            best.cost = costs[order[0]];
            best.x.clone_from(&xs[order[0]]);
        }
        let yw: Vec<f64> = (0..n)
            .map(|k| (0..mu).map(|i| w[i] * ys[order[i]][k]).sum())
            .collect();
        for (mk, yk) in mean.iter_mut().zip(&yw) {
            *mk += sigma * yk;
        }
        // C^(-1/2) yw = B D^-1 B^T yw.
        let bty: Vec<f64> = (0..n)
            .map(|j| (0..n).map(|i| b[i * n + j] * yw[i]).sum::<f64>() / d[j])
            .collect();
        let ps_gain = (cs * (2.0 - cs) * mueff).sqrt();
        for i in 0..n {
            let inv: f64 = (0..n).map(|j| b[i * n + j] * bty[j]).sum();
            ps[i] = (1.0 - cs) * ps[i] + ps_gain * inv;
        }
        let ps_norm = ps.iter().map(|x| x * x).sum::<f64>().sqrt();
        let decay = 1.0 - (1.0 - cs).powi(2 * (generation + 1));
        let hsig = ps_norm / decay.sqrt() / chi_n < 1.4 + 2.0 / (nf + 1.0);
        let pc_gain = if hsig {
            (cc * (2.0 - cc) * mueff).sqrt()
        } else {
            0.0
        };
        for (p, y) in pc.iter_mut().zip(&yw) {
            *p = (1.0 - cc) * *p + pc_gain * y;
        }
        let keep = 1.0 - c1 - cmu + if hsig { 0.0 } else { c1 * cc * (2.0 - cc) };
        for i in 0..n {
            for j in 0..n {
                let rank_mu: f64 = (0..mu)
                    .map(|k| w[k] * ys[order[k]][i] * ys[order[k]][j])
                    .sum();
                c[i * n + j] = keep * c[i * n + j] + c1 * pc[i] * pc[j] + cmu * rank_mu;
            }
        }
        sigma *= ((cs / damps) * (ps_norm / chi_n - 1.0)).exp();
        // Stop: the search distribution has shrunk, or the best of the last generations has
        // not moved.
        let d_max = d.iter().copied().fold(0.0, f64::max);
        history.push(costs[order[0]]);
        let window = 10 + (30.0 * nf / lambda as f64) as usize;
        let flat = history.len() > window && {
            let recent = &history[history.len() - window..];
            let (lo, hi) = recent
                .iter()
                .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), &v| {
                    (lo.min(v), hi.max(v))
                });
            hi - lo < 1e-9 * (1.0 + lo.abs())
        };
        if sigma * d_max < config.tol_x || flat || !sigma.is_finite() {
            return;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn jacobi_diagonalises_a_symmetric_matrix() {
        let a = [4.0, 1.0, 0.5, 1.0, 3.0, 0.2, 0.5, 0.2, 1.0];
        let (d, v) = symmetric_eigen(&a, 3);
        // A v_k = d_k v_k for each column.
        for k in 0..3 {
            for i in 0..3 {
                let av: f64 = (0..3).map(|j| a[i * 3 + j] * v[j * 3 + k]).sum();
                assert!((av - d[k] * v[i * 3 + k]).abs() < 1e-10, "{k} {i}");
            }
        }
        assert!((d.iter().sum::<f64>() - 8.0).abs() < 1e-10);
    }

    #[test]
    fn finds_the_minimum_of_a_rotated_ellipsoid_and_the_rosenbrock_valley() {
        let ellipsoid = |x: &[f64]| -> f64 {
            (0..x.len())
                .map(|i| {
                    let s: f64 = x[..=i].iter().map(|v| v - 0.3).sum();
                    10f64.powi(i as i32) * s * s
                })
                .sum()
        };
        let m = minimise(&ellipsoid, &[0.9; 6], &CmaesConfig::default(), &|| {});
        assert!(m.cost < 1e-8, "{m:?}");
        let rosenbrock = |x: &[f64]| -> f64 {
            x.windows(2)
                .map(|w| 100.0 * (w[1] - w[0] * w[0]).powi(2) + (1.0 - w[0]).powi(2))
                .sum()
        };
        let config = CmaesConfig {
            max_evaluations: 20_000,
            ..CmaesConfig::default()
        };
        let m = minimise(&rosenbrock, &[0.0; 5], &config, &|| {});
        assert!(m.cost < 1e-6, "{m:?}");
        // Deterministic: the same call, the same point.
        assert_eq!(m, minimise(&rosenbrock, &[0.0; 5], &config, &|| {}));
    }
}
