//! From a desired acceleration to the thrust and the attitude references (eqs. 20, 25 and the
//! command filter of `paper-notes.md`), shared by every controller.

use nalgebra::Vector3;

use super::{
    FLAG_PHI_CLAMP, FLAG_THETA_CLAMP, FLAG_THRUST_FLOOR, FLAG_THRUST_LIMIT, FLAG_TILT_LIMIT,
};
use crate::dynamics::EulerTrig;
use crate::math::{asin, atan2, sqrt, tan};
use crate::params::QuadParams;

/// The thrust and unfiltered attitude command of eq. (25), with the clamp flags.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AttitudeCommand {
    pub thrust: f64,
    pub phi: f64,
    pub theta: f64,
    pub flags: u8,
}

/// Eqs. (20), (11), (25): desired acceleration `a` (including `g e3`) to `T, phi_r, theta_r`.
///
/// `T = m a_z / (cos theta cos phi)` with the measured angles, floored at `thrust_min`;
/// `u1 = m a_x / T`, `u2 = m a_y / T` (the force reading of `paper-notes.md`); the arcsin
/// arguments are clamped to `[-1, 1]` and every clamp is flagged. The measured yaw rotates the
/// thrust (eq. 11), so it is the one used in (25). `trig` holds the sines and cosines of the
/// measured attitude (the controller computes them once per update for this and for `M`, `C`).
pub fn thrust_and_attitude(
    a: &Vector3<f64>,
    trig: &EulerTrig,
    p: &QuadParams,
    thrust_min: f64,
) -> AttitudeCommand {
    let mut flags = 0;
    let mut thrust = p.m * a[2] / (trig.ct * trig.cf);
    // A NaN thrust is floored too, so the division below stays finite.
    let (u1, u2) = if thrust.is_nan() || thrust < thrust_min {
        thrust = thrust_min;
        flags |= FLAG_THRUST_FLOOR;
        // The paper is silent here. With the thrust floored, `m a_x / T` of (11) grows without
        // bound as the law asks for less thrust; instead the attitude points the thrust along
        // `a' = [a_x, a_y, max(a_z, T_min / m)]`: u = a'_xy / |a'|, so both arcsin arguments of
        // (25) stay in [-1, 1] (docs/algorithm.md 9.3).
        let az = a[2].max(thrust_min / p.m);
        let norm = sqrt(a[0] * a[0] + a[1] * a[1] + az * az);
        (a[0] / norm, a[1] / norm)
    } else {
        (p.m * a[0] / thrust, p.m * a[1] / thrust)
    };
    let (sp, cp) = (trig.sp, trig.cp);
    let (arg_phi, clamped) = clamp_unit(u1 * sp - u2 * cp);
    if clamped {
        flags |= FLAG_PHI_CLAMP;
    }
    // cos(phi_r) = cos(asin(arg_phi)) = sqrt((1 - arg)(1 + arg)): it does not wait for the
    // arcsin, so the two arcsines of (25) are independent and overlap.
    let (arg_theta, clamped) = clamp_unit((u1 * cp + u2 * sp) / cos_of_asin(arg_phi));
    if clamped {
        flags |= FLAG_THETA_CLAMP;
    }
    AttitudeCommand {
        thrust,
        phi: asin(arg_phi),
        theta: asin(arg_theta),
        flags,
    }
}

