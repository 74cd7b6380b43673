//! Gains of every controller, with the paper's values as defaults (docs/algorithm.md, 9 and 11).

use crate::error::{finite, non_negative, positive, CoreError};

/// What the RBF network reads (eq. 18's `X`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum NetworkInputs {
    /// The paper's 15 inputs `[xi_err, xi_err_d, xi_r, xi_r_d, xi_r_dd]`: absolute positions,
    /// so the network's help depends on where the origin is.
    #[default]
    Paper,
    /// The 12 origin-free inputs `[xi_err, xi_err_d, xi_r_d, xi_r_dd]`: the same flight
    /// anywhere gives the same control.
    Errors,
}

impl NetworkInputs {
    /// Every choice, in a stable order.
    pub const ALL: [NetworkInputs; 2] = [NetworkInputs::Paper, NetworkInputs::Errors];

    pub fn name(self) -> &'static str {
        match self {
            NetworkInputs::Paper => "paper",
            NetworkInputs::Errors => "errors",
        }
    }

    pub fn from_name(name: &str) -> Option<Self> {
        match name {
            "paper" => Some(NetworkInputs::Paper),
            "errors" => Some(NetworkInputs::Errors),
            _ => None,
        }
    }
}

/// All gains. Proposed controller: `lam` (Lambda, eq. 14), `kv` (K_v, eq. 20), `adapt` (A,
/// eq. 21), `sigma`, `centers` (eq. 18), `k_w, rho_w, a_w` (eqs. 27, 31 and the outer
/// sigmoid), `k_n, rho_n, a_n` (eqs. 29, 32 and the inner sigmoid). Command filter:
/// `filter_wn` (rad/s), `filter_zeta`. Thrust floor: `thrust_min_ratio * m g`. Baselines:
/// `bs_k1, bs_k2, bs_lambda` (backstepping) and `hinf_w1, hinf_w2, hinf_w3, hinf_wu`
/// (nonlinear H-infinity weights). Geometric SE(3) controller (`se3.rs`): position gains
/// `se3_kp_xy, se3_kp_z` (s^-2) and `se3_kd_xy, se3_kd_z` (s^-1), inertia-normalised attitude
/// gains `se3_kr` (s^-2) and `se3_kw` (s^-1); the defaults are RotorPy's `SE3Control`.
///
/// Real-vehicle features, each off at its default (the paper's law): `tilt_max` (rad; > 0 builds
/// the thrust and attitude command as a thrust vector limited to that cone, with the thrust
/// clamped to what the rotors give, instead of eq. 25), `adapt_sigma` (sigma-modification of
/// eq. 21), `adapt_emod` (e-modification), `w_max` (projection of the weights to
/// `||W||_F <= w_max`; 0: none), `network_inputs` (`Errors`: origin-free inputs), `accel_ff`
/// (reference acceleration feed-forward in eq. 20).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Gains {
    pub lam: f64,
    pub kv: f64,
    pub adapt: f64,
    pub sigma: f64,
    pub centers: [f64; 7],
    pub k_w: f64,
    pub rho_w: f64,
    pub a_w: f64,
    pub k_n: f64,
    pub rho_n: f64,
    pub a_n: f64,
    pub filter_wn: f64,
    pub filter_zeta: f64,
    pub thrust_min_ratio: f64,
    pub bs_k1: f64,
    pub bs_k2: f64,
    pub bs_lambda: f64,
    pub hinf_w1: f64,
    pub hinf_w2: f64,
    pub hinf_w3: f64,
    pub hinf_wu: f64,
    pub se3_kp_xy: f64,
    pub se3_kp_z: f64,
    pub se3_kd_xy: f64,
    pub se3_kd_z: f64,
    pub se3_kr: f64,
    pub se3_kw: f64,
    pub tilt_max: f64,
    pub adapt_sigma: f64,
    pub adapt_emod: f64,
    pub w_max: f64,
    pub network_inputs: NetworkInputs,
    /// Share (0 to 1) of the reference acceleration `xi_r_dd` fed forward into eq. (20)'s
    /// desired acceleration (0: the paper's law, which leaves it to the network).
    pub accel_ff: f64,
}

impl Default for Gains {
    fn default() -> Self {
        Self {
            lam: 3.0,
            kv: 15.0,
            adapt: 100.0,
            sigma: 5.0,
            centers: [-1.5, -1.0, -0.5, 0.0, 0.5, 1.0, 1.5],
            k_w: 100.0,
            rho_w: 5.0,
            a_w: 500.0,
            k_n: 20.0,
            rho_n: 25.0,
            a_n: 10.0,
            filter_wn: 100.0,
            filter_zeta: 1.0,
            thrust_min_ratio: 0.05,
            bs_k1: 4.0,
            bs_k2: 11.0,
            bs_lambda: 10.0,
            hinf_w1: 1.0,
            hinf_w2: 20.0,
            hinf_w3: 50.0,
            hinf_wu: 0.5,
            se3_kp_xy: 6.5,
            se3_kp_z: 15.0,
            se3_kd_xy: 4.0,
            se3_kd_z: 9.0,
            se3_kr: 544.0,
            se3_kw: 46.64,
            tilt_max: 0.0,
            adapt_sigma: 0.0,
            adapt_emod: 0.0,
            w_max: 0.0,
            network_inputs: NetworkInputs::Paper,
            accel_ff: 0.0,
        }
    }
}

