//! Physical parameters of the quadrotor (the paper's Table 1) and of the rotor model (eq. 1).

use crate::error::{positive, CoreError};

/// Mass, gravity, arm length and inertia of Table 1, and the rotor coefficients of eq. (1).
///
/// `b` and `kappa` are not in the paper; the defaults are Luukkonen's (2011). `omega_max` is
/// the rotor speed limit that rotor-feasibility reports check against (rad/s).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct QuadParams {
    pub m: f64,
    pub g: f64,
    pub d: f64,
    pub ixx: f64,
    pub iyy: f64,
    pub izz: f64,
    pub b: f64,
    pub kappa: f64,
    pub omega_max: f64,
}

impl Default for QuadParams {
    fn default() -> Self {
        Self::TABLE_1
    }
}

impl QuadParams {
    /// The paper's Table 1 with Luukkonen's rotor coefficients (the default, and the `paper`
    /// vehicle preset).
    pub const TABLE_1: QuadParams = QuadParams {
        m: 0.74,
        g: 9.81,
        d: 0.2,
        ixx: 0.004,
        iyy: 0.004,
        izz: 0.0084,
        b: 2.98e-6,
        kappa: 1.14e-7,
        omega_max: 1200.0,
    };

    /// Every field must be finite and positive.
    pub fn validate(&self) -> Result<Self, CoreError> {
        positive("params.m", self.m)?;
        positive("params.g", self.g)?;
        positive("params.d", self.d)?;
        positive("params.ixx", self.ixx)?;
        positive("params.iyy", self.iyy)?;
        positive("params.izz", self.izz)?;
        positive("params.b", self.b)?;
        positive("params.kappa", self.kappa)?;
        positive("params.omega_max", self.omega_max)?;
        Ok(*self)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_are_table_1_and_valid() {
        let p = QuadParams::default();
        assert_eq!(
            (p.m, p.g, p.d, p.ixx, p.iyy, p.izz),
            (0.74, 9.81, 0.2, 0.004, 0.004, 0.0084)
        );
        assert!(p.validate().is_ok());
        let bad = QuadParams { ixx: 0.0, ..p };
        assert_eq!(bad.validate().unwrap_err().field(), "params.ixx");
    }
}
