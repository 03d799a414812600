//! Bayesian online change-point detection (Adams & MacKay 2007, "Bayesian Online Changepoint
//! Detection", arXiv:0710.3742) of the force increments (`bocpd`).
//!
//! # The recursion
//!
//! [`Bocpd`] keeps the posterior of the run length `r_t` (the number of observations since the
//! last change point), Algorithm 1 of the paper: with the predictive `pi_r = p(x_t | r_{t-1} = r,
//! its run's data)` and the hazard `H`,
//!
//! `P(r_t = r + 1, x_{1:t}) = P(r_{t-1} = r, x_{1:t-1}) pi_r (1 - H)` (growth),
//! `P(r_t = 0, x_{1:t}) = sum_r P(r_{t-1} = r, x_{1:t-1}) pi_r H` (change point),
//!
//! normalised over `r`. `r_t = 0` says that the *next* observation opens a new run (its
//! posterior is `H` itself); `P(r_t = 1 | x_{1:t})` is the posterior that `x_t` opened one.
//! The observation model is a Gaussian of unknown mean and variance with its conjugate
//! Normal-Gamma prior `(mu0, kappa0, alpha0 = 1, beta0)`, whose predictive is a Student t with
//! `2 alpha` degrees of freedom, location `mu` and squared scale `beta (kappa + 1) / (alpha
//! kappa)` (Murphy 2007, "Conjugate Bayesian analysis of the Gaussian distribution", section
//! 3). Run lengths beyond `max_run` are dropped (the tail's mass renormalised away), as in the
//! paper's section 2.3. The hazard is constant in time: `H = 1 - exp(-dt / hazard_time_s)` for a
//! sample `dt` after the previous one, so it means the same at any rate.
//!
//! It is tested against a brute-force sum over every segmentation of a short series.
//!
//! # As an entry detector
//!
//! The series is the force increment `x_k = f_k - f_{k-1}`, in N, prior `mu0 = 0`, `kappa0 = 1`,
//! `beta0 = prior_sd_n^2`: loading gives positive increments, a rupture a large negative one
//! that no run so far explains. Once in contact (a force at or above `contact_force_n` seen
//! before this sample), the detector fires on the first sample with a negative increment and
//! `P(r_t = 1 | x_{1:t}) > fire_probability`. The cost is O(`max_run`) per sample, no allocation
//! after construction.

use super::{Contact, check_positive};
use crate::registry::{ConfigError, check_range};
use crate::{EntryDetector, EntryEvent, ForceSample, SENSOR_RESOLUTION_N, accepts};

/// `ln Gamma(3/2) - ln Gamma(1) = ln(sqrt(pi) / 2)`.
const LN_GAMMA_RATIO_ALPHA1: f64 = -0.120_782_237_635_245_2;

/// The Normal-Gamma prior's shape, fixed at 1 (a broad prior on the variance).
pub const ALPHA0: f64 = 1.0;

/// The run-length posterior of Adams & MacKay's recursion, Gaussian observations.
#[derive(Clone, Debug)]
pub struct Bocpd {
    mu0: f64,
    kappa0: f64,
    beta0: f64,
    max_run: usize,
    /// `P(r_t = r | x_{1:t})`, `r = 0..len`.
    probs: Vec<f64>,
    /// Per run length: the posterior mean, `kappa` and `beta` of its run's data.
    mu: Vec<f64>,
    kappa: Vec<f64>,
    beta: Vec<f64>,
    /// `ln Gamma(alpha_r + 1/2) - ln Gamma(alpha_r)`, `alpha_r = 1 + r / 2`.
    ln_gamma_ratio: Vec<f64>,
    scratch: Vec<f64>,
}

impl Bocpd {
    /// A fresh recursion (`P(r_0 = 0) = 1`) with the prior `(mu0, kappa0 > 0, alpha0 = 1,
    /// beta0 > 0)`, keeping run lengths up to `max_run >= 1`.
    #[must_use]
    pub fn new(mu0: f64, kappa0: f64, beta0: f64, max_run: usize) -> Self {
        let max_run = max_run.max(1);
        let mut ln_gamma_ratio = Vec::with_capacity(max_run + 2);
        let mut d = LN_GAMMA_RATIO_ALPHA1;
        for r in 0..=max_run + 1 {
            ln_gamma_ratio.push(d);
            // D(r + 1) = ln(alpha_r) - D(r): lnGamma(a + 1) = ln a + lnGamma(a).
            #[allow(clippy::cast_precision_loss)] // r <= max_run, small
            let alpha = ALPHA0 + r as f64 / 2.0;
            d = alpha.ln() - d;
        }
        let cap = max_run + 2;
        let mut b = Self {
            mu0,
            kappa0,
            beta0,
            max_run,
            probs: Vec::with_capacity(cap),
            mu: Vec::with_capacity(cap),
            kappa: Vec::with_capacity(cap),
            beta: Vec::with_capacity(cap),
            ln_gamma_ratio,
            scratch: Vec::with_capacity(cap),
        };
        b.reset();
        b
    }

