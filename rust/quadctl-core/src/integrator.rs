//! Classical fixed-step fourth-order Runge-Kutta, for any fixed-size state (the 12-state rigid
//! body, or the rigid body with its four motor speeds), of a plain `f(t, s)` or of a
//! [`StagedRhs`] that reuses what it computed at a step's start in the later stages.

use nalgebra::SVector;

/// Where in an RK4 step a stage is evaluated: at the start `t` (`k1`), the middle `t + dt/2`
/// (`k2`, `k3`) or the end `t + dt` (`k4`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Stage {
    Start,
    Half,
    End,
}

/// A right-hand side `f(t, s)` that RK4 tells where it stands: every step starts with
/// [`start`](Self::start) at `(t, s)`, and each later stage is at the start's state plus
/// `delta` (`dt/2 k1`, `dt/2 k2`, `dt k3`). A plant uses that to carry what it computed at the
/// start (the sines of its angles and of `t`) to the later stages instead of recomputing it.
pub trait StagedRhs<const N: usize> {
    /// `f(t, s)` at the start of a step of `dt`.
    fn start(&mut self, t: f64, dt: f64, s: &SVector<f64, N>) -> SVector<f64, N>;
    /// `f` at `stage` of the step, at the state `s` = the start's state + `delta`.
    fn stage(
        &mut self,
        stage: Stage,
        s: &SVector<f64, N>,
        delta: &SVector<f64, N>,
    ) -> SVector<f64, N>;
}

/// A plain `f(t, s)` as a [`StagedRhs`]: the stages at `t + dt/2` and `t + dt`.
struct Plain<F> {
    f: F,
    t: f64,
    dt: f64,
}

impl<const N: usize, F> StagedRhs<N> for Plain<F>
where
    F: FnMut(f64, &SVector<f64, N>) -> SVector<f64, N>,
{
    #[inline(always)]
    fn start(&mut self, t: f64, dt: f64, s: &SVector<f64, N>) -> SVector<f64, N> {
        (self.t, self.dt) = (t, dt);
        (self.f)(t, s)
    }

    #[inline(always)]
    fn stage(&mut self, stage: Stage, s: &SVector<f64, N>, _: &SVector<f64, N>) -> SVector<f64, N> {
        let t = match stage {
            Stage::Start => self.t,
            Stage::Half => self.t + 0.5 * self.dt,
            Stage::End => self.t + self.dt,
        };
        (self.f)(t, s)
    }
}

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
    rk4_step_staged(&mut Plain { f, t, dt }, t, s, dt)
}

/// One RK4 step of a [`StagedRhs`] from `(t, s)` over `dt`: the classical scheme,
/// `s + dt/6 (k1 + 2 (k2 + k3) + k4)`.
#[inline(always)]
pub fn rk4_step_staged<const N: usize, R: StagedRhs<N>>(
    f: &mut R,
    t: f64,
    s: &SVector<f64, N>,
    dt: f64,
) -> SVector<f64, N> {
    let half = 0.5 * dt;
    let k1 = f.start(t, dt, s);
    let d1 = k1 * half;
    let k2 = f.stage(Stage::Half, &(s + d1), &d1);
    let d2 = k2 * half;
    let k3 = f.stage(Stage::Half, &(s + d2), &d2);
    let d3 = k3 * dt;
    let k4 = f.stage(Stage::End, &(s + d3), &d3);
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
    rk4_substeps_staged(&mut Plain { f, t, dt }, t, s, h, n)
}

/// [`rk4_substeps`] of a [`StagedRhs`].
#[inline(always)]
pub fn rk4_substeps_staged<const N: usize, R: StagedRhs<N>>(
    f: &mut R,
    t: f64,
    s: &SVector<f64, N>,
    h: f64,
    n: usize,
) -> SVector<f64, N> {
    let dt = h / n as f64;
    let mut x = *s;
    for j in 0..n {
        x = rk4_step_staged(f, t + j as f64 * dt, &x, dt);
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
