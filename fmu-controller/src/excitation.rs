//! The first trial's designed excitation for identifying the patient: a multisine of
//! unit RMS, 12 sines log-spaced from 0.5 to 16 rad/s (the muscle's wn = 2.67 rad/s and
//! the arm's K_B2 / J = 10.4 rad/s inside the band, below the Nyquist frequency of
//! h = 0.05 s, 63 rad/s) with Schroeder's phases (a low crest factor), faded in and out
//! over the trial's first and last second by a raised cosine, so that the trial still
//! starts and ends at rest.

/// Sines in the multisine.
pub const SINES: usize = 12;
/// The default lowest frequency and the highest (rad/s).
pub const LOWEST: f64 = 0.5;
pub const HIGHEST: f64 = 16.0;
/// The fade at each end of the trial (s).
pub const FADE: f64 = 1.0;

/// The excitation of unit RMS (before the fades) at time `t` of a trial of `duration` s,
/// its sines log-spaced from `lowest` to [`HIGHEST`] rad/s.
pub fn multisine(t: f64, duration: f64, lowest: f64) -> f64 {
    if !(t >= 0.0 && t <= duration) {
        return 0.0;
    }
    let amplitude = (2.0 / SINES as f64).sqrt();
    let sum: f64 = (1..=SINES)
        .map(|i| {
            let frequency = lowest * (HIGHEST / lowest).powf((i - 1) as f64 / (SINES - 1) as f64);
            let phase = -std::f64::consts::PI * (i * (i - 1)) as f64 / SINES as f64;
            (frequency * t + phase).sin()
        })
        .sum();
    let fade = |s: f64| {
        if s >= FADE {
            1.0
        } else {
            0.5 - 0.5 * (std::f64::consts::PI * s / FADE).cos()
        }
    };
    amplitude * sum * fade(t) * fade(duration - t)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn unit_rms_zero_at_the_ends_and_bounded() {
        // the RMS over the faded-in middle of a long record is 1 (each sine contributes
        // amplitude^2 / 2 = 1 / 12)
        let duration = 2000.0;
        let n = 400_000;
        let squares: f64 = (0..n)
            .map(|k| multisine(FADE + k as f64 * 0.005, duration, LOWEST).powi(2))
            .sum();
        let rms = (squares / n as f64).sqrt();
        assert!((rms - 1.0).abs() < 0.02, "{rms}");
        assert_eq!(multisine(0.0, 10.0, LOWEST), 0.0);
        assert!(multisine(10.0, 10.0, LOWEST).abs() < 1e-15);
        assert_eq!(multisine(10.5, 10.0, LOWEST), 0.0);
        // Schroeder's phases keep the crest factor low: |x| <= sqrt(2 * 12) * amplitude
        let peak = (0..20_000)
            .map(|k| multisine(k as f64 * 0.0005, 10.0, LOWEST).abs())
            .fold(0.0, f64::max);
        assert!(peak < 3.5, "{peak}");
    }
}