    /// Back to `P(r_0 = 0) = 1`.
    pub fn reset(&mut self) {
        self.probs.clear();
        self.probs.push(1.0);
        self.mu.clear();
        self.mu.push(self.mu0);
        self.kappa.clear();
        self.kappa.push(self.kappa0);
        self.beta.clear();
        self.beta.push(self.beta0);
    }

    /// The run-length posterior `P(r_t = r | x_{1:t})`, index `r`.
    #[must_use]
    pub fn run_length_posterior(&self) -> &[f64] {
        &self.probs
    }

    /// Log predictive density of `x` under run length `r`'s statistics (a Student t).
    fn ln_predictive(&self, r: usize, x: f64) -> f64 {
        #[allow(clippy::cast_precision_loss)]
        let alpha = ALPHA0 + r as f64 / 2.0;
        let (mu, kappa, beta) = (self.mu[r], self.kappa[r], self.beta[r]);
        let nu = 2.0 * alpha;
        let scale2 = beta * (kappa + 1.0) / (alpha * kappa);
        let z2 = (x - mu) * (x - mu) / (nu * scale2);
        self.ln_gamma_ratio[r]
            - 0.5 * (nu * std::f64::consts::PI * scale2).ln()
            - (alpha + 0.5) * z2.ln_1p()
    }

    /// Observes `x` with hazard `hazard` in (0, 1); updates the posterior. A non-finite `x` or
    /// hazard is ignored.
    pub fn step(&mut self, x: f64, hazard: f64) {
        if !(x.is_finite() && hazard > 0.0 && hazard < 1.0) {
            return;
        }
        let n = self.probs.len();
        // Predictives in log space, scaled by their maximum so none underflows.
        self.scratch.clear();
        for r in 0..n {
            let lp = self.ln_predictive(r, x);
            self.scratch.push(lp);
        }
        let top = self
            .scratch
            .iter()
            .copied()
            .fold(f64::NEG_INFINITY, f64::max);
        let mut change = 0.0;
        // Grow in place, from the longest run down; the joint is probs[r] * pi_r.
        self.probs.push(0.0);
        self.mu.push(0.0);
        self.kappa.push(0.0);
        self.beta.push(0.0);
        for r in (0..n).rev() {
            let joint = self.probs[r] * (self.scratch[r] - top).exp();
            change += joint * hazard;
            self.probs[r + 1] = joint * (1.0 - hazard);
            let (mu, kappa, beta) = (self.mu[r], self.kappa[r], self.beta[r]);
            self.mu[r + 1] = (kappa * mu + x) / (kappa + 1.0);
            self.kappa[r + 1] = kappa + 1.0;
            self.beta[r + 1] = beta + kappa * (x - mu) * (x - mu) / (2.0 * (kappa + 1.0));
        }
        self.probs[0] = change;
        self.mu[0] = self.mu0;
        self.kappa[0] = self.kappa0;
        self.beta[0] = self.beta0;
        if self.probs.len() > self.max_run + 1 {
            self.probs.pop();
            self.mu.pop();
            self.kappa.pop();
            self.beta.pop();
        }
        let total: f64 = self.probs.iter().sum();
        if total > 0.0 && total.is_finite() {
            for p in &mut self.probs {
                *p /= total;
            }
        } else {
            self.reset();
        }
    }
}

/// Parameters of the BOCPD entry detector.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BocpdConfig {
    /// Force that counts as contact, in N (default: 0.05, as the paper's rule).
    pub contact_force_n: f64,
    /// Mean time between change points of the prior, in s (default: 1.0; chosen on the
    /// training traces).
    pub hazard_time_s: f64,
    /// Prior scale of an increment, in N: `beta0 = prior_sd_n^2` (default: 0.05; chosen on the
    /// training traces).
    pub prior_sd_n: f64,
    /// Posterior that a drop opened a new run above which the detector fires, in (0, 1)
    /// (default: 0.1; chosen on the training traces).
    pub fire_probability: f64,
    /// Longest run length kept, in samples, 1..=10000 (default: 256).
    pub max_run: usize,
}

