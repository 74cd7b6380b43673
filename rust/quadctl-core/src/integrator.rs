//! Classical fixed-step fourth-order Runge-Kutta, for any fixed-size state (the 12-state rigid
//! body, or the rigid body with its four motor speeds).

use nalgebra::SVector;

/// One RK4 step of `ds/dt = f(t, s)` from `(t, s)` over `dt`.
#[inline]
pub fn rk4_step<const N: usize, F>(
    f: &mut F,
    t: f64,
    s: &SVector<f64, N>,
    dt: f64,
) -> SVector<f64, N>
where
    F: FnMut(f64, &SVector<f64, N>) -> SVector<f64, N>,
{
    let half = 0.5 * dt;
    let k1 = f(t, s);
    let k2 = f(t + half, &(s + k1 * half));
    let k3 = f(t + half, &(s + k2 * half));
    let k4 = f(t + dt, &(s + k3 * dt));
    s + (k1 + (k2 + k3) * 2.0 + k4) * (dt / 6.0)
}

/// `n` RK4 steps of `h / n` each from `(t, s)`; sub-step `j` starts at `t + j * h / n`.
pub fn rk4_substeps<const N: usize, F>(
    f: &mut F,
    t: f64,
    s: &SVector<f64, N>,
    h: f64,
    n: usize,
) -> SVector<f64, N>
where
    F: FnMut(f64, &SVector<f64, N>) -> SVector<f64, N>,
{
    let dt = h / n as f64;
    let mut x = *s;
    for j in 0..n {
        x = rk4_step(f, t + j as f64 * dt, &x, dt);
    }
    x
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::dynamics::State;
    use crate::dynamics::{attitude, attitude_rate, mass_matrix, state_derivative, External};
    use crate::params::QuadParams;

    fn free_rotation_energy(s: &State, p: &QuadParams) -> f64 {
        let eta_d = attitude_rate(s);
        0.5 * (eta_d.transpose() * mass_matrix(&attitude(s), p) * eta_d)[0]
    }

    fn tumbling_state() -> State {
        let mut s = State::zeros();
        s[3] = 0.2;
        s[4] = -0.3;
        s[5] = 0.4;
        s[9] = 1.5;
        s[10] = -0.8;
        s[11] = 2.0;
        s
    }

    #[test]
    fn energy_is_conserved_in_free_rotation() {
        let p = QuadParams {
            iyy: 0.0052,
            ..QuadParams::default()
        };
        let mut f = |t: f64, s: &State| state_derivative(t, s, &[0.0; 4], &p, &External::default());
        let mut s = tumbling_state();
        let e0 = free_rotation_energy(&s, &p);
        let dt = 1e-3;
        for k in 0..3000 {
            s = rk4_step(&mut f, k as f64 * dt, &s, dt);
        }
        let drift = (free_rotation_energy(&s, &p) - e0).abs() / e0;
        assert!(drift < 1e-9, "relative energy drift {drift:e} over 3 s");
    }

    #[test]
    fn convergence_order_is_four() {
        let p = QuadParams {
            iyy: 0.0052,
            ..QuadParams::default()
        };
        let u = [0.74 * 9.81 * 1.05, 0.001, -0.0005, 0.0002];
        let mut f = |t: f64, s: &State| {
            state_derivative(
                t,
                s,
                &u,
                &p,
                &External {
                    uncertainty: true,
                    ..External::default()
                },
            )
        };
        let s0 = tumbling_state();
        let horizon = 1.0;
        let run = |f: &mut dyn FnMut(f64, &State) -> State, n: usize| {
            let mut g = |t: f64, s: &State| f(t, s);
            rk4_substeps(&mut g, 0.0, &s0, horizon, n)
        };
        let exact = run(&mut f, 20_000);
        let e1 = (run(&mut f, 100) - exact).norm();
        let e2 = (run(&mut f, 200) - exact).norm();
        let order = (e1 / e2).log2();
        assert!((3.8..4.2).contains(&order), "observed order {order}");
    }
}
