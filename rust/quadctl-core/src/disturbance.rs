//! External disturbances of the paper's examples: sustained steps on the six degrees of
//! freedom (Example 4.1) plus optional per-period Gaussian noise (Example 4.2).

use nalgebra::Vector3;

use crate::error::{finite, indexed_fields, non_negative, non_negative_in, CoreError};
use crate::noise::standard_normal;

/// The names of the six channels, in order: forces on x, y, z (N), torques on phi, theta, psi
/// (N m).
pub const CHANNELS: [&str; 6] = ["x", "y", "z", "phi", "theta", "psi"];

/// What an error about one channel's step or noise names.
const MAGNITUDE_FIELDS: [&str; 6] =
    indexed_fields!("disturbances.magnitude"; "x", "y", "z", "phi", "theta", "psi");
const ONSET_FIELDS: [&str; 6] =
    indexed_fields!("disturbances.onset"; "x", "y", "z", "phi", "theta", "psi");
const NOISE_SD_FIELDS: [&str; 6] =
    indexed_fields!("noise.sd"; "x", "y", "z", "phi", "theta", "psi");

/// Zero-mean Gaussian noise on the six channels: standard deviations (N, N m) and seed.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NoiseConfig {
    pub sd: [f64; 6],
    pub seed: u64,
}

impl NoiseConfig {
    /// Every standard deviation finite and `>= 0`.
    pub fn validate(&self) -> Result<Self, CoreError> {
        for (field, sd) in NOISE_SD_FIELDS.iter().zip(self.sd) {
            non_negative(field, sd)?;
        }
        Ok(*self)
    }
}

/// Six step channels `[D_xi_x, D_xi_y, D_xi_z, D_eta_1, D_eta_2, D_eta_3]` and optional noise.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Disturbances {
    pub magnitude: [f64; 6],
    pub onset: [f64; 6],
    pub noise: Option<NoiseConfig>,
}

impl Disturbances {
    /// The steps of Example 4.1: 5 N on x, y, z from 5, 15, 25 s; 5 N m on phi, theta, psi
    /// from 10, 20, 30 s.
    pub fn paper_steps() -> Self {
        Self {
            magnitude: [5.0; 6],
            onset: [5.0, 15.0, 25.0, 10.0, 20.0, 30.0],
            noise: None,
        }
    }

    /// Magnitudes finite, onsets finite and `>= 0`, the noise's standard deviations too.
    pub fn validate(&self) -> Result<Self, CoreError> {
        for c in 0..6 {
            finite(MAGNITUDE_FIELDS[c], self.magnitude[c])?;
            non_negative_in(ONSET_FIELDS[c], self.onset[c], "finite and >= 0 s")?;
        }
        if let Some(n) = &self.noise {
            n.validate()?;
        }
        Ok(*self)
    }

    /// These disturbances for a flight of `duration` s: the steps that would start after its
    /// end removed (their magnitude zeroed), which [`check_onsets`](Self::check_onsets)
    /// requires; such a flight flies as the longer one does up to `duration` (Example 4.1's
    /// steps for a shorter flight: `Disturbances::paper_steps().until(10.0)`).
    pub fn until(mut self, duration: f64) -> Self {
        for c in 0..6 {
            if self.onset[c] > duration {
                self.magnitude[c] = 0.0;
            }
        }
        self
    }

    /// Every step that acts (a nonzero magnitude) starts within a flight of `duration` s: a
    /// later onset never acts, which is a mistake in the flight's description.
    pub fn check_onsets(&self, duration: f64) -> Result<(), CoreError> {
        let steps = self.magnitude.iter().zip(self.onset).zip(ONSET_FIELDS);
        for ((magnitude, onset), field) in steps {
            if *magnitude != 0.0 && onset > duration {
                return Err(CoreError::AboveLimit {
                    field,
                    value: onset,
                    what: "the duration",
                    limit: duration,
                    unit: "s",
                });
            }
        }
        Ok(())
    }

