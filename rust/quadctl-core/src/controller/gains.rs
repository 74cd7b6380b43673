//! Gains of every controller, with the paper's values as defaults (docs/algorithm.md, 9 and 11).

use super::gain_table::{gain_table, GainRange};
use super::network_size::Centers;
use crate::error::CoreError;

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

    /// The names of [`ALL`](Self::ALL), in its order.
    pub const NAMES: [&'static str; 2] = {
        let mut names = [""; 2];
        let mut i = 0;
        while i < names.len() {
            names[i] = Self::ALL[i].name();
            i += 1;
        }
        names
    };

    pub const fn name(self) -> &'static str {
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

gain_table! {
    /// All gains, with the paper's values as defaults. Proposed controller: `lam, kv, adapt,
    /// sigma, centers` (the RBFNN position law, eqs. 14-21), `k_w, rho_w, a_w` and `k_n, rho_n,
    /// a_n` (the double-loop IntSMC, eqs. 27-32), the command filter `filter_wn, filter_zeta`
    /// and the thrust floor `thrust_min_ratio`. Baselines: `bs_k1, bs_k2, bs_lambda`
    /// (backstepping) and `hinf_w1, hinf_w2, hinf_w3, hinf_wu` (nonlinear H-infinity); the
    /// geometric SE(3) controller (`se3.rs`, defaults of RotorPy's `SE3Control`): `se3_kp_xy,
    /// se3_kp_z, se3_kd_xy, se3_kd_z, se3_kr, se3_kw`. Real-vehicle features, each off at its
    /// default (the paper's law): `tilt_max, adapt_sigma, adapt_emod, w_max, network_inputs,
    /// accel_ff`.
    ///
    /// Written once, as the rows below: each field's unit, default, range and meaning are its
    /// row of [`GAIN_FIELDS`], which `validate` checks and the bindings read and write through
    /// [`Gains::get`] and its siblings.
    rows {
        lam: f64 = 3.0, "1/s", GainRange::Positive,
            "Lambda = lam I of the sliding variable gamma = e_d + Lambda e (eq. 14).";
        kv: f64 = 15.0, "1/s", GainRange::Positive,
            "K_v, the gain of gamma in the desired acceleration (eq. 20).";
        adapt: f64 = 100.0, "1/s^2", GainRange::Positive,
            "A = adapt I, the adaptation rate of the network's weights (eq. 21).";
        sigma: f64 = 5.0, "as X", GainRange::Positive,
            "Width of the Gaussian basis functions (eq. 18).";
        centers: Centers = Centers::PAPER, "as X", GainRange::Finite,
            "Centers c_j of the J = 7, 15, 31 or 63 basis functions, each repeated over every input (eq. 18).";
        k_w: f64 = 100.0, "1/s", GainRange::Positive,
            "Outer-loop gain: sliding variable e + k_w int e (eq. 27) and v (eq. 31).";
        rho_w: f64 = 5.0, "rad/s", GainRange::Positive,
            "Outer-loop switching gain, times the sigmoid (eq. 31).";
        a_w: f64 = 500.0, "rad", GainRange::Positive,
            "Width of the outer loop's sigmoid, the smoothed sign of eq. (31).";
        k_n: f64 = 20.0, "1/s", GainRange::Positive,
            "Inner-loop gain: sliding variable e_v + k_n int e_v (eq. 29) and the torque (eq. 32).";
        rho_n: f64 = 25.0, "N m", GainRange::Positive,
            "Inner-loop switching gain, times the sigmoid (eq. 32).";
        a_n: f64 = 10.0, "rad/s", GainRange::Positive,
            "Width of the inner loop's sigmoid, the smoothed sign of eq. (32).";
        filter_wn: f64 = 100.0, "rad/s", GainRange::Positive,
            "Natural frequency of the command filter that gives phi_r, theta_r two derivatives.";
        filter_zeta: f64 = 1.0, "-", GainRange::Positive,
            "Damping ratio of the command filter.";
        thrust_min_ratio: f64 = 0.05, "-", GainRange::Positive,
            "Floor of the commanded thrust, as a share of m g.";
        bs_k1: f64 = 4.0, "1/s", GainRange::Positive,
            "Backstepping gain of the position error e1 (bs-nlhinf, intbs-nlhinf).";
        bs_k2: f64 = 11.0, "1/s", GainRange::Positive,
            "Backstepping gain of the velocity error e2 (bs-nlhinf, intbs-nlhinf).";
        bs_lambda: f64 = 10.0, "1/s^2", GainRange::Positive,
            "Gain of the integral of e1 in integral backstepping (intbs-nlhinf).";
        hinf_w1: f64 = 1.0, "-", GainRange::Positive,
            "H-infinity weight w1: k = sqrt(w2^2 + 2 w1 w3) / w1, K_P and K_I scale with w3 / w1.";
        hinf_w2: f64 = 20.0, "-", GainRange::Positive,
            "H-infinity weight w2 of the attitude error rate.";
        hinf_w3: f64 = 50.0, "-", GainRange::Positive,
            "H-infinity weight w3 of the attitude error's integral (intbs-nlhinf; bs-nlhinf uses 0).";
        hinf_wu: f64 = 0.5, "-", GainRange::Positive,
            "H-infinity weight wu of the torque: X = M^-1 (C + wu^-2 I).";
        se3_kp_xy: f64 = 6.5, "1/s^2", GainRange::Positive,
            "SE(3) position stiffness along x and y.";
        se3_kp_z: f64 = 15.0, "1/s^2", GainRange::Positive,
            "SE(3) position stiffness along z.";
        se3_kd_xy: f64 = 4.0, "1/s", GainRange::Positive,
            "SE(3) velocity damping along x and y.";
        se3_kd_z: f64 = 9.0, "1/s", GainRange::Positive,
            "SE(3) velocity damping along z.";
        se3_kr: f64 = 544.0, "1/s^2", GainRange::Positive,
            "SE(3) attitude stiffness kR per unit inertia.";
        se3_kw: f64 = 46.64, "1/s", GainRange::Positive,
            "SE(3) body-rate damping kw per unit inertia.";
        tilt_max: f64 = 0.0, "rad",
            GainRange::Within {
                lo: 0.0,
                hi: 1.5,
                hi_open: true,
                allowed: "in [0, 1.5) rad (0: the paper's eq. 25)",
            },
            "Tilt cone of the thrust-vector command used instead of eq. (25); 0: eq. (25).";
        adapt_sigma: f64 = 0.0, "s", GainRange::NonNegative,
            "sigma-modification of eq. (21): the leak adapt_sigma W in A (p gamma^T - leak); 0: off.";
        adapt_emod: f64 = 0.0, "s^2/m", GainRange::NonNegative,
            "e-modification of eq. (21): the leak adapt_emod norm(gamma) W; 0: off.";
        w_max: f64 = 0.0, "m/s^2", GainRange::NonNegative,
            "Bound on the Frobenius norm of the weights W, kept by projection; 0: none.";
        network_inputs: NetworkInputs = NetworkInputs::Paper, "-",
            GainRange::OneOf(&NetworkInputs::NAMES),
            "What the network reads: paper, eq. (18)'s 15 inputs; errors, the 12 origin-free ones.";
        accel_ff: f64 = 0.0, "-",
            GainRange::Within {
                lo: 0.0,
                hi: 1.0,
                hi_open: false,
                allowed: "in [0, 1] (0: the paper's eq. 20)",
            },
            "Share of the reference acceleration fed forward into eq. (20); 0: the paper's law.";
    }
}

