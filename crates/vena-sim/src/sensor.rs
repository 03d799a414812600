//! The force sensor model (ATI Nano17 SI-50-0.5, paper section 3.1): a 6-axis wrench in the
//! sensor frame, sampled at a rate, quantised to the resolution, with Gaussian noise, a bias
//! with slow drift, the needle's own weight, and saturation at range.
//!
//! Sensor frame: z along the needle (u); x horizontal, across the needle; y = z x x. The axial
//! resistance is reported positive (`fz_n`); lateral forces are those the tissue puts on the
//! needle; torques are about the sensor origin, a lever arm `lever_arm` behind the tip.

use rand::Rng;
use rand_distr::{Distribution, StandardNormal};
use vena_hal::Wrench;

/// Standard gravity, in m/s^2.
const G: f64 = 9.806_65;

/// Sensor parameters.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SensorModel {
    /// Sample rate, in Hz (default: 20, as in the paper; the Nano17 streams up to 7000).
    pub rate_hz: f64,
    /// Force resolution (one count), in N (default: 1/80, the SI-50-0.5 calibration).
    pub resolution: f64,
    /// Torque resolution, in N m (default: 1/16000, SI-50-0.5).
    pub torque_resolution: f64,
    /// Standard deviation of the force noise per axis, in N (default: 0.003).
    pub noise_sd: f64,
    /// Standard deviation of the initial bias per force axis, in N (default: 0.05).
    pub bias_sd: f64,
    /// Bias drift: random-walk intensity per force axis, in N/sqrt(s) (default: 0.001).
    pub drift: f64,
    /// Saturation of Fx and Fy, in N (default: 50).
    pub range_lateral: f64,
    /// Saturation of Fz, in N (default: 70).
    pub range_axial: f64,
    /// Saturation of each torque, in N m (default: 0.5).
    pub range_torque: f64,
    /// Distance from the sensor origin to the needle tip, in m (default: 0.030).
    pub lever_arm: f64,
    /// Whether the needle's weight loads the sensor (default: true).
    pub weight: bool,
}

impl Default for SensorModel {
    fn default() -> Self {
        Self {
            rate_hz: 20.0,
            resolution: 1.0 / 80.0,
            torque_resolution: 1.0 / 16000.0,
            noise_sd: 0.003,
            bias_sd: 0.05,
            drift: 0.001,
            range_lateral: 50.0,
            range_axial: 70.0,
            range_torque: 0.5,
            lever_arm: 0.030,
            weight: true,
        }
    }
}

impl SensorModel {
    /// An ideal sensor at `rate_hz`: no noise, bias, drift, weight or quantisation.
    pub fn ideal(rate_hz: f64) -> Self {
        Self {
            rate_hz,
            resolution: 0.0,
            torque_resolution: 0.0,
            noise_sd: 0.0,
            bias_sd: 0.0,
            drift: 0.0,
            weight: false,
            ..Self::default()
        }
    }

    /// Checks the parameters.
    pub fn validate(&self) -> Result<(), vena_model::ModelError> {
        use vena_model::ModelError;
        if !(self.rate_hz >= 1.0 && self.rate_hz <= 7000.0) {
            return Err(ModelError::invalid("rate_hz", self.rate_hz, "1..7000 Hz"));
        }
        for (name, v) in [
            ("sensor.resolution_n", self.resolution),
            ("sensor.noise_sd_n", self.noise_sd),
            ("sensor.bias_sd_n", self.bias_sd),
            ("sensor.drift_n_per_sqrt_s", self.drift),
        ] {
            if !(v.is_finite() && (0.0..=10.0).contains(&v)) {
                return Err(ModelError::invalid(name, v, "0..10 N"));
            }
        }
        Ok(())
    }
}

/// A sensor in use: the model plus its random state (bias, drift) and its tare.
#[derive(Debug)]
pub struct Sensor {
    model: SensorModel,
    /// Weight of the needle and hub on the sensor, in N.
    weight_n: f64,
    bias: [f64; 3],
    tare: [f64; 6],
    last_t: f64,
}

