//! The learned part of the segmentation: a small multilayer perceptron (one hidden layer of
//! `tanh` units (a rational approximation, [`fast_tanh`]), a logistic output) over the per-pixel [`features`](crate::features), trained
//! deterministically (a fixed seed, images in a fixed order, Adam on a class-balanced logistic
//! loss) and stored as JSON.

use serde::{Deserialize, Serialize};

use crate::VisionError;
use crate::features::{DIM, Features};

/// The model, with its feature scaling and the thresholds of the segmentation.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct VeinModel {
    /// Mean of each feature over the training pixels.
    pub feature_mean: Vec<f32>,
    /// Standard deviation of each feature over the training pixels.
    pub feature_std: Vec<f32>,
    /// Hidden units.
    pub hidden: usize,
    /// Weights into the hidden layer, `hidden` rows of `DIM`.
    pub w1: Vec<f32>,
    /// Biases of the hidden layer.
    pub b1: Vec<f32>,
    /// Weights into the output.
    pub w2: Vec<f32>,
    /// Bias of the output.
    pub b2: f32,
    /// Pixels whose strongest ridge (the largest scale-normalised eigenvalue `l1` over the
    /// scales) is below this are background without running the network: the 1st percentile
    /// of the training's vein pixels.
    pub ridge_gate: f32,
    /// The segmentation's thresholds on the vein probability, fitted on the training images.
    pub segmentation: crate::segment::SegmentParams,
    /// How it was trained.
    pub training: TrainConfig,
    /// Images it was trained on.
    pub trained_images: usize,
}

/// How a model is trained.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct TrainConfig {
    /// Hidden units (default: 12).
    pub hidden: usize,
    /// Passes over the training pixels (default: 4).
    pub epochs: usize,
    /// Pixels per gradient step (default: 256).
    pub batch: usize,
    /// Adam's step size (default: 0.003).
    pub learning_rate: f32,
    /// Background pixels drawn per vein pixel of each image (default: 4).
    pub negatives_per_positive: usize,
    /// Every `positive_stride`-th vein pixel is taken (default: 2).
    pub positive_stride: usize,
    /// Seed of the sampling, the initial weights and the order (default: 15).
    pub seed: u64,
}

impl Default for TrainConfig {
    fn default() -> Self {
        Self {
            hidden: 12,
            epochs: 4,
            batch: 256,
            learning_rate: 0.003,
            negatives_per_positive: 4,
            positive_stride: 2,
            seed: 15,
        }
    }
}

/// SplitMix64: a small, fixed pseudo-random sequence (training must be reproducible).
#[derive(Debug)]
pub struct SplitMix(pub u64);

impl SplitMix {
    pub fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    /// Uniform in [0, n).
    pub fn below(&mut self, n: usize) -> usize {
        (self.next_u64() % n as u64) as usize
    }

    /// Uniform in [-1, 1).
    fn symmetric(&mut self) -> f32 {
        (self.next_u64() >> 40) as f32 / (1u64 << 23) as f32 - 1.0
    }
}

/// The training pixels of one image: their features and labels.
#[derive(Clone, Debug, Default)]
pub struct Samples {
    /// `DIM` values per sample.
    pub x: Vec<f32>,
    /// 1 = vein.
    pub y: Vec<f32>,
}

impl Samples {
    /// Draws the training pixels of one image: every `positive_stride`-th vein pixel and
    /// `negatives_per_positive` background pixels per vein pixel, uniformly.
    pub fn draw(
        &mut self,
        features: &Features,
        truth: &crate::Mask,
        config: &TrainConfig,
        rng: &mut SplitMix,
    ) {
        let n = truth.px.len();
        let mut positives = 0;
        for (i, _) in truth
            .px
            .iter()
            .enumerate()
            .filter(|(_, v)| **v)
            .step_by(config.positive_stride.max(1))
        {
            self.x.extend_from_slice(features.of(i));
            self.y.push(1.0);
            positives += 1;
        }
        let mut negatives = 0;
        let mut tries = 0;
        while negatives < positives * config.negatives_per_positive && tries < 20 * n {
            tries += 1;
            let i = rng.below(n);
            if !truth.px[i] {
                self.x.extend_from_slice(features.of(i));
                self.y.push(0.0);
                negatives += 1;
            }
        }
    }

    fn len(&self) -> usize {
        self.y.len()
    }
}