    /// The noise (N, N m) of control period `k` on the six channels; zeros without noise.
    pub fn noise_at(&self, k: u64) -> [f64; 6] {
        let mut out = [0.0; 6];
        if let Some(n) = &self.noise {
            for (c, o) in out.iter_mut().enumerate() {
                *o = n.sd[c] * standard_normal(n.seed, k, c);
            }
        }
        out
    }

    /// Force `D_xi` and torque `D_eta` held over control period `k` starting at `t`, given the
    /// period's noise.
    pub fn at(&self, t: f64, noise: &[f64; 6]) -> (Vector3<f64>, Vector3<f64>) {
        let mut v = [0.0; 6];
        for c in 0..6 {
            let step = if t >= self.onset[c] {
                self.magnitude[c]
            } else {
                0.0
            };
            v[c] = step + noise[c];
        }
        (
            Vector3::new(v[0], v[1], v[2]),
            Vector3::new(v[3], v[4], v[5]),
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn steps_switch_on_at_their_onsets() {
        let d = Disturbances::paper_steps();
        let (f, m) = d.at(4.999, &[0.0; 6]);
        assert_eq!((f.norm(), m.norm()), (0.0, 0.0));
        let (f, m) = d.at(15.0, &[0.0; 6]);
        assert_eq!(f, Vector3::new(5.0, 5.0, 0.0));
        assert_eq!(m, Vector3::new(5.0, 0.0, 0.0));
        let (f, m) = d.at(40.0, &[0.0; 6]);
        assert_eq!((f, m), (Vector3::repeat(5.0), Vector3::repeat(5.0)));
    }

    #[test]
    fn each_channel_is_named_with_its_range() {
        let mut d = Disturbances::paper_steps();
        d.onset[3] = -1.0;
        let e = d.validate().unwrap_err();
        assert_eq!(e.field(), "disturbances.onset[phi]");
        assert_eq!(
            e.to_string(),
            "disturbances.onset[phi] must be finite and >= 0 s, got -1"
        );
        let mut d = Disturbances::paper_steps();
        d.magnitude[5] = f64::NAN;
        assert_eq!(
            d.validate().unwrap_err().field(),
            "disturbances.magnitude[psi]"
        );
        let mut sd = [1.0; 6];
        sd[1] = -0.1;
        let d = Disturbances {
            noise: Some(NoiseConfig { sd, seed: 0 }),
            ..Disturbances::default()
        };
        assert_eq!(d.validate().unwrap_err().field(), "noise.sd[y]");
    }

    #[test]
    fn an_acting_step_must_start_within_the_flight() {
        let d = Disturbances::paper_steps();
        assert!(d.check_onsets(40.0).is_ok());
        assert!(d.check_onsets(30.0).is_ok()); // an onset at the last sample still acts
        let e = d.check_onsets(29.0).unwrap_err();
        assert_eq!(e.field(), "disturbances.onset[psi]");
        assert_eq!(
            e.to_string(),
            "disturbances.onset[psi] must be at most the duration (29 s), got 30"
        );
        let cut = d.until(12.0);
        assert_eq!(cut.magnitude, [5.0, 0.0, 0.0, 5.0, 0.0, 0.0]);
        assert_eq!(cut.onset, d.onset);
        assert!(cut.check_onsets(12.0).is_ok());
        // A channel without a step may have any onset.
        let mut d = Disturbances::paper_steps();
        d.magnitude[5] = 0.0;
        assert!(d.check_onsets(29.0).is_ok());
    }

    #[test]
    fn noise_is_scaled_and_reproducible() {
        let d = Disturbances {
            noise: Some(NoiseConfig {
                sd: [1.0, 2.0, 0.0, 1.0, 1.0, 1.0],
                seed: 42,
            }),
            ..Disturbances::default()
        };
        let a = d.noise_at(17);
        assert_eq!(a, d.noise_at(17));
        assert_eq!(a[2], 0.0);
        assert_eq!(a[1], 2.0 * standard_normal(42, 17, 1));
    }
}