impl Default for BocpdConfig {
    fn default() -> Self {
        Self {
            contact_force_n: 4.0 * SENSOR_RESOLUTION_N,
            hazard_time_s: 1.0,
            prior_sd_n: 0.05,
            fire_probability: 0.1,
            max_run: 256,
        }
    }
}

impl BocpdConfig {
    /// Checks every field.
    ///
    /// # Errors
    /// [`ConfigError::OutOfRange`] naming the first field out of range.
    pub fn validate(&self) -> Result<(), ConfigError> {
        check_positive("contact_force_n", self.contact_force_n)?;
        check_positive("hazard_time_s", self.hazard_time_s)?;
        check_positive("prior_sd_n", self.prior_sd_n)?;
        check_range(
            "fire_probability",
            self.fire_probability,
            self.fire_probability > 0.0 && self.fire_probability < 1.0,
            "in (0, 1)",
        )?;
        #[allow(clippy::cast_precision_loss)]
        check_range(
            "max_run",
            self.max_run as f64,
            (1..=10_000).contains(&self.max_run),
            "in 1..=10000",
        )
    }
}

/// The BOCPD entry detector.
#[derive(Clone, Debug)]
pub struct BocpdDetector {
    config: BocpdConfig,
    bocpd: Bocpd,
    contact: Contact,
    last: Option<(f64, f64)>,
    fired: bool,
}

impl BocpdDetector {
    /// The registry name.
    pub const NAME: &'static str = "bocpd";

    /// A detector with `config`.
    ///
    /// # Errors
    /// [`ConfigError`] when a field is out of range.
    pub fn new(config: BocpdConfig) -> Result<Self, ConfigError> {
        config.validate()?;
        Ok(Self {
            config,
            bocpd: Bocpd::new(
                0.0,
                1.0,
                config.prior_sd_n * config.prior_sd_n,
                config.max_run,
            ),
            contact: Contact::new(config.contact_force_n),
            last: None,
            fired: false,
        })
    }
}