impl Sensor {
    /// A sensor carrying a needle of `needle_mass` (kg), its initial bias drawn from `rng`.
    pub fn new(model: SensorModel, needle_mass: f64, rng: &mut impl Rng) -> Self {
        let mut bias = [0.0; 3];
        for b in &mut bias {
            *b = model.bias_sd * normal(rng);
        }
        Self {
            model,
            weight_n: if model.weight { needle_mass * G } else { 0.0 },
            bias,
            tare: [0.0; 6],
            last_t: 0.0,
        }
    }

    /// The model.
    pub fn model(&self) -> &SensorModel {
        &self.model
    }

    /// Zeroes the sensor on the mean of `samples` unloaded readings at time `t` (s) with the
    /// needle at `pitch` (rad), as the controller does before contact.
    pub fn tare(&mut self, t: f64, pitch: f64, samples: usize, rng: &mut impl Rng) {
        self.tare = [0.0; 6];
        let mut acc = [0.0; 6];
        let n = samples.max(1);
        for _ in 0..n {
            let w = self.read(t, 0.0, [0.0; 2], pitch, rng);
            for (a, v) in acc.iter_mut().zip(w.force.iter().chain(&w.torque)) {
                *a += v / n as f64;
            }
        }
        self.tare = acc;
    }

    /// Reads the sensor at time `t` (s) given the tissue's axial resistance and lateral forces
    /// on the tip (N), with the needle at `pitch` (rad). Tared, quantised values.
    pub fn read(
        &mut self,
        t: f64,
        axial: f64,
        lateral: [f64; 2],
        pitch: f64,
        rng: &mut impl Rng,
    ) -> Wrench {
        let m = self.model;
        let dt = (t - self.last_t).max(0.0);
        self.last_t = t;
        if m.drift > 0.0 && dt > 0.0 {
            let step = m.drift * dt.sqrt();
            for b in &mut self.bias {
                *b += step * normal(rng);
            }
        }
        // Gravity (tissue -z): along the needle it pulls forward, so less resistance; across
        // it, it acts in the sensor's y, at half the lever arm.
        let (sp, cp) = pitch.sin_cos();
        let wz = -self.weight_n * sp;
        let wy = -self.weight_n * cp;
        let l = m.lever_arm;
        let mut f = [
            lateral[0] + self.bias[0],
            lateral[1] + wy + self.bias[1],
            axial + wz + self.bias[2],
        ];
        let mut tq = [-l * lateral[1] - 0.5 * l * wy, l * lateral[0], 0.0];
        if m.noise_sd > 0.0 {
            for v in &mut f {
                *v += m.noise_sd * normal(rng);
            }
            for v in &mut tq {
                *v += m.noise_sd * l * normal(rng);
            }
        }
        let mut saturated = false;
        let ranges = [m.range_lateral, m.range_lateral, m.range_axial];
        for (v, r) in f.iter_mut().zip(ranges) {
            saturated |= v.abs() >= r;
            *v = v.clamp(-r, r);
        }
        for v in &mut tq {
            saturated |= v.abs() >= m.range_torque;
            *v = v.clamp(-m.range_torque, m.range_torque);
        }
        let mut out = Wrench {
            force: f,
            torque: tq,
            saturated,
        };
        for (i, v) in out.force.iter_mut().enumerate() {
            *v = quantise(*v, m.resolution) - self.tare[i];
        }
        for (i, v) in out.torque.iter_mut().enumerate() {
            *v = quantise(*v, m.torque_resolution) - self.tare[3 + i];
        }
        out
    }
}

fn quantise(v: f64, step: f64) -> f64 {
    if step > 0.0 {
        (v / step).round() * step
    } else {
        v
    }
}

fn normal(rng: &mut impl Rng) -> f64 {
    StandardNormal.sample(rng)
}
