//! The virtual patient's own part: noisy sensors, a voluntary effort that repeats in
//! every trial, and a band-limited random torque new in every trial.
//!
//! All of it is off by default (every standard deviation and torque 0), and then the
//! plant draws no random number and adds nothing: its outputs are the noise-free ones to
//! the last bit.
//!
//! - Sensor noise: at each communication point the outputs are
//!   `position = truePosition + positionNoise n_p` and
//!   `velocity = trueVelocity + velocityNoise n_v`, with n_p, n_v independent standard
//!   Gaussian numbers, new at every point.
//! - The voluntary effort: `tau_e(s) = effortTorque sin^2(pi s / effortDuration)` for the
//!   time s since the trial began (since the last step with `reset` true, or since the
//!   start), 0 for s beyond `effortDuration`: smooth, 0 at both ends, largest
//!   (effortTorque) halfway. Positive pushes the arm forward along the task line (the
//!   way the stimulated muscle pulls); negative resists.
//! - The disturbance: a first-order Gauss-Markov (Ornstein-Uhlenbeck) torque d with the
//!   stationary standard deviation `disturbanceTorque` and the corner frequency
//!   `disturbanceBandwidth` f_c: d' = -2 pi f_c d + noise; sampled exactly at the
//!   communication points, d_{k+1} = phi d_k + disturbanceTorque sqrt(1 - phi^2) n_d,
//!   phi = exp(-2 pi f_c h), d_0 drawn from the stationary distribution.
//!
//! Both torques are held over each step (as the stimulation is) and enter the arm's
//! equation beside the muscle's: J p'' + K_B2 p' = T_beta + tau_e + d.
//!
//! The numbers come from ChaCha8 seeded with `noiseSeed` (portable: the same stream on
//! every platform) and Gaussian numbers by Box-Muller through `libm`'s logarithm and
//! cosine (Rust code, not the platform's C library), so that a seed gives the same
//! series on every platform. The generator is part of the plant's state: an FMU state
//! saved and restored repeats the same numbers.

use rand_chacha::ChaCha8Rng;
use rand_chacha::rand_core::{Rng, SeedableRng};
use serde::{Deserialize, Serialize};

/// The virtual patient's parameters.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct PatientParameters {
    /// standard deviation of the position sensor's noise (m)
    pub position_noise: f64,
    /// standard deviation of the velocity estimate's noise (m/s)
    pub velocity_noise: f64,
    /// the random generator's seed
    pub noise_seed: i32,
    /// peak of the voluntary effort (N.m), positive forward along the task line
    pub effort_torque: f64,
    /// the time over which the effort rises and falls in each trial (s)
    pub effort_duration: f64,
    /// stationary standard deviation of the random torque (N.m)
    pub disturbance_torque: f64,
    /// corner frequency of the random torque (Hz)
    pub disturbance_bandwidth: f64,
}

impl Default for PatientParameters {
    fn default() -> Self {
        PatientParameters {
            position_noise: 0.0,
            velocity_noise: 0.0,
            noise_seed: 1,
            effort_torque: 0.0,
            effort_duration: 10.0,
            disturbance_torque: 0.0,
            disturbance_bandwidth: 1.0,
        }
    }
}

impl PatientParameters {
    pub fn validate(&self) -> Result<(), String> {
        let non_negative = [
            ("positionNoise", self.position_noise),
            ("velocityNoise", self.velocity_noise),
            ("disturbanceTorque", self.disturbance_torque),
        ];
        for (name, value) in non_negative {
            if !(value.is_finite() && value >= 0.0) {
                return Err(format!(
                    "parameter {name} = {value}: a standard deviation must be finite and >= 0"
                ));
            }
        }
        if !self.effort_torque.is_finite() {
            return Err(format!(
                "parameter effortTorque = {}: must be finite",
                self.effort_torque
            ));
        }
        if !(self.effort_duration.is_finite() && self.effort_duration > 0.0) {
            return Err(format!(
                "parameter effortDuration = {} s: must be finite and > 0",
                self.effort_duration
            ));
        }
        if !(self.disturbance_bandwidth.is_finite() && self.disturbance_bandwidth > 0.0) {
            return Err(format!(
                "parameter disturbanceBandwidth = {} Hz: must be finite and > 0",
                self.disturbance_bandwidth
            ));
        }
        Ok(())
    }

