//! The adaptive RBF neural-network position law (eqs. 13-21).

use nalgebra::{SMatrix, SVector, Vector3};

use super::guard::all_finite;
use super::hierarchical::PositionLaw;
use super::{Diagnostics, Gains, NetworkInputs};
use crate::dynamics::{position, velocity, State};
use crate::math::{exp_lanes, sqrt};
use crate::params::QuadParams;
use crate::trajectory::RefSample;

/// Hidden nodes `J`.
pub const NODES: usize = 7;
/// Network inputs: `[xi_err, xi_err_d, xi_r, xi_r_d, xi_r_dd]`.
pub const INPUTS: usize = 15;

/// The Gaussian RBF network `f_hat = W^T P(X)` (eqs. 17, 18) with the adaptive law (21).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RbfNetwork {
    centers: [f64; NODES],
    inv_sigma2: f64,
    adapt: f64,
    /// How many of the `INPUTS` slots of `X` are used (15: the paper's; 12: origin-free).
    inputs: usize,
    /// sigma-modification `sigma` and e-modification `kappa` of the adaptive law (0: eq. 21).
    leak_sigma: f64,
    leak_emod: f64,
    /// Projection bound on `||W||_F` (0: none).
    w_max: f64,
    /// The weights `W_hat` (J x 3), zero at reset.
    pub weights: SMatrix<f64, NODES, 3>,
}

impl RbfNetwork {
    pub fn new(centers: [f64; NODES], sigma: f64, adapt: f64) -> Self {
        Self {
            centers,
            inv_sigma2: 1.0 / (sigma * sigma),
            adapt,
            inputs: INPUTS,
            leak_sigma: 0.0,
            leak_emod: 0.0,
            w_max: 0.0,
            weights: SMatrix::zeros(),
        }
    }

    /// Eq. (18): `p_j = exp(-||X - c_j||^2 / sigma^2)`, with node `j`'s center `c_j` repeated
    /// over every input. Since the center is the same scalar for all `n = 15` inputs,
    /// `||X - c_j||^2 = sum X_i^2 - 2 c_j sum X_i + n c_j^2`: two sums over `X` serve every node.
    pub fn basis(&self, x: &SVector<f64, INPUTS>) -> SVector<f64, NODES> {
        let used = &x.as_slice()[..self.inputs];
        // Four interleaved partial sums: a dependency chain of 6 additions instead of 14.
        let mut part = [[0.0; 4]; 2];
        for (i, xi) in used.iter().enumerate() {
            part[0][i % 4] += xi;
            part[1][i % 4] += xi * xi;
        }
        let [sum, sum_sq] = part.map(|p| (p[0] + p[1]) + (p[2] + p[3]));
        let n = self.inputs as f64;
        // All nodes' exponentials at once: the lanes of one vectorised exp, padded to an even
        // count (the last lane is unused).
        let mut exponents = [0.0; NODES + 1];
        for (e, c) in exponents.iter_mut().zip(self.centers) {
            // A rounding error may make the distance a hair negative when X = c_j; harmless.
            let d2 = sum_sq - 2.0 * c * sum + n * c * c;
            *e = -d2 * self.inv_sigma2;
        }
        let p = exp_lanes(exponents);
        SVector::from_fn(|j, _| p[j])
    }

    /// Eq. (17): `f_hat = W^T p`.
    pub fn output(&self, p: &SVector<f64, NODES>) -> Vector3<f64> {
        self.weights.tr_mul(p)
    }

    /// The bounded adaptive law: sigma-modification `sigma`, e-modification `kappa`
    /// (`W_dot = A (p gamma^T - (sigma + kappa |gamma|) W)`) and projection onto
    /// `||W||_F <= w_max` (0: none); all 0 is eq. (21).
    pub fn with_bounds(mut self, sigma: f64, kappa: f64, w_max: f64) -> Self {
        self.leak_sigma = sigma;
        self.leak_emod = kappa;
        self.w_max = w_max;
        self
    }