impl VeinModel {
    /// Parses a model from its JSON.
    ///
    /// # Errors
    /// [`VisionError::Model`] if the JSON is not a model of this feature set.
    pub fn from_json(text: &str) -> Result<Self, VisionError> {
        let m: Self = serde_json::from_str(text).map_err(|e| VisionError::Model(e.to_string()))?;
        let ok = m.feature_mean.len() == DIM
            && m.feature_std.len() == DIM
            && m.w1.len() == m.hidden * DIM
            && m.b1.len() == m.hidden
            && m.w2.len() == m.hidden
            && m.feature_std.iter().all(|s| *s > 0.0)
            && m.ridge_gate.is_finite()
            && m.w1.iter().chain(&m.b1).chain(&m.w2).all(|v| v.is_finite());
        if !ok {
            return Err(VisionError::Model(format!(
                "the weights do not fit {DIM} features and {} hidden units",
                m.hidden
            )));
        }
        Ok(m)
    }

    /// The built-in model, trained by `vena target-train` on the 75 images of the dataset.
    pub fn builtin() -> Self {
        #[allow(clippy::expect_used)]
        Self::from_json(include_str!("../data/model.json")).expect("the built-in model is valid")
    }

    /// The probability that each pixel is vein.
    pub fn probability(&self, features: &Features) -> Vec<f32> {
        let n = features.width * features.height;
        let mut out = Vec::with_capacity(n);
        let mut x = [0.0f32; DIM];
        for i in 0..n {
            if ridge(features.of(i)) < self.ridge_gate {
                out.push(0.0);
                continue;
            }
            for ((xk, f), (m, s)) in x
                .iter_mut()
                .zip(features.of(i))
                .zip(self.feature_mean.iter().zip(&self.feature_std))
            {
                *xk = (f - m) / s;
            }
            out.push(sigmoid(self.logit(&x)));
        }
        out
    }

    fn logit(&self, x: &[f32; DIM]) -> f32 {
        let mut out = self.b2;
        for (j, row) in self.w1.chunks_exact(DIM).enumerate() {
            let a: f32 = row.iter().zip(x).map(|(w, v)| w * v).sum::<f32>() + self.b1[j];
            out += self.w2[j] * fast_tanh(a);
        }
        out
    }

    /// Trains a model on `samples` (segmentation thresholds left at their defaults: see
    /// [`crate::segment::fit_params`]).
    ///
    /// # Errors
    /// [`VisionError::Invalid`] with no vein or no background pixel to learn from.
    pub fn train(samples: &Samples, config: &TrainConfig) -> Result<Self, VisionError> {
        let n = samples.len();
        let positives = samples.y.iter().filter(|&&y| y > 0.5).count();
        if positives == 0 || positives == n {
            return Err(VisionError::Invalid(
                "training needs both vein and background pixels".into(),
            ));
        }
        let (mean, std) = scaling(samples);
        let xs: Vec<f32> = samples
            .x
            .chunks_exact(DIM)
            .flat_map(|f| {
                f.iter()
                    .zip(mean.iter().zip(&std))
                    .map(|(v, (m, s))| (v - m) / s)
            })
            .collect();
        // Class balance: both classes weigh the same in the loss.
        let w_pos = n as f32 / (2.0 * positives as f32);
        let w_neg = n as f32 / (2.0 * (n - positives) as f32);
        let h = config.hidden;
        let mut rng = SplitMix(config.seed);
        let scale = (1.0 / DIM as f32).sqrt();
        let mut params: Vec<f32> = (0..h * DIM).map(|_| rng.symmetric() * scale).collect();
        params.extend(std::iter::repeat_n(0.0, h));
        params.extend((0..h).map(|_| rng.symmetric() * (1.0 / h as f32).sqrt()));
        params.push(0.0);
        let mut adam = Adam::new(params.len(), config.learning_rate);
        let mut order: Vec<usize> = (0..n).collect();
        let mut grad = vec![0.0f32; params.len()];
        let mut hidden = vec![0.0f32; h];
        let mut hidden_in = vec![0.0f32; h];
        for _ in 0..config.epochs {
            for i in (1..n).rev() {
                order.swap(i, rng.below(i + 1));
            }
            for batch in order.chunks(config.batch.max(1)) {
                grad.iter_mut().for_each(|g| *g = 0.0);
                for &s in batch {
                    let x = &xs[s * DIM..(s + 1) * DIM];
                    let (w1, rest) = params.split_at(h * DIM);
                    let (b1, rest) = rest.split_at(h);
                    let (w2, b2) = rest.split_at(h);
                    let mut logit = b2[0];
                    for j in 0..h {
                        let a: f32 = w1[j * DIM..(j + 1) * DIM]
                            .iter()
                            .zip(x)
                            .map(|(w, v)| w * v)
                            .sum::<f32>()
                            + b1[j];
                        hidden_in[j] = a;
                        hidden[j] = fast_tanh(a);
                        logit += w2[j] * hidden[j];
                    }
                    let y = samples.y[s];
                    let weight = if y > 0.5 { w_pos } else { w_neg };
                    // d(loss)/d(logit) of the logistic loss.
                    let d = weight * (sigmoid(logit) - y) / batch.len() as f32;
                    let (g1, rest) = grad.split_at_mut(h * DIM);
                    let (gb1, rest) = rest.split_at_mut(h);
                    let (g2, gb2) = rest.split_at_mut(h);
                    gb2[0] += d;
                    for j in 0..h {
                        g2[j] += d * hidden[j];
                        let dh = d * w2[j] * fast_tanh_derivative(hidden_in[j]);
                        gb1[j] += dh;
                        for (g, v) in g1[j * DIM..(j + 1) * DIM].iter_mut().zip(x) {
                            *g += dh * v;
                        }
                    }
                }
                adam.step(&mut params, &grad);
            }
        }
        let (w1, rest) = params.split_at(h * DIM);
        let (b1, rest) = rest.split_at(h);
        let (w2, b2) = rest.split_at(h);
        let mut ridges: Vec<f32> = samples
            .x
            .chunks_exact(DIM)
            .zip(&samples.y)
            .filter(|(_, y)| **y > 0.5)
            .map(|(f, _)| ridge(f))
            .collect();
        ridges.sort_by(f32::total_cmp);
        Ok(Self {
            ridge_gate: ridges[ridges.len() / 100],
            feature_mean: mean,
            feature_std: std,
            hidden: h,
            w1: w1.to_vec(),
            b1: b1.to_vec(),
            w2: w2.to_vec(),
            b2: b2[0],
            segmentation: crate::segment::SegmentParams::default(),
            training: *config,
            trained_images: 0,
        })
    }
}