impl Gains {
    /// The number gain `name` (`"kv"`), or `None` if there is no number gain of that name.
    pub fn get(&self, name: &str) -> Option<f64> {
        self.slot(name)?.number()
    }

    /// Set the number gain `name` to `value` (unchecked: [`validate`](Self::validate) checks
    /// it); `false`, and no change, if there is no number gain of that name.
    #[must_use]
    pub fn set(&mut self, name: &str, value: f64) -> bool {
        match self.slot_mut(name).and_then(|s| s.number_mut()) {
            Some(v) => {
                *v = value;
                true
            }
            None => false,
        }
    }

    /// The values of the vector gain `name` (`"centers"`), or `None`.
    pub fn numbers(&self, name: &str) -> Option<&[f64]> {
        self.slot(name)?.numbers()
    }

    /// The values of the vector gain `name`, to be written, or `None`.
    pub fn numbers_mut(&mut self, name: &str) -> Option<&mut [f64]> {
        self.slot_mut(name)?.numbers_mut()
    }

    /// Set the vector gain `name` to `values`, their count included where it may vary (the
    /// centers: the network's size); `Ok(false)`, and no change, if there is no vector gain of
    /// that name, the error naming the field if the count is not allowed.
    pub fn set_numbers(&mut self, name: &str, values: &[f64]) -> Result<bool, CoreError> {
        match self.slot_mut(name) {
            Some(s) => s.set_numbers(values),
            None => Ok(false),
        }
    }