    /// Whether the sensors are noisy.
    pub fn noisy_sensors(&self) -> bool {
        self.position_noise > 0.0 || self.velocity_noise > 0.0
    }

    /// Whether the patient adds a torque of their own.
    pub fn torque_on(&self) -> bool {
        self.effort_torque != 0.0 || self.disturbance_torque > 0.0
    }

    /// The voluntary effort at time `s` of the trial (N.m).
    pub fn effort(&self, s: f64) -> f64 {
        if self.effort_torque == 0.0 || !(0.0..=self.effort_duration).contains(&s) {
            return 0.0;
        }
        let sine = libm::sin(std::f64::consts::PI * s / self.effort_duration);
        self.effort_torque * sine * sine
    }
}

/// The virtual patient's state: the generator, the random torque, the time into the
/// trial and the measured outputs.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct PatientState {
    generator: ChaCha8Rng,
    /// the random torque d held over the next step (N.m)
    pub disturbance: f64,
    /// time since the trial began (s)
    pub trial_time: f64,
    /// the measured [position, velocity], what the outputs `position` and `velocity` give
    pub measured: [f64; 2],
}

impl Default for PatientState {
    fn default() -> Self {
        PatientState::new(1)
    }
}

impl PatientState {
    pub fn new(seed: i32) -> Self {
        PatientState {
            // the seed's bits, sign included, as an unsigned number
            generator: ChaCha8Rng::seed_from_u64(u64::from(seed as u32)),
            disturbance: 0.0,
            trial_time: 0.0,
            measured: [0.0; 2],
        }
    }

    /// A standard Gaussian number (Box-Muller, the cosine branch).
    pub fn gaussian(&mut self) -> f64 {
        // u1 in (0, 1], so that its logarithm is finite; u2 in [0, 1)
        let u1 = ((self.generator.next_u64() >> 11) + 1) as f64 * (1.0 / (1u64 << 53) as f64);
        let u2 = (self.generator.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64);
        libm::sqrt(-2.0 * libm::log(u1)) * libm::cos(std::f64::consts::TAU * u2)
    }

    /// The start of the run: the generator from the seed, the random torque from its
    /// stationary distribution, the trial's clock at 0, and the first measurement.
    pub fn start(parameters: &PatientParameters, truth: [f64; 2]) -> Self {
        let mut state = PatientState::new(parameters.noise_seed);
        if parameters.disturbance_torque > 0.0 {
            state.disturbance = parameters.disturbance_torque * state.gaussian();
        }
        state.measure(parameters, truth);
        state
    }

    /// The patient's torque held over the coming step (N.m).
    pub fn torque(&self, parameters: &PatientParameters) -> f64 {
        parameters.effort(self.trial_time) + self.disturbance
    }

    /// After a step of `step` seconds (`reset`: a reset step, after which a new trial
    /// begins): the trial's clock, the random torque for the next step, and the
    /// measurement of the new state.
    pub fn after_step(
        &mut self,
        parameters: &PatientParameters,
        step: f64,
        reset: bool,
        truth: [f64; 2],
    ) {
        self.trial_time = if reset { 0.0 } else { self.trial_time + step };
        if parameters.disturbance_torque > 0.0 {
            let phi = libm::exp(-std::f64::consts::TAU * parameters.disturbance_bandwidth * step);
            let spread = parameters.disturbance_torque * libm::sqrt(1.0 - phi * phi);
            self.disturbance = phi * self.disturbance + spread * self.gaussian();
        }
        self.measure(parameters, truth);
    }

