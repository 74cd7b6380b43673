//! The rotor model of eq. (1): squared rotor speeds to collective thrust and body moments, and
//! back, for the two usual layouts of four rotors.
//!
//! The paper's eq. (1) is the `+` layout: rotor 1 on the body's +y arm, 2 on -x, 3 on -y, 4 on
//! +x, at distance `d` from the centre; rotors 1 and 3 turn the other way from 2 and 4, so that
//! their drag torques `kappa Omega^2` act with the opposite sign about z. The `x` layout is the
//! same vehicle turned by 45 degrees about z under its body frame: rotors 1 to 4 at 45, 135, 225
//! and 315 degrees from the body x axis, each at `d`, with the same spin directions. Both maps
//! are written out in closed form (docs/algorithm.md section 4) so that the Rust core and the
//! reference compute them term by term alike.
//!
//! The moments are body moments `M_b` (what rotors make). The paper's plant takes the
//! generalized torque `tau = W^T M_b` instead: see
//! [`EulerTrig::body_moment_to_tau`](crate::dynamics::EulerTrig::body_moment_to_tau).

use crate::params::QuadParams;

/// Where the four rotors sit.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Layout {
    /// Rotors on the body axes (the paper's eq. 1).
    #[default]
    Plus,
    /// Rotors between the body axes, at 45 degrees (the Crazyflie, PX4's quadrotors).
    X,
}

impl Layout {
    /// Every layout, in a stable order.
    pub const ALL: [Layout; 2] = [Layout::Plus, Layout::X];

    /// The name used in Python and in scenario files.
    pub fn name(self) -> &'static str {
        match self {
            Layout::Plus => "+",
            Layout::X => "x",
        }
    }

    /// The layout called `name` (`"+"` or `"x"`).
    pub fn from_name(name: &str) -> Option<Self> {
        match name {
            "+" => Some(Layout::Plus),
            "x" => Some(Layout::X),
            _ => None,
        }
    }

    /// Squared rotor speeds `w = [O1^2 .. O4^2]` to `[T, M_x, M_y, M_z]`.
    pub fn wrench(self, w: &[f64; 4], p: &QuadParams) -> [f64; 4] {
        match self {
            Layout::Plus => mix(w, p),
            Layout::X => {
                let l = p.d * core::f64::consts::FRAC_1_SQRT_2;
                [
                    p.b * (w[0] + w[1] + w[2] + w[3]),
                    l * p.b * (w[0] + w[1] - w[2] - w[3]),
                    l * p.b * (w[1] + w[2] - w[0] - w[3]),
                    p.kappa * (w[0] + w[2] - w[1] - w[3]),
                ]
            }
        }
    }

    /// The inverse of [`wrench`](Self::wrench): `[T, M_x, M_y, M_z]` to squared rotor speeds.
    /// A negative entry means no rotor speeds produce the wrench.
    pub fn squared_speeds(self, u: &[f64; 4], p: &QuadParams) -> [f64; 4] {
        match self {
            Layout::Plus => unmix(u, p),
            Layout::X => {
                let l = p.d * core::f64::consts::FRAC_1_SQRT_2;
                let t = u[0] / (4.0 * p.b);
                let r = u[1] / (4.0 * l * p.b);
                let q = u[2] / (4.0 * l * p.b);
                let y = u[3] / (4.0 * p.kappa);
                [t + r - q + y, t + r + q - y, t - r + q + y, t - r - q - y]
            }
        }
    }
}

/// Eq. (1), `+` layout: squared rotor speeds `w = [O1^2, O2^2, O3^2, O4^2]` to
/// `[T, M1, M2, M3]` (the paper applies these moments as its `tau`).
pub fn mix(w: &[f64; 4], p: &QuadParams) -> [f64; 4] {
    [
        p.b * (w[0] + w[1] + w[2] + w[3]),
        p.d * p.b * (w[0] - w[2]),
        p.d * p.b * (w[1] - w[3]),
        p.kappa * (w[0] + w[2] - w[1] - w[3]),
    ]
}

/// The inverse of eq. (1), `+` layout: `[T, M1, M2, M3]` to squared rotor speeds. A negative
/// entry means the command cannot be produced by real rotors.
pub fn unmix(u: &[f64; 4], p: &QuadParams) -> [f64; 4] {
    let t = u[0] / (4.0 * p.b);
    let r = u[1] / (2.0 * p.d * p.b);
    let q = u[2] / (2.0 * p.d * p.b);
    let y = u[3] / (4.0 * p.kappa);
    [t + r + y, t + q - y, t - r + y, t - q - y]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn layout_names_round_trip() {
        for l in Layout::ALL {
            assert_eq!(Layout::from_name(l.name()), Some(l));
        }
        assert_eq!(Layout::from_name("h"), None);
    }

    #[test]
    fn round_trip() {
        let p = QuadParams::default();
        let w = [6.1e5, 5.9e5, 6.3e5, 5.7e5];
        let u = [7.3, 0.02, -0.01, 0.003];
        for layout in [Layout::Plus, Layout::X] {
            let back = layout.squared_speeds(&layout.wrench(&w, &p), &p);
            for i in 0..4 {
                assert!((back[i] - w[i]).abs() / w[i] < 1e-12, "{layout:?}");
            }
            let again = layout.wrench(&layout.squared_speeds(&u, &p), &p);
            for i in 0..4 {
                assert!((again[i] - u[i]).abs() < 1e-12 * (1.0 + u[i].abs()));
            }
        }
    }

    #[test]
    fn x_layout_is_the_plus_layout_turned_by_45_degrees() {
        // Each rotor's force at its position: M_x = sum y_i F_i, M_y = -sum x_i F_i.
        let p = QuadParams::default();
        let w = [6.1e5, 5.9e5, 6.3e5, 5.7e5];
        let u = Layout::X.wrench(&w, &p);
        let (mut mx, mut my) = (0.0, 0.0);
        for (i, wi) in w.iter().enumerate() {
            let angle = core::f64::consts::FRAC_PI_4 * (1 + 2 * i) as f64;
            let (x, y) = (p.d * crate::math::cos(angle), p.d * crate::math::sin(angle));
            mx += y * p.b * wi;
            my -= x * p.b * wi;
        }
        assert!((u[1] - mx).abs() < 1e-12 && (u[2] - my).abs() < 1e-12);
        // The same check for the + layout, rotors at 90, 180, 270, 0 degrees.
        let u = Layout::Plus.wrench(&w, &p);
        let (mut mx, mut my) = (0.0, 0.0);
        for (i, wi) in w.iter().enumerate() {
            let angle = core::f64::consts::FRAC_PI_2 * (1 + i) as f64;
            let (x, y) = (p.d * crate::math::cos(angle), p.d * crate::math::sin(angle));
            mx += y * p.b * wi;
            my -= x * p.b * wi;
        }
        assert!((u[1] - mx).abs() < 1e-12 && (u[2] - my).abs() < 1e-12);
    }

    #[test]
    fn hover_speeds() {
        let p = QuadParams::default();
        let expected = p.m * p.g / (4.0 * p.b);
        for layout in [Layout::Plus, Layout::X] {
            let w = layout.squared_speeds(&[p.m * p.g, 0.0, 0.0, 0.0], &p);
            assert!(w.iter().all(|x| (x - expected).abs() < 1e-6));
        }
        assert_eq!(Layout::from_name("x"), Some(Layout::X));
        assert_eq!(Layout::from_name(Layout::Plus.name()), Some(Layout::Plus));
        assert_eq!(Layout::from_name("h"), None);
    }
}