    /// The name the choice gain `name` (`"network_inputs"`) holds, or `None`.
    pub fn choice(&self, name: &str) -> Option<&'static str> {
        self.slot(name)?.name()
    }

    /// Set the choice gain `name` to `value`; `false`, and no change, if there is no such
    /// choice gain or `value` is not one of its names.
    #[must_use]
    pub fn set_choice(&mut self, name: &str, value: &str) -> bool {
        self.slot_mut(name).is_some_and(|s| s.set_name(value))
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
                    rate_name: "rate_hz",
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
                    rate_name: "rate_hz",
                    rate_hz,
                });
            }
        } else if crate::math::sqrt(self.se3_kr) * h >= 2.0 {
            return Err(CoreError::TooFastForRate {
                field: "gains.se3_kr",
                what: "sqrt(se3_kr) * h",
                product: crate::math::sqrt(self.se3_kr) * h,
                limit: 2.0,
                rate_name: "rate_hz",
                rate_hz,
            });
        }
        Ok(())
    }

    /// The position law's first-order gains (`kv`, `lam`, `bs_k1`, `bs_k2` of a hierarchical
    /// controller, SE3's `se3_kd_z`) against the rate `outer_rate_hz` at which the position law
    /// runs when it runs slower than the control rate: `k h_outer < 2`, as [`check_rate`]
    /// (Self::check_rate) asks at the control rate.
    pub fn check_outer_rate(
        &self,
        outer_rate_hz: f64,
        hierarchical: bool,
    ) -> Result<(), CoreError> {
        let h = 1.0 / outer_rate_hz;
        let position: &[(&'static str, f64)] = if hierarchical {
            &[
                ("gains.kv", self.kv),
                ("gains.lam", self.lam),
                ("gains.bs_k1", self.bs_k1),
                ("gains.bs_k2", self.bs_k2),
            ]
        } else {
            &[("gains.se3_kd_z", self.se3_kd_z)]
        };
        for &(field, k) in position {
            if k * h >= 2.0 {
                return Err(CoreError::TooFastForRate {
                    field,
                    what: "gain * h at the position law's rate",
                    product: k * h,
                    limit: 2.0,
                    rate_name: "outer_rate_hz",
                    rate_hz: outer_rate_hz,
                });
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::controller::{GainDefault, GainField};

    /// The fields of `Gains` before the table, in their order.
    const OLD_FIELDS: [&str; 33] = [
        "lam",
        "kv",
        "adapt",
        "sigma",
        "centers",
        "k_w",
        "rho_w",
        "a_w",
        "k_n",
        "rho_n",
        "a_n",
        "filter_wn",
        "filter_zeta",
        "thrust_min_ratio",
        "bs_k1",
        "bs_k2",
        "bs_lambda",
        "hinf_w1",
        "hinf_w2",
        "hinf_w3",
        "hinf_wu",
        "se3_kp_xy",
        "se3_kp_z",
        "se3_kd_xy",
        "se3_kd_z",
        "se3_kr",
        "se3_kw",
        "tilt_max",
        "adapt_sigma",
        "adapt_emod",
        "w_max",
        "network_inputs",
        "accel_ff",
    ];

    /// `Gains::default()` as it was written out by hand before the table.
    fn old_default() -> Gains {
        Gains {
            lam: 3.0,
            kv: 15.0,
            adapt: 100.0,
            sigma: 5.0,
            centers: Centers::PAPER,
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

    /// The range each gain had before the table: the 26 that had to be positive, the centers
    /// finite, the three switches non-negative, and `accel_ff`, `tilt_max` with their own.
    fn old_range(name: &str) -> GainRange {
        match name {
            "centers" => GainRange::Finite,
            "adapt_sigma" | "adapt_emod" | "w_max" => GainRange::NonNegative,
            "accel_ff" => GainRange::Within {
                lo: 0.0,
                hi: 1.0,
                hi_open: false,
                allowed: "in [0, 1] (0: the paper's eq. 20)",
            },
            "tilt_max" => GainRange::Within {
                lo: 0.0,
                hi: 1.5,
                hi_open: true,
                allowed: "in [0, 1.5) rad (0: the paper's eq. 25)",
            },
            "network_inputs" => GainRange::OneOf(&["paper", "errors"]),
            _ => GainRange::Positive,
        }
    }

    /// The field names in the order `Debug` prints them: the order of the struct.
    fn struct_order(g: &Gains) -> Vec<String> {
        let text = format!("{g:?}");
        let body = text
            .strip_prefix("Gains { ")
            .and_then(|t| t.strip_suffix(" }"))
            .unwrap();
        let mut names = Vec::new();
        let mut depth = 0;
        let mut start = 0;
        for (i, ch) in body.char_indices() {
            match ch {
                '[' => depth += 1,
                ']' => depth -= 1,
                ',' if depth == 0 => {
                    names.push(body[start..i].trim().split(':').next().unwrap().to_string());
                    start = i + 1;
                }
                _ => {}
            }
        }
        names.push(body[start..].trim().split(':').next().unwrap().to_string());
        names
    }

    #[test]
    fn the_table_has_every_field_once_in_the_order_of_the_struct() {
        let names: Vec<&str> = GAIN_FIELDS.iter().map(|f| f.name).collect();
        assert_eq!(names, OLD_FIELDS);
        assert_eq!(struct_order(&Gains::default()), OLD_FIELDS);
        for (i, f) in GAIN_FIELDS.iter().enumerate() {
            assert_eq!(f.field, format!("gains.{}", f.name));
            assert!(!f.unit.is_empty() && !f.doc.is_empty(), "{}", f.name);
            assert!(
                !f.doc.contains('|'),
                "{}: the docs' table cannot hold a '|'",
                f.name
            );
            assert_eq!(GainField::find(f.name), Some(&GAIN_FIELDS[i]));
        }
        assert_eq!(GainField::find("kp"), None);
    }

    #[test]
    fn every_field_is_reached_by_name_as_its_kind() {
        let mut g = Gains::default();
        for (i, f) in GAIN_FIELDS.iter().enumerate() {
            let kinds = (
                g.get(f.name).is_some(),
                g.numbers(f.name).is_some(),
                g.choice(f.name).is_some(),
            );
            match f.default {
                GainDefault::Number(_) => {
                    assert_eq!(kinds, (true, false, false), "{}", f.name);
                    let v = 1000.0 + i as f64;
                    assert!(g.set(f.name, v));
                    assert_eq!(g.get(f.name), Some(v));
                }
                GainDefault::Numbers(d) => {
                    assert_eq!(kinds, (false, true, false), "{}", f.name);
                    assert_eq!(g.numbers(f.name).unwrap().len(), d.len());
                    g.numbers_mut(f.name).unwrap()[0] = -7.0;
                    assert_eq!(g.numbers(f.name).unwrap()[0], -7.0);
                    assert!(!g.set(f.name, 1.0));
                }
                GainDefault::Name(_) => {
                    assert_eq!(kinds, (false, false, true), "{}", f.name);
                    assert!(g.set_choice(f.name, "errors"));
                    assert_eq!(g.choice(f.name), Some("errors"));
                    assert!(!g.set_choice(f.name, "raw"));
                    assert_eq!(g.choice(f.name), Some("errors"));
                    assert!(!g.set(f.name, 1.0));
                }
            }
        }
        // Each write landed in its own field: every number differs from the next.
        assert_eq!(g.kv, 1001.0);
        assert_eq!(g.se3_kw, 1026.0);
        assert_eq!(g.accel_ff, 1032.0);
        assert_eq!(g.centers[0], -7.0);
        assert_eq!(g.network_inputs, NetworkInputs::Errors);
        for missing in ["kp", "gains.kv", ""] {
            assert_eq!(g.get(missing), None);
            assert!(!g.set(missing, 1.0));
            assert!(g.numbers(missing).is_none() && g.choice(missing).is_none());
            assert!(!g.set_choice(missing, "paper"));
        }
    }

    #[test]
    fn defaults_are_the_old_values_bit_for_bit() {
        let (old, new) = (old_default(), Gains::default());
        for f in GAIN_FIELDS {
            match f.default {
                GainDefault::Number(d) => {
                    let bits = old.get(f.name).unwrap().to_bits();
                    assert_eq!(new.get(f.name).unwrap().to_bits(), bits, "{}", f.name);
                    assert_eq!(d.to_bits(), bits, "{}", f.name);
                }
                GainDefault::Numbers(d) => {
                    let bits: Vec<u64> = old
                        .numbers(f.name)
                        .unwrap()
                        .iter()
                        .map(|v| v.to_bits())
                        .collect();
                    let of = |v: &[f64]| v.iter().map(|v| v.to_bits()).collect::<Vec<_>>();
                    assert_eq!(of(new.numbers(f.name).unwrap()), bits, "{}", f.name);
                    assert_eq!(of(d), bits, "{}", f.name);
                }
                GainDefault::Name(d) => {
                    assert_eq!(new.choice(f.name), old.choice(f.name));
                    assert_eq!(Some(d), old.choice(f.name));
                }
            }
        }
        assert_eq!(new, old);
        assert_eq!(new.validate(), Ok(old));
    }

    #[test]
    fn the_ranges_are_the_old_ones() {
        for f in GAIN_FIELDS {
            assert_eq!(f.range, old_range(f.name), "{}", f.name);
        }
        assert_eq!(
            GainField::find("network_inputs").unwrap().range,
            GainRange::OneOf(&NetworkInputs::NAMES)
        );
        assert_eq!(NetworkInputs::NAMES, NetworkInputs::ALL.map(|n| n.name()));
    }

    /// Values just outside and just inside `range` (none for a choice).
    fn edges(range: GainRange) -> (Vec<f64>, Vec<f64>) {
        let tiny = f64::from_bits(1);
        let bad = [f64::NAN, f64::INFINITY, f64::NEG_INFINITY];
        match range {
            GainRange::Positive => (
                [&bad[..], &[0.0, -0.0, -tiny]].concat(),
                vec![tiny, f64::MAX],
            ),
            GainRange::NonNegative => ([&bad[..], &[-tiny]].concat(), vec![0.0, -0.0, f64::MAX]),
            GainRange::Finite => (bad.to_vec(), vec![f64::MAX, -f64::MAX, 0.0]),
            GainRange::Within {
                lo, hi, hi_open, ..
            } => {
                let top_in = if hi_open { hi.next_down() } else { hi };
                (
                    [&bad[..], &[lo.next_down(), top_in.next_up()]].concat(),
                    vec![lo, top_in],
                )
            }
            GainRange::OneOf(_) => (vec![], vec![]),
        }
    }

    #[test]
    fn validate_refuses_just_out_of_range_values_of_every_gain_naming_it() {
        for f in GAIN_FIELDS {
            let (outside, inside) = edges(f.range);
            for v in outside {
                let mut g = Gains::default();
                if !g.set(f.name, v) {
                    g.numbers_mut(f.name).unwrap()[3] = v;
                }
                let e = g.validate().unwrap_err();
                let CoreError::OutOfRange {
                    field,
                    value,
                    allowed,
                } = e.clone()
                else {
                    panic!("{e:?}")
                };
                assert_eq!((field, allowed), (f.field, f.range.allowed()));
                assert_eq!(value.to_bits(), v.to_bits(), "{}", f.name);
                assert_eq!(
                    e.to_string(),
                    format!(
                        "{} must be {allowed}, got {}",
                        f.field,
                        crate::error::Num(v)
                    )
                );
            }
            for v in inside {
                let mut g = Gains::default();
                if !g.set(f.name, v) {
                    g.numbers_mut(f.name).unwrap()[3] = v;
                }
                assert!(g.validate().is_ok(), "{} = {v}", f.name);
            }
        }
        // The messages, word for word as they were.
        let msg = |g: Gains| g.validate().unwrap_err().to_string();
        let d = Gains::default();
        assert_eq!(
            msg(Gains { kv: 0.0, ..d }),
            "gains.kv must be finite and > 0, got 0"
        );
        assert_eq!(
            msg(Gains { w_max: -1.0, ..d }),
            "gains.w_max must be finite and >= 0, got -1"
        );
        let mut centers = d.centers;
        centers[6] = f64::NAN;
        assert_eq!(
            msg(Gains { centers, ..d }),
            "gains.centers must be finite, got NaN"
        );
        assert_eq!(
            msg(Gains { tilt_max: 1.5, ..d }),
            "gains.tilt_max must be in [0, 1.5) rad (0: the paper's eq. 25), got 1.5"
        );
        assert_eq!(
            msg(Gains { accel_ff: 1.5, ..d }),
            "gains.accel_ff must be in [0, 1] (0: the paper's eq. 20), got 1.5"
        );
        // Several bad gains: the first in the table's order is reported.
        assert_eq!(
            Gains {
                se3_kw: 0.0,
                kv: -1.0,
                ..d
            }
            .validate()
            .unwrap_err()
            .field(),
            "gains.kv"
        );
    }
}
