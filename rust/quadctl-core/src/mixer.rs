//! The rotor model of eq. (1): squared rotor speeds to thrust and torques, and back.

use crate::params::QuadParams;

/// Eq. (1): squared rotor speeds `w = [O1^2, O2^2, O3^2, O4^2]` to `[T, tau1, tau2, tau3]`.
pub fn mix(w: &[f64; 4], p: &QuadParams) -> [f64; 4] {
    [
        p.b * (w[0] + w[1] + w[2] + w[3]),
        p.d * p.b * (w[0] - w[2]),
        p.d * p.b * (w[1] - w[3]),
        p.kappa * (w[0] + w[2] - w[1] - w[3]),
    ]
}

/// The inverse of eq. (1): `[T, tau1, tau2, tau3]` to squared rotor speeds. A negative entry
/// means the command cannot be produced by real rotors.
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
    fn round_trip() {
        let p = QuadParams::default();
        let w = [6.1e5, 5.9e5, 6.3e5, 5.7e5];
        let back = unmix(&mix(&w, &p), &p);
        for i in 0..4 {
            assert!((back[i] - w[i]).abs() / w[i] < 1e-12);
        }
        let u = [7.3, 0.02, -0.01, 0.003];
        let again = mix(&unmix(&u, &p), &p);
        for i in 0..4 {
            assert!((again[i] - u[i]).abs() < 1e-12 * (1.0 + u[i].abs()));
        }
    }

    #[test]
    fn hover_speeds() {
        let p = QuadParams::default();
        let w = unmix(&[p.m * p.g, 0.0, 0.0, 0.0], &p);
        let expected = p.m * p.g / (4.0 * p.b);
        assert!(w.iter().all(|x| (x - expected).abs() < 1e-6));
    }
}