    fn measure(&mut self, parameters: &PatientParameters, truth: [f64; 2]) {
        self.measured = truth;
        if parameters.position_noise > 0.0 {
            self.measured[0] += parameters.position_noise * self.gaussian();
        }
        if parameters.velocity_noise > 0.0 {
            self.measured[1] += parameters.velocity_noise * self.gaussian();
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn gaussian_numbers_have_unit_variance_and_no_correlation() {
        let mut state = PatientState::new(42);
        let n = 200_000;
        let xs: Vec<f64> = (0..n).map(|_| state.gaussian()).collect();
        let mean = xs.iter().sum::<f64>() / n as f64;
        let variance = xs.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / n as f64;
        let lag1 = xs
            .windows(2)
            .map(|w| (w[0] - mean) * (w[1] - mean))
            .sum::<f64>()
            / (n as f64 * variance);
        // standard errors: mean 1/sqrt(n) = 0.0022, variance sqrt(2/n) = 0.0032
        assert!(mean.abs() < 0.01, "mean {mean}");
        assert!((variance - 1.0).abs() < 0.015, "variance {variance}");
        assert!(lag1.abs() < 0.01, "lag-1 correlation {lag1}");
        // the share beyond 1.96 is 5 % (binomial standard error 0.05 %)
        let beyond = xs.iter().filter(|x| x.abs() > 1.959964).count() as f64 / n as f64;
        assert!((beyond - 0.05).abs() < 0.002, "{beyond}");
    }

    #[test]
    fn the_disturbance_has_its_variance_and_correlation_time() {
        let parameters = PatientParameters {
            disturbance_torque: 0.005,
            disturbance_bandwidth: 1.0,
            ..Default::default()
        };
        let mut state = PatientState::start(&parameters, [0.0; 2]);
        let h = 0.05;
        let mut ds = Vec::new();
        for _ in 0..400_000 {
            ds.push(state.disturbance);
            state.after_step(&parameters, h, false, [0.0; 2]);
        }
        let n = ds.len() as f64;
        let variance = ds.iter().map(|d| d * d).sum::<f64>() / n;
        assert!(
            (variance.sqrt() / 0.005 - 1.0).abs() < 0.03,
            "sd {}",
            variance.sqrt()
        );
        // the autocorrelation at lag k is phi^k = exp(-2 pi f_c k h)
        for k in [1usize, 4, 10] {
            let c =
                ds.windows(k + 1).map(|w| w[0] * w[k]).sum::<f64>() / ((n - k as f64) * variance);
            let exact = (-std::f64::consts::TAU * 1.0 * k as f64 * h).exp();
            assert!((c - exact).abs() < 0.03, "lag {k}: {c} vs {exact}");
        }
    }

    #[test]
    fn the_effort_is_a_smooth_bump_over_the_trial() {
        let parameters = PatientParameters {
            effort_torque: -0.05,
            effort_duration: 10.0,
            ..Default::default()
        };
        assert_eq!(parameters.effort(0.0), 0.0);
        assert!((parameters.effort(5.0) + 0.05).abs() < 1e-15);
        assert!(parameters.effort(10.0).abs() < 1e-17);
        assert_eq!(parameters.effort(10.5), 0.0);
        assert!((parameters.effort(2.5) + 0.025).abs() < 1e-15);
    }

    #[test]
    fn off_by_default_draws_nothing() {
        let parameters = PatientParameters::default();
        assert!(!parameters.noisy_sensors() && !parameters.torque_on());
        let mut state = PatientState::start(&parameters, [0.1, 0.2]);
        let untouched = PatientState::new(parameters.noise_seed);
        assert_eq!(state.measured, [0.1, 0.2]);
        state.after_step(&parameters, 0.05, false, [0.3, 0.4]);
        assert_eq!(state.measured, [0.3, 0.4]);
        assert_eq!(state.torque(&parameters), 0.0);
        // the generator has not moved
        let mut a = state.clone();
        let mut b = untouched;
        assert_eq!(a.gaussian(), b.gaussian());
    }

    #[test]
    fn bad_parameters_are_named() {
        let bad = PatientParameters {
            position_noise: -1.0,
            ..Default::default()
        };
        assert!(bad.validate().unwrap_err().contains("positionNoise"));
        let bad = PatientParameters {
            disturbance_bandwidth: 0.0,
            ..Default::default()
        };
        assert!(bad.validate().unwrap_err().contains("disturbanceBandwidth"));
        let bad = PatientParameters {
            effort_torque: f64::NAN,
            ..Default::default()
        };
        assert!(bad.validate().unwrap_err().contains("effortTorque"));
    }
}