/// The thrust vector: from the desired acceleration `a` (with `g e3`), the thrust direction
/// `z_b = a / |a|` with its tilt limited to `tilt_max` and the thrust `m |a|` clamped to
/// `[thrust_min, thrust_max]` with vertical priority (the vertical part kept, the horizontal
/// part scaled into what is left), as PX4's `PositionControl` does; the attitude command is the
/// one whose body z axis is `z_b` at the measured yaw (eq. 25 with `T = m |a|`, where both
/// arcsin arguments are in [-1, 1] by construction). `FLAG_TILT_LIMIT` and `FLAG_THRUST_LIMIT`
/// report the limits that acted (docs/algorithm.md 9.3).
pub fn thrust_vector(
    a: &Vector3<f64>,
    trig: &EulerTrig,
    p: &QuadParams,
    thrust_min: f64,
    thrust_max: f64,
    tilt_max: f64,
) -> AttitudeCommand {
    let mut flags = 0;
    let a_min = thrust_min / p.m;
    let a_max = thrust_max / p.m;
    // Never ask for less than the floor upwards: a downward or tiny vertical part flips the
    // vehicle or divides by zero.
    let mut az = a[2];
    // Written so that a NaN vertical part is floored too.
    if az.is_nan() || az < a_min {
        az = a_min;
        flags |= FLAG_THRUST_LIMIT;
    }
    if az > a_max {
        az = a_max;
        flags |= FLAG_THRUST_LIMIT;
    }
    let (mut ax, mut ay) = (a[0], a[1]);
    let mut horizontal = sqrt(ax * ax + ay * ay);
    let cone = az * tan(tilt_max);
    let room = sqrt((a_max * a_max - az * az).max(0.0));
    let allowed = cone.min(room);
    if horizontal > allowed {
        let scale = allowed / horizontal;
        ax *= scale;
        ay *= scale;
        horizontal = allowed;
        flags |= if cone <= room {
            FLAG_TILT_LIMIT
        } else {
            FLAG_THRUST_LIMIT
        };
    }
    let norm = sqrt(horizontal * horizontal + az * az);
    let thrust = (p.m * norm).max(thrust_min);
    // z_b in the yaw frame: [ctheta... ]: u1' = stheta cphi, u2' = sphi.
    let (zx, zy, zz) = (ax / norm, ay / norm, az / norm);
    let along = trig.cp * zx + trig.sp * zy;
    let across = trig.sp * zx - trig.cp * zy;
    let phi = asin(across.clamp(-1.0, 1.0));
    let theta = atan2(along, zz);
    AttitudeCommand {
        thrust,
        phi,
        theta,
        flags,
    }
}

/// `cos(asin(x))` for `x` in `[-1, 1]`, as `sqrt((1 - x)(1 + x))` (within an ulp or two of the
/// cosine of the rounded arcsine; `1 - x` is exact for `|x| >= 1/2`), and no smaller than
/// `cos(fl(pi/2))`, what the cosine of the rounded arcsine of `+-1` is: the division by it
/// stays finite at a clamped argument, as it was with `cos(asin(x))`.
#[inline]
fn cos_of_asin(x: f64) -> f64 {
    const COS_ROUNDED_HALF_PI: f64 = 6.123233995736766e-17;
    sqrt((1.0 - x) * (1.0 + x)).max(COS_ROUNDED_HALF_PI)
}

fn clamp_unit(x: f64) -> (f64, bool) {
    if x > 1.0 {
        (1.0, true)
    } else if x < -1.0 {
        (-1.0, true)
    } else {
        (x, false)
    }
}

/// A second-order command filter `y'' = wn^2 (c - y) - 2 zeta wn y'`, advanced by
/// semi-implicit Euler once per control period (docs/algorithm.md 9.4). It turns the attitude
/// command of eq. (25), which has no closed-form derivatives, into `eta_r, eta_r_d, eta_r_dd`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CommandFilter {
    /// `wn^2` and `2 zeta wn`, computed once in the order the update would compute them.
    wn2: f64,
    damping: f64,
    y: f64,
    yd: f64,
    initialized: bool,
}

impl CommandFilter {
    pub fn new(wn: f64, zeta: f64) -> Self {
        Self {
            wn2: wn * wn,
            damping: 2.0 * zeta * wn,
            y: 0.0,
            yd: 0.0,
            initialized: false,
        }
    }

    pub fn reset(&mut self) {
        self.y = 0.0;
        self.yd = 0.0;
        self.initialized = false;
    }

    /// Whether the filter's state `y, y'` is finite.
    pub fn is_finite(&self) -> bool {
        super::guard::all_finite(&[self.y, self.yd])
    }

