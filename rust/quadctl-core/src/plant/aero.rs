//! Air: linear drag on the velocity relative to the air, and wind made of a constant part and
//! gusts (docs/algorithm.md section 7).
//!
//! The drag force is `F = -D (xi_d - v_wind)` with `D = diag(drag)` (N s/m) in the earth frame,
//! evaluated at every RK4 stage. The wind velocity is `v_wind = mean + g_k`, held over control
//! period `k`; the gust `g_k` is a first-order Gauss-Markov process per axis with standard
//! deviation `gust_sd` and correlation time `gust_time`, drawn from the counter-based generator:
//! `g_0 = sd n(seed, 0, c)`, `g_k = a g_(k-1) + sd sqrt(1 - a^2) n(seed, k, c)`,
//! `a = exp(-h / gust_time)`, channels `c = 0, 1, 2` of [`standard_normal`].

use nalgebra::Vector3;

use crate::error::{finite, non_negative_in, positive, CoreError};
use crate::math::{exp, sqrt};
use crate::noise::standard_normal;

/// Constant wind plus gusts (m/s); it acts on the vehicle through the drag.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Wind {
    pub mean: [f64; 3],
    pub gust_sd: [f64; 3],
    /// Correlation time of the gusts (s).
    pub gust_time: f64,
    pub seed: u64,
}

impl Wind {
    /// The mean finite, the gusts' standard deviations finite and `>= 0`, their correlation
    /// time finite and `> 0`.
    pub fn validate(&self) -> Result<Self, CoreError> {
        for c in 0..3 {
            finite("wind.mean", self.mean[c])?;
            non_negative_in("wind.gust_sd", self.gust_sd[c], "finite and >= 0 m/s")?;
        }
        positive("wind.gust_time", self.gust_time)?;
        Ok(*self)
    }

    /// The gust's first value, `g_0 = sd n(seed, 0, c)`.
    pub fn first_gust(&self) -> [f64; 3] {
        core::array::from_fn(|c| self.gust_sd[c] * standard_normal(self.seed, 0, c))
    }

    /// The gust of period `k >= 1` from that of period `k - 1`, for control period `h`.
    pub fn next_gust(&self, previous: &[f64; 3], k: u64, h: f64) -> [f64; 3] {
        let a = exp(-h / self.gust_time);
        let b = sqrt(1.0 - a * a);
        core::array::from_fn(|c| {
            a * previous[c] + self.gust_sd[c] * b * standard_normal(self.seed, k, c)
        })
    }

    /// The wind velocity for gust `gust`.
    pub fn velocity(&self, gust: &[f64; 3]) -> Vector3<f64> {
        Vector3::new(
            self.mean[0] + gust[0],
            self.mean[1] + gust[1],
            self.mean[2] + gust[2],
        )
    }
}

/// Linear drag coefficients and the wind: what the air does to the vehicle.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Air {
    /// `diag(D)` of the drag force `-D (xi_d - v_wind)` (N s/m), earth frame.
    pub drag: [f64; 3],
    pub wind: Option<Wind>,
}

impl Air {
    /// Drag coefficients finite and `>= 0`; wind needs drag to act through.
    pub fn validate(&self) -> Result<Self, CoreError> {
        for d in self.drag {
            non_negative_in("drag", d, "finite and >= 0 N s/m on every axis")?;
        }
        if let Some(w) = &self.wind {
            w.validate()?;
            if self.drag.iter().all(|d| *d == 0.0) {
                return Err(CoreError::Invalid {
                    field: "wind",
                    reason: "acts through drag: set a drag coefficient > 0 on some axis",
                });
            }
        }
        Ok(*self)
    }

    /// Whether any of it acts.
    pub fn is_still(&self) -> bool {
        self.drag.iter().all(|d| *d == 0.0)
    }

    /// The drag force at velocity `v` in wind `v_wind` (N).
    #[inline]
    pub fn drag_force(&self, v: &Vector3<f64>, v_wind: &Vector3<f64>) -> Vector3<f64> {
        crate::dynamics::Drag {
            coefficients: self.drag,
            wind: *v_wind,
        }
        .force(v)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn gusts_have_the_stated_spread_and_correlation() {
        let wind = Wind {
            mean: [2.0, 0.0, 0.0],
            gust_sd: [1.5, 0.5, 0.0],
            gust_time: 0.5,
            seed: 9,
        };
        let h = 0.01;
        let n = 400_000u64;
        let mut g = wind.first_gust();
        let (mut sum, mut sq, mut lag) = ([0.0; 3], [0.0; 3], 0.0);
        let lag_steps = 50; // h * 50 = 0.5 s = one correlation time
        let mut history = [0.0; 50];
        for k in 1..=n {
            g = wind.next_gust(&g, k, h);
            for c in 0..3 {
                sum[c] += g[c];
                sq[c] += g[c] * g[c];
            }
            let slot = (k % lag_steps) as usize;
            if k > lag_steps {
                lag += g[0] * history[slot];
            }
            history[slot] = g[0];
        }
        let sd0 = (sq[0] / n as f64).sqrt();
        let sd1 = (sq[1] / n as f64).sqrt();
        assert!((sd0 - 1.5).abs() < 0.05, "sd {sd0}");
        assert!((sd1 - 0.5).abs() < 0.02, "sd {sd1}");
        assert_eq!(sq[2], 0.0);
        assert!((sum[0] / n as f64).abs() < 0.05);
        // Autocorrelation at one correlation time is exp(-1).
        let rho = lag / (n - lag_steps) as f64 / (sd0 * sd0);
        assert!((rho - (-1.0f64).exp()).abs() < 0.03, "rho {rho}");
        assert_eq!(wind.velocity(&[0.5, 0.0, 0.0])[0], 2.5);
    }

    #[test]
    fn drag_opposes_the_airspeed_and_wind_needs_drag() {
        let air = Air {
            drag: [0.2, 0.2, 0.4],
            wind: None,
        };
        let f = air.drag_force(&Vector3::new(1.0, -2.0, 0.5), &Vector3::new(3.0, 0.0, 0.0));
        assert_eq!(f, Vector3::new(0.4, 0.4, -0.2));
        let calm_with_wind = Air {
            drag: [0.0; 3],
            wind: Some(Wind {
                mean: [1.0, 0.0, 0.0],
                gust_sd: [0.0; 3],
                gust_time: 1.0,
                seed: 0,
            }),
        };
        assert_eq!(calm_with_wind.validate().unwrap_err().field(), "wind");
        let bad = Air {
            drag: [-0.1, 0.0, 0.0],
            wind: None,
        };
        assert_eq!(bad.validate().unwrap_err().field(), "drag");
        assert_eq!(
            calm_with_wind.validate().unwrap_err().to_string(),
            "wind acts through drag: set a drag coefficient > 0 on some axis"
        );
    }

    #[test]
    fn gusts_are_checked_with_their_units() {
        let wind = Wind {
            mean: [1.0, 0.0, 0.0],
            gust_sd: [0.0, -0.5, 0.0],
            gust_time: 1.0,
            seed: 0,
        };
        assert_eq!(
            wind.validate().unwrap_err().to_string(),
            "wind.gust_sd must be finite and >= 0 m/s, got -0.5"
        );
        let slow = Wind {
            gust_sd: [0.0; 3],
            gust_time: 0.0,
            ..wind
        };
        assert_eq!(slow.validate().unwrap_err().field(), "wind.gust_time");
        let lost = Wind {
            mean: [f64::NAN, 0.0, 0.0],
            ..slow
        };
        assert_eq!(lost.validate().unwrap_err().field(), "wind.mean");
    }
}