impl Gains {
    /// Every gain must be finite and positive; the centers finite.
    pub fn validate(&self) -> Result<Self, CoreError> {
        let named = [
            ("gains.lam", self.lam),
            ("gains.kv", self.kv),
            ("gains.adapt", self.adapt),
            ("gains.sigma", self.sigma),
            ("gains.k_w", self.k_w),
            ("gains.rho_w", self.rho_w),
            ("gains.a_w", self.a_w),
            ("gains.k_n", self.k_n),
            ("gains.rho_n", self.rho_n),
            ("gains.a_n", self.a_n),
            ("gains.filter_wn", self.filter_wn),
            ("gains.filter_zeta", self.filter_zeta),
            ("gains.thrust_min_ratio", self.thrust_min_ratio),
            ("gains.bs_k1", self.bs_k1),
            ("gains.bs_k2", self.bs_k2),
            ("gains.bs_lambda", self.bs_lambda),
            ("gains.hinf_w1", self.hinf_w1),
            ("gains.hinf_w2", self.hinf_w2),
            ("gains.hinf_w3", self.hinf_w3),
            ("gains.hinf_wu", self.hinf_wu),
            ("gains.se3_kp_xy", self.se3_kp_xy),
            ("gains.se3_kp_z", self.se3_kp_z),
            ("gains.se3_kd_xy", self.se3_kd_xy),
            ("gains.se3_kd_z", self.se3_kd_z),
            ("gains.se3_kr", self.se3_kr),
            ("gains.se3_kw", self.se3_kw),
        ];
        for (field, v) in named {
            positive(field, v)?;
        }
        for c in self.centers {
            finite("gains.centers", c)?;
        }
        non_negative("gains.adapt_sigma", self.adapt_sigma)?;
        non_negative("gains.adapt_emod", self.adapt_emod)?;
        non_negative("gains.w_max", self.w_max)?;
        if !(0.0..=1.0).contains(&self.accel_ff) {
            return Err(CoreError::OutOfRange {
                field: "gains.accel_ff",
                value: self.accel_ff,
                allowed: "in [0, 1] (0: the paper's eq. 20)",
            });
        }
        if !(0.0..1.5).contains(&self.tilt_max) {
            return Err(CoreError::OutOfRange {
                field: "gains.tilt_max",
                value: self.tilt_max,
                allowed: "in [0, 1.5) rad (0: the paper's eq. 25)",
            });
        }
        Ok(*self)
    }

    /// Refuse gains whose discrete-time laws are unstable at `rate_hz` (docs/controllers.md,
    /// "Gains and the control rate"): the command filter advanced by semi-implicit Euler is
    /// stable for `2 zeta x < 2` and `x^2 + 4 zeta x < 4` with `x = filter_wn h` (Jury's test);
    /// a first-order loop `e' = -k e` advanced once per period needs `k h < 2`.
    pub fn check_rate(&self, rate_hz: f64, hierarchical: bool) -> Result<(), CoreError> {
        let h = 1.0 / rate_hz;
        let first_order: &[(&'static str, f64)] = if hierarchical {
            &[
                ("gains.k_w", self.k_w),
                ("gains.k_n", self.k_n),
                ("gains.kv", self.kv),
                ("gains.lam", self.lam),
                ("gains.bs_k1", self.bs_k1),
                ("gains.bs_k2", self.bs_k2),
            ]
        } else {
            &[
                ("gains.se3_kw", self.se3_kw),
                ("gains.se3_kd_z", self.se3_kd_z),
            ]
        };
        for &(field, k) in first_order {
            if k * h >= 2.0 {
                return Err(CoreError::TooFastForRate {
                    field,
                    what: "gain * h",
                    product: k * h,
                    limit: 2.0,
                    rate_hz,
                });
            }
        }
        if hierarchical {
            let (x, z) = (self.filter_wn * h, self.filter_zeta);
            // x^2 + 4 zeta x < 4 has the root x = 2 (sqrt(zeta^2 + 1) - zeta).
            let limit = (2.0 * (crate::math::sqrt(z * z + 1.0) - z)).min(1.0 / z);
            if x >= limit {
                return Err(CoreError::TooFastForRate {
                    field: "gains.filter_wn",
                    what: "filter_wn * h (the command filter, semi-implicit Euler)",
                    product: x,
                    limit,
                    rate_hz,
                });
            }
        } else if crate::math::sqrt(self.se3_kr) * h >= 2.0 {
            return Err(CoreError::TooFastForRate {
                field: "gains.se3_kr",
                what: "sqrt(se3_kr) * h",
                product: crate::math::sqrt(self.se3_kr) * h,
                limit: 2.0,
                rate_hz,
            });
        }
        Ok(())
    }
}