    /// Read only the first 12 inputs: the origin-free `[xi_err, xi_err_d, xi_r_d, xi_r_dd]`.
    pub fn origin_free(mut self) -> Self {
        self.inputs = 12;
        self
    }

    /// Eq. (21) by explicit Euler over `h`: `W <- W + h A p gamma^T`.
    pub fn adapt(&mut self, p: &SVector<f64, NODES>, gamma: &Vector3<f64>, h: f64) {
        self.weights += (p * gamma.transpose()) * (h * self.adapt);
    }

    /// One period of the network: `f_hat = W^T p` (eq. 17) with the weights as they are, then
    /// the update of eq. (21), returning `f_hat` and `||W||_F` after the update. The same as
    /// [`output`](Self::output), [`adapt`](Self::adapt) and the norm in turn, in one pass over
    /// the weights (column by column, summing in the same order).
    pub fn step(
        &mut self,
        p: &SVector<f64, NODES>,
        gamma: &Vector3<f64>,
        h: f64,
    ) -> (Vector3<f64>, f64) {
        let rate = h * self.adapt;
        let leak = self.leak_sigma + self.leak_emod * gamma.norm();
        let mut f_hat = Vector3::zeros();
        let mut norm2 = 0.0;
        for (k, mut column) in self.weights.column_iter_mut().enumerate() {
            let mut column_norm2 = 0.0;
            for (w, &pj) in column.iter_mut().zip(p.iter()) {
                f_hat[k] += *w * pj;
                if leak == 0.0 {
                    *w += pj * gamma[k] * rate;
                } else {
                    *w += (pj * gamma[k] - leak * *w) * rate;
                }
                column_norm2 += *w * *w;
            }
            norm2 += column_norm2;
        }
        let mut norm = sqrt(norm2);
        if self.w_max > 0.0 && norm > self.w_max {
            self.weights *= self.w_max / norm;
            norm = self.w_max;
        }
        (f_hat, norm)
    }

    /// `f_hat = W^T p` and `||W||_F` without adapting (the anti-windup hold).
    pub fn hold(&self, p: &SVector<f64, NODES>) -> (Vector3<f64>, f64) {
        (self.output(p), self.weights.norm())
    }
}

/// The position law of Theorem 3.1: `a = g e3 + f_hat + K_v gamma` (eq. 20), with
/// `gamma = xi_err_d + Lambda xi_err` (eq. 14). Without the network it is the PD law of the
/// PD/IntSMC baseline.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RbfnnPosition {
    pub net: RbfNetwork,
    lam: f64,
    kv: f64,
    accel_ff: f64,
    use_nn: bool,
}

impl RbfnnPosition {
    pub fn new(g: &Gains, use_nn: bool) -> Self {
        let net = RbfNetwork::new(g.centers, g.sigma, g.adapt).with_bounds(
            g.adapt_sigma,
            g.adapt_emod,
            g.w_max,
        );
        Self {
            net: match g.network_inputs {
                NetworkInputs::Paper => net,
                NetworkInputs::Errors => net.origin_free(),
            },
            lam: g.lam,
            kv: g.kv,
            accel_ff: g.accel_ff,
            use_nn,
        }
    }
}

impl PositionLaw for RbfnnPosition {
    fn reset(&mut self) {
        self.net.weights = SMatrix::zeros();
    }

