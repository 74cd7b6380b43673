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

/// Two independent RK4 steps, of `a` from `(ta, sa)` over `dta` and of `b` from `(tb, sb)` over
/// `dtb`, stage by stage: the same operations in the same order as two calls of
/// [`rk4_step_staged`], so the same bits, but with the stages of the two interleaved, so that
/// the processor works on one while the other's long dependency chain waits (two flights of a
/// batch on one thread: `closed_loop::fly_pair`).
#[inline(always)]
#[allow(clippy::too_many_arguments)]
pub fn rk4_step_staged_pair<const N: usize, A: StagedRhs<N>, B: StagedRhs<N>>(
    a: &mut A,
    ta: f64,
    sa: &SVector<f64, N>,
    dta: f64,
    b: &mut B,
    tb: f64,
    sb: &SVector<f64, N>,
    dtb: f64,
) -> (SVector<f64, N>, SVector<f64, N>) {
    let (half_a, half_b) = (0.5 * dta, 0.5 * dtb);
    let k1a = a.start(ta, dta, sa);
    let k1b = b.start(tb, dtb, sb);
    let (d1a, d1b) = (k1a * half_a, k1b * half_b);
    let k2a = a.stage(Stage::Half, &(sa + d1a), &d1a);
    let k2b = b.stage(Stage::Half, &(sb + d1b), &d1b);
    let (d2a, d2b) = (k2a * half_a, k2b * half_b);
    let k3a = a.stage(Stage::Half, &(sa + d2a), &d2a);
    let k3b = b.stage(Stage::Half, &(sb + d2b), &d2b);
    let (d3a, d3b) = (k3a * dta, k3b * dtb);
    let k4a = a.stage(Stage::End, &(sa + d3a), &d3a);
    let k4b = b.stage(Stage::End, &(sb + d3b), &d3b);
    (
        sa + (k1a + (k2a + k3a) * 2.0 + k4a) * (dta / 6.0),
        sb + (k1b + (k2b + k3b) * 2.0 + k4b) * (dtb / 6.0),
    )
}

/// [`rk4_substeps_staged`] of `a` (from `(ta, sa)` over `ha`) and of `b` (from `(tb, sb)` over
/// `hb`), both in `n` sub-steps, interleaved stage by stage ([`rk4_step_staged_pair`]): the
/// bits of two calls of [`rk4_substeps_staged`].
#[inline(always)]
#[allow(clippy::too_many_arguments)]
pub fn rk4_substeps_staged_pair<const N: usize, A: StagedRhs<N>, B: StagedRhs<N>>(
    a: &mut A,
    ta: f64,
    sa: &SVector<f64, N>,
    ha: f64,
    b: &mut B,
    tb: f64,
    sb: &SVector<f64, N>,
    hb: f64,
    n: usize,
) -> (SVector<f64, N>, SVector<f64, N>) {
    let (dta, dtb) = (ha / n as f64, hb / n as f64);
    let (mut xa, mut xb) = (*sa, *sb);
    for j in 0..n {
        (xa, xb) = rk4_step_staged_pair(
            a,
            ta + j as f64 * dta,
            &xa,
            dta,
            b,
            tb + j as f64 * dtb,
            &xb,
            dtb,
        );
    }
    (xa, xb)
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
    fn paired_steps_are_two_single_steps_bit_for_bit() {
        // Two different right-hand sides (other inputs, the uncertainty on one), other steps
        // and times: the interleaved pair gives exactly what each alone gives.
        let p = QuadParams::default();
        let ua = [0.74 * 9.81 * 1.05, 0.001, -0.0005, 0.0002];
        let ub = [0.74 * 9.81 * 0.9, -0.002, 0.0007, 0.0];
        let ext_b = External {
            uncertainty: true,
            ..External::default()
        };
        let mut fa = |t: f64, s: &State| state_derivative(t, s, &ua, &p, &External::default());
        let mut fb = |t: f64, s: &State| state_derivative(t, s, &ub, &p, &ext_b);
        let sa = tumbling_state();
        let mut sb = tumbling_state();
        sb[5] = -2.9;
        for n in [1, 3] {
            let alone_a = rk4_substeps(&mut fa, 0.25, &sa, 1e-3, n);
            let alone_b = rk4_substeps(&mut fb, 7.0, &sb, 2e-3, n);
            let mut pa = Plain {
                f: &mut fa,
                t: 0.0,
                dt: 0.0,
            };
            let mut pb = Plain {
                f: &mut fb,
                t: 0.0,
                dt: 0.0,
            };
            let (a, b) =
                rk4_substeps_staged_pair(&mut pa, 0.25, &sa, 1e-3, &mut pb, 7.0, &sb, 2e-3, n);
            for i in 0..12 {
                assert_eq!(a[i].to_bits(), alone_a[i].to_bits(), "n {n}, a[{i}]");
                assert_eq!(b[i].to_bits(), alone_b[i].to_bits(), "n {n}, b[{i}]");
            }
        }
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