impl EntryDetector for BocpdDetector {
    fn name(&self) -> &'static str {
        Self::NAME
    }

    fn update(&mut self, s: &ForceSample) -> Option<EntryEvent> {
        let last_t_s = self.last.map_or(f64::NEG_INFINITY, |l| l.0);
        if self.fired || !accepts(s, last_t_s) {
            return None;
        }
        let previous = self.last.replace((s.t_s, s.force_n));
        let in_contact = self.contact.was_in_contact(s.force_n);
        if let Some((t0, f0)) = previous {
            let x = s.force_n - f0;
            let hazard = -(-(s.t_s - t0) / self.config.hazard_time_s).exp_m1();
            self.bocpd.step(x, hazard.clamp(1e-12, 1.0 - 1e-12));
            let opened = self.bocpd.run_length_posterior().get(1).copied();
            if in_contact && x < 0.0 && opened.is_some_and(|p| p > self.config.fire_probability) {
                self.fired = true;
                return Some(self.contact.event(s.t_s, s.force_n));
            }
        }
        self.contact.track_peak(s.t_s, s.force_n);
        None
    }

    fn reset(&mut self) {
        self.bocpd.reset();
        self.contact = Contact::new(self.config.contact_force_n);
        self.last = None;
        self.fired = false;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `ln Gamma(1 + n / 2)`, exactly from factorials (`alpha0 = 1` makes every shape an
    /// integer or a half-integer).
    fn ln_gamma_alpha(n: usize) -> f64 {
        let ln_fact = |m: usize| (1..=m).map(|k| (k as f64).ln()).sum::<f64>();
        if n.is_multiple_of(2) {
            ln_fact(n / 2) // Gamma(m + 1) = m!
        } else {
            // 1 + n / 2 = m + 1/2 with m = (n + 1) / 2; Gamma(m + 1/2) = (2m)! sqrt(pi) / (4^m m!).
            let m = n.div_ceil(2);
            ln_fact(2 * m) + 0.5 * std::f64::consts::PI.ln() - (m as f64) * 4f64.ln() - ln_fact(m)
        }
    }

    /// Closed-form marginal likelihood of a segment under the Normal-Gamma prior.
    fn ln_marginal(xs: &[f64], mu0: f64, kappa0: f64, beta0: f64) -> f64 {
        let n = xs.len() as f64;
        let mean = xs.iter().sum::<f64>() / n;
        let ss: f64 = xs.iter().map(|x| (x - mean) * (x - mean)).sum();
        let kappa_n = kappa0 + n;
        let beta_n = beta0 + 0.5 * ss + kappa0 * n * (mean - mu0) * (mean - mu0) / (2.0 * kappa_n);
        let alpha_n = ALPHA0 + n / 2.0;
        ln_gamma_alpha(xs.len()) - ln_gamma_alpha(0) + ALPHA0 * beta0.ln() - alpha_n * beta_n.ln()
            + 0.5 * (kappa0 / kappa_n).ln()
            - 0.5 * n * (2.0 * std::f64::consts::PI).ln()
    }

    /// `P(r_t = r | x_{1:t})` by summing over every segmentation of `xs` (2^(t-1) of them).
    fn brute_force(xs: &[f64], hazard: f64, mu0: f64, kappa0: f64, beta0: f64) -> Vec<f64> {
        let t = xs.len();
        let mut by_last = vec![0.0; t + 1];
        for mask in 0u32..(1 << (t - 1)) {
            // Bit j set: a new segment starts at x_{j+2} (a change point after x_{j+1}).
            let mut ln_w = 0.0;
            let mut start = 0;
            for j in 0..t - 1 {
                if mask & (1 << j) != 0 {
                    ln_w += hazard.ln() + ln_marginal(&xs[start..=j], mu0, kappa0, beta0);
                    start = j + 1;
                } else {
                    ln_w += (1.0 - hazard).ln();
                }
            }
            ln_w += ln_marginal(&xs[start..], mu0, kappa0, beta0);
            by_last[t - start] += ln_w.exp();
        }
        let total: f64 = by_last.iter().sum();
        let mut post: Vec<f64> = by_last.iter().map(|w| (1.0 - hazard) * w / total).collect();
        post[0] = hazard;
        post
    }

    #[test]
    fn the_gamma_ratio_table_is_exact() {
        let b = Bocpd::new(0.0, 1.0, 1.0, 12);
        for r in 0..12 {
            // D(r) = lnGamma(alpha_r + 1/2) - lnGamma(alpha_r) = lnGamma at r + 1 minus at r.
            let want = ln_gamma_alpha(r + 1) - ln_gamma_alpha(r);
            assert!((b.ln_gamma_ratio[r] - want).abs() < 1e-12, "r = {r}");
        }
    }

    #[test]
    fn matches_the_brute_force_posterior_on_a_short_series() {
        // A level shift after the fourth value, an outlier at the end.
        let xs = [0.1, -0.2, 0.05, 0.15, 2.1, 1.9, 2.2, -1.5];
        for &(hazard, mu0, kappa0, beta0) in &[
            (0.1, 0.0, 1.0, 0.5),
            (0.3, 1.0, 0.5, 2.0),
            (0.02, -0.5, 3.0, 0.05),
        ] {
            let mut b = Bocpd::new(mu0, kappa0, beta0, 64);
            for t in 1..=xs.len() {
                b.step(xs[t - 1], hazard);
                let want = brute_force(&xs[..t], hazard, mu0, kappa0, beta0);
                let got = b.run_length_posterior();
                assert_eq!(got.len(), t + 1);
                for (r, (g, w)) in got.iter().zip(&want).enumerate() {
                    assert!((g - w).abs() < 1e-10, "t {t} r {r}: {g} vs {w}");
                }
            }
        }
    }

    #[test]
    fn truncation_keeps_a_distribution() {
        let mut b = Bocpd::new(0.0, 1.0, 1.0, 4);
        for k in 0..20 {
            b.step(f64::from(k % 3), 0.1);
            let p = b.run_length_posterior();
            assert!(p.len() <= 5);
            assert!((p.iter().sum::<f64>() - 1.0).abs() < 1e-12);
        }
    }

    #[test]
    fn fires_on_a_drop_after_contact() {
        let mut d = BocpdDetector::new(BocpdConfig::default()).unwrap_or_else(|e| panic!("{e}"));
        let mut fired = None;
        for k in 0..100 {
            let t = f64::from(k) * 0.05;
            let f = if t < 3.0 { 0.15 * t } else { 0.27 };
            if let Some(e) = d.update(&ForceSample::new(t, f)) {
                fired = Some(e);
                break;
            }
        }
        let e = fired.unwrap_or_else(|| panic!("no event"));
        assert!((e.t_s - 3.0).abs() < 1e-9, "{}", e.t_s);
    }
}