    fn nonfinite_state(&self) -> Option<&'static str> {
        (!all_finite(self.net.weights.iter())).then_some("network weights")
    }

    fn desired_acceleration(
        &mut self,
        s: &State,
        r: &RefSample,
        p: &QuadParams,
        h: f64,
        hold: bool,
        diag: &mut Diagnostics,
    ) -> Vector3<f64> {
        let e = r.pos - position(s);
        let ed = r.vel - velocity(s);
        let gamma = ed + e * self.lam;
        let mut a = gamma * self.kv;
        if self.accel_ff != 0.0 {
            a += r.acc * self.accel_ff;
        }
        a[2] += p.g;
        if self.use_nn {
            let mut x = SVector::<f64, INPUTS>::zeros();
            for i in 0..3 {
                x[i] = e[i];
                x[3 + i] = ed[i];
                if self.net.inputs == INPUTS {
                    x[6 + i] = r.pos[i];
                    x[9 + i] = r.vel[i];
                    x[12 + i] = r.acc[i];
                } else {
                    x[6 + i] = r.vel[i];
                    x[9 + i] = r.acc[i];
                }
            }
            let basis = self.net.basis(&x);
            let (f_hat, w_norm) = if hold {
                self.net.hold(&basis)
            } else {
                self.net.step(&basis, &gamma, h)
            };
            a += f_hat;
            diag.f_hat = f_hat;
            diag.w_norm = w_norm;
        }
        a
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn basis_against_hand_values() {
        let net = RbfNetwork::new([-1.5, -1.0, -0.5, 0.0, 0.5, 1.0, 1.5], 5.0, 100.0);
        let x = SVector::<f64, INPUTS>::from_fn(|i, _| 0.1 * i as f64);
        let p = net.basis(&x);
        // ||X - c||^2 = sum_i (0.1 i - c)^2 = 10.15 - 21 c + 15 c^2 for i = 0..14.
        for (j, c) in [-1.5, -1.0, -0.5, 0.0, 0.5, 1.0, 1.5].iter().enumerate() {
            let d2 = 10.15 - 21.0 * c + 15.0 * c * c;
            let expected = (-d2 / 25.0f64).exp();
            assert!(
                (p[j] - expected).abs() < 1e-14,
                "node {j}: {} vs {expected}",
                p[j]
            );
        }
    }

    #[test]
    fn basis_matches_the_distance_form_of_eq_18() {
        let net = RbfNetwork::new([-1.5, -1.0, -0.5, 0.0, 0.5, 1.0, 1.5], 5.0, 100.0);
        let mut seed = 11u64;
        for _ in 0..200 {
            let x = SVector::<f64, INPUTS>::from_fn(|_, _| {
                seed = seed
                    .wrapping_mul(6364136223846793005)
                    .wrapping_add(1442695040888963407);
                8.0 * ((seed >> 11) as f64 / (1u64 << 53) as f64) - 4.0
            });
            let p = net.basis(&x);
            for (j, c) in net.centers.iter().enumerate() {
                let d2: f64 = x.iter().map(|xi| (xi - c) * (xi - c)).sum();
                let expected = crate::math::exp(-d2 / 25.0);
                assert!((p[j] - expected).abs() <= 1e-14 * expected, "node {j}");
            }
        }
    }

    #[test]
    fn one_pass_step_is_output_then_adapt_then_norm() {
        let centers = [-1.5, -1.0, -0.5, 0.0, 0.5, 1.0, 1.5];
        let mut fused = RbfNetwork::new(centers, 5.0, 100.0);
        let mut plain = fused;
        for k in 0..50 {
            let x = SVector::<f64, INPUTS>::from_fn(|i, _| {
                0.37 * crate::math::sin((k * 15 + i) as f64)
            });
            let p = plain.basis(&x);
            let gamma = Vector3::new(0.3 * crate::math::cos(k as f64), -0.2, 0.01 * k as f64);
            let f_hat = plain.output(&p);
            plain.adapt(&p, &gamma, 1e-3);
            assert_eq!(fused.step(&p, &gamma, 1e-3), (f_hat, plain.weights.norm()));
            assert_eq!(fused.weights, plain.weights);
        }
    }

    #[test]
    fn adaptation_follows_eq_21() {
        let mut net = RbfNetwork::new([0.0; NODES], 5.0, 100.0);
        let p = SVector::<f64, NODES>::from_fn(|j, _| 0.1 * (j + 1) as f64);
        let gamma = Vector3::new(1.0, -2.0, 0.5);
        net.adapt(&p, &gamma, 1e-3);
        assert!((net.weights[(2, 1)] - 1e-3 * 100.0 * 0.3 * -2.0).abs() < 1e-15);
        let f = net.output(&p);
        let expected = net.weights.transpose() * p;
        assert!((f - expected).norm() < 1e-15);
    }
}