    /// Output `[y, y', y'']` for input `c`, then advance by `h`. The first call after a reset
    /// starts the filter at rest on its input.
    pub fn update(&mut self, c: f64, h: f64) -> [f64; 3] {
        if !self.initialized {
            self.y = c;
            self.yd = 0.0;
            self.initialized = true;
        }
        let ydd = self.wn2 * (c - self.y) - self.damping * self.yd;
        let out = [self.y, self.yd, ydd];
        self.yd += h * ydd;
        self.y += h * self.yd;
        out
    }
}

/// The attitude references an attitude law tracks: `eta_r` and its two derivatives.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct AttitudeRef {
    pub eta: Vector3<f64>,
    pub eta_d: Vector3<f64>,
    pub eta_dd: Vector3<f64>,
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::dynamics::{attitude, State};

    fn trig(s: &State) -> EulerTrig {
        EulerTrig::new(&attitude(s))
    }

    #[test]
    fn the_cosine_of_the_arcsine_is_the_square_root_form() {
        use crate::math::cos;
        use crate::math::test_support::{lcg, ulps};
        let mut seed = 7;
        let mut worst = 0;
        for i in 0..200_000 {
            // Uniform on [-1, 1], then towards the ends, where 1 - x^2 cancels.
            let u = lcg(&mut seed);
            let x = if i % 2 == 0 {
                2.0 * u - 1.0
            } else {
                1.0 - (-40.0 * u).exp2()
            };
            // Against sqrt((1 - a)(1 + a)), a = |x|, with 1 - a exact (a >= 1/2) and 1 + a as
            // an exact sum of two doubles, to first order in the small part.
            let a = x.abs();
            let (one_minus, hi) = (1.0 - a, 1.0 + a);
            let lo = (1.0 - hi) + a;
            let exact = (one_minus * hi).sqrt() * (1.0 + 0.5 * lo / hi);
            let c = cos_of_asin(x);
            if a < 0.5 {
                worst = worst.max(ulps(c, cos(asin(x))));
            } else {
                let rel = ((c - exact) / exact).abs();
                assert!(rel < 3.4e-16, "x = {x}: {c} vs {exact}");
            }
        }
        assert!(worst <= 2, "{worst} ulps from cos(asin(x))");
        // At the clamped arguments the division stays finite, as with cos(asin(+-1)).
        for x in [1.0, -1.0] {
            assert_eq!(cos_of_asin(x), cos(asin(x)));
            assert!((0.3 / cos_of_asin(x)).is_finite());
        }
    }

    #[test]
    fn hover_needs_level_attitude_and_weight() {
        let p = QuadParams::default();
        let s = State::zeros();
        let cmd = thrust_and_attitude(&Vector3::new(0.0, 0.0, p.g), &trig(&s), &p, 0.1);
        assert!((cmd.thrust - p.m * p.g).abs() < 1e-12);
        assert_eq!((cmd.phi, cmd.theta, cmd.flags), (0.0, 0.0, 0));
    }

    #[test]
    fn attitude_command_reproduces_the_force_direction() {
        // At zero yaw, tilting by theta gives u1 = sin(theta) cos(phi) and u2 = -sin(phi) (eq. 11).
        let p = QuadParams::default();
        let mut s = State::zeros();
        s[5] = 0.4;
        let a = Vector3::new(1.2, -0.7, p.g + 0.5);
        let cmd = thrust_and_attitude(&a, &trig(&s), &p, 0.1);
        let eta = Vector3::new(cmd.phi, cmd.theta, s[5]);
        let dir = crate::dynamics::thrust_direction(&eta);
        // The horizontal force of the command equals m a_x, m a_y.
        assert!((cmd.thrust * dir[0] - p.m * a[0]).abs() < 1e-12);
        assert!((cmd.thrust * dir[1] - p.m * a[1]).abs() < 1e-12);
    }

    #[test]
    fn clamps_and_floors_are_flagged() {
        let p = QuadParams::default();
        let s = State::zeros();
        let cmd = thrust_and_attitude(&Vector3::new(100.0, 0.0, 2.0), &trig(&s), &p, 0.5);
        assert_eq!(cmd.flags, FLAG_THETA_CLAMP);
        let cmd = thrust_and_attitude(&Vector3::new(0.0, 0.0, -3.0), &trig(&s), &p, 0.5);
        assert_eq!(cmd.flags, FLAG_THRUST_FLOOR);
        assert_eq!(cmd.thrust, 0.5);
    }

    #[test]
    fn a_floored_thrust_keeps_the_attitude_command_bounded() {
        // Asking for less than the floor (a_z < T_min / m) with a sideways acceleration: the
        // paper's u1 = m a_x / T_min would be 12; the command points the floor's thrust instead.
        let p = QuadParams::default();
        let s = State::zeros();
        let floor = 0.05 * p.m * p.g;
        let cmd = thrust_and_attitude(&Vector3::new(6.0, 0.0, -1.0), &trig(&s), &p, floor);
        assert_eq!(cmd.flags, FLAG_THRUST_FLOOR);
        let az = floor / p.m;
        let expected = (6.0 / (36.0 + az * az).sqrt()).asin();
        assert!((cmd.theta - expected).abs() < 1e-12 && cmd.phi.abs() < 1e-15);
    }

    #[test]
    fn thrust_vector_points_the_thrust_and_respects_its_limits() {
        let p = QuadParams::default();
        let mut s = State::zeros();
        s[5] = 0.7;
        let t = trig(&s);
        let (tmin, tmax) = (0.05 * p.m * p.g, 2.0 * p.m * p.g);
        // Inside every limit: the thrust direction is that of a and T = m |a|.
        let a = Vector3::new(1.2, -0.7, p.g + 0.5);
        let cmd = thrust_vector(&a, &t, &p, tmin, tmax, 0.6);
        assert_eq!(cmd.flags, 0);
        assert!((cmd.thrust - p.m * a.norm()).abs() < 1e-12);
        let dir = crate::dynamics::thrust_direction(&Vector3::new(cmd.phi, cmd.theta, s[5]));
        assert!((dir - a / a.norm()).norm() < 1e-12);
        // A large sideways demand is held to the tilt cone, the vertical part kept.
        let cmd = thrust_vector(&Vector3::new(30.0, 0.0, p.g), &t, &p, tmin, tmax, 0.6);
        assert_eq!(cmd.flags, FLAG_TILT_LIMIT);
        let dir = crate::dynamics::thrust_direction(&Vector3::new(cmd.phi, cmd.theta, s[5]));
        assert!((dir[2].acos() - 0.6).abs() < 1e-12);
        assert!((cmd.thrust * dir[2] - p.m * p.g).abs() < 1e-9);
        // Past the top thrust: vertical priority, then what is left sideways.
        let cmd = thrust_vector(&Vector3::new(15.0, 0.0, 1.9 * p.g), &t, &p, tmin, tmax, 1.2);
        assert_eq!(cmd.flags, FLAG_THRUST_LIMIT);
        assert!((cmd.thrust - tmax).abs() < 1e-9);
        let dir = crate::dynamics::thrust_direction(&Vector3::new(cmd.phi, cmd.theta, s[5]));
        assert!((cmd.thrust * dir[2] - 1.9 * p.m * p.g).abs() < 1e-9);
        // Asking to fall faster than gravity: the floor, upright.
        let cmd = thrust_vector(&Vector3::new(0.0, 0.0, -5.0), &t, &p, tmin, tmax, 0.6);
        assert_eq!((cmd.thrust, cmd.flags), (tmin, FLAG_THRUST_LIMIT));
        assert!(cmd.phi.abs() < 1e-15 && cmd.theta.abs() < 1e-15);
    }

    #[test]
    fn filter_settles_on_a_step_with_unit_gain() {
        let mut f = CommandFilter::new(50.0, 1.0);
        assert_eq!(f.update(0.0, 1e-3), [0.0, 0.0, 0.0]);
        let mut out = [0.0; 3];
        for _ in 0..1000 {
            out = f.update(0.3, 1e-3);
        }
        assert!((out[0] - 0.3).abs() < 1e-9 && out[1].abs() < 1e-7);
    }
}
