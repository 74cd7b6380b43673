//! External disturbances of the paper's examples: sustained steps on the six degrees of
//! freedom (Example 4.1) plus optional per-period Gaussian noise (Example 4.2).

use nalgebra::Vector3;

use crate::error::{finite, non_negative, CoreError};
use crate::noise::standard_normal;

/// Zero-mean Gaussian noise on the six channels: standard deviations (N, N m) and seed.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NoiseConfig {
    pub sd: [f64; 6],
    pub seed: u64,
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

    pub fn validate(&self) -> Result<Self, CoreError> {
        for c in 0..6 {
            finite("disturbances.magnitude", self.magnitude[c])?;
            non_negative("disturbances.onset", self.onset[c])?;
            if let Some(n) = &self.noise {
                non_negative("noise.sd", n.sd[c])?;
            }
        }
        Ok(*self)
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