/// The strongest ridge of a pixel's features: its largest `l1` over the scales.
fn ridge(f: &[f32]) -> f32 {
    (0..crate::features::SCALES.len())
        .map(|k| f[3 + 3 * k])
        .fold(f32::NEG_INFINITY, f32::max)
}

/// tanh by a rational (Padé-type) approximation, within 2% of it and exactly odd, bounded
/// by 1: three times cheaper, and the same function in training and use.
pub fn fast_tanh(x: f32) -> f32 {
    let x = x.clamp(-3.0, 3.0);
    let x2 = x * x;
    x * (27.0 + x2) / (27.0 + 9.0 * x2)
}

/// The derivative of [`fast_tanh`] (0 where it is clamped).
fn fast_tanh_derivative(x: f32) -> f32 {
    if x.abs() >= 3.0 {
        return 0.0;
    }
    let x2 = x * x;
    let den = 27.0 + 9.0 * x2;
    ((27.0 + 3.0 * x2) * den - x * (27.0 + x2) * 18.0 * x) / (den * den)
}

fn sigmoid(x: f32) -> f32 {
    1.0 / (1.0 + (-x).exp())
}

fn scaling(samples: &Samples) -> (Vec<f32>, Vec<f32>) {
    let n = samples.len() as f64;
    let mut mean = [0.0f64; DIM];
    let mut sq = [0.0f64; DIM];
    for f in samples.x.chunks_exact(DIM) {
        for k in 0..DIM {
            mean[k] += f64::from(f[k]);
            sq[k] += f64::from(f[k]) * f64::from(f[k]);
        }
    }
    let mean: Vec<f64> = mean.iter().map(|m| m / n).collect();
    let std = sq
        .iter()
        .zip(&mean)
        .map(|(s, m)| ((s / n - m * m).max(0.0).sqrt().max(1e-6)) as f32)
        .collect();
    (mean.iter().map(|m| *m as f32).collect(), std)
}

/// Adam (Kingma & Ba 2015) with its usual moments (0.9, 0.999).
struct Adam {
    m: Vec<f32>,
    v: Vec<f32>,
    t: i32,
    lr: f32,
}

impl Adam {
    fn new(n: usize, lr: f32) -> Self {
        Self {
            m: vec![0.0; n],
            v: vec![0.0; n],
            t: 0,
            lr,
        }
    }

    fn step(&mut self, params: &mut [f32], grad: &[f32]) {
        const B1: f32 = 0.9;
        const B2: f32 = 0.999;
        self.t += 1;
        let c1 = 1.0 - B1.powi(self.t);
        let c2 = 1.0 - B2.powi(self.t);
        for ((p, g), (m, v)) in params
            .iter_mut()
            .zip(grad)
            .zip(self.m.iter_mut().zip(self.v.iter_mut()))
        {
            *m = B1 * *m + (1.0 - B1) * g;
            *v = B2 * *v + (1.0 - B2) * g * g;
            *p -= self.lr * (*m / c1) / ((*v / c2).sqrt() + 1e-8);
        }
    }
}
