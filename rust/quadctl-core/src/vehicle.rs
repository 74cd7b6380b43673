//! Vehicle presets: the paper's quadrotor and real vehicles with their rotors and motors, with
//! the sources of every number in `docs/vehicles.md`.

use crate::error::CoreError;
use crate::mixer::Layout;
use crate::params::QuadParams;
use crate::plant::Actuators;

/// A quadrotor: its rigid body and rotor coefficients, and its rotors' limits and motors
/// (`None`: the paper's ideal actuation, `T` and `tau` applied exactly).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Vehicle {
    pub name: &'static str,
    pub params: QuadParams,
    pub actuators: Option<Actuators>,
}

/// Every preset, in a stable order.
pub const PRESETS: [Vehicle; 5] = [PAPER, CRAZYFLIE, HUMMINGBIRD, PX4_SIH, X500];

/// The paper's Table 1 with Luukkonen's rotor coefficients; ideal actuators.
pub const PAPER: Vehicle = Vehicle {
    name: "paper",
    params: QuadParams::TABLE_1,
    actuators: None,
};

/// Bitcraze Crazyflie 2.0 (30 g, X layout), after RotorPy's `crazyflie_params.py` (Forster
/// 2015); motor lag from Eschmann et al. 2024.
pub const CRAZYFLIE: Vehicle = Vehicle {
    name: "crazyflie",
    params: QuadParams {
        m: 0.03,
        g: 9.81,
        d: 0.043,
        ixx: 1.43e-5,
        iyy: 1.43e-5,
        izz: 2.89e-5,
        b: 2.3e-8,
        kappa: 7.8e-10,
        omega_max: 2500.0,
    },
    actuators: Some(Actuators {
        omega_min: 0.0,
        omega_max: 2500.0,
        motor_tau: 0.072,
        layout: Layout::X,
    }),
};

/// AscTec Hummingbird (0.5 kg, + layout), after RotorPy's `hummingbird_params.py`.
pub const HUMMINGBIRD: Vehicle = Vehicle {
    name: "hummingbird",
    params: QuadParams {
        m: 0.5,
        g: 9.81,
        d: 0.17,
        ixx: 3.65e-3,
        iyy: 3.68e-3,
        izz: 7.03e-3,
        b: 5.57e-6,
        kappa: 1.36e-7,
        omega_max: 1500.0,
    },
    actuators: Some(Actuators {
        omega_min: 0.0,
        omega_max: 1500.0,
        motor_tau: 0.005,
        layout: Layout::Plus,
    }),
};

/// PX4's simulator-in-hardware quadrotor (1 kg, X layout), `simulator_sih/sih_params.c`.
pub const PX4_SIH: Vehicle = Vehicle {
    name: "px4-sih",
    params: QuadParams {
        m: 1.0,
        g: 9.81,
        d: 0.2,
        ixx: 0.025,
        iyy: 0.025,
        izz: 0.030,
        b: 5e-6,
        kappa: 1e-7,
        omega_max: 1000.0,
    },
    actuators: Some(Actuators {
        omega_min: 0.0,
        omega_max: 1000.0,
        motor_tau: 0.05,
        layout: Layout::X,
    }),
};

/// Holybro X500 as PX4's Gazebo model `x500_base` (2.06 kg, X layout); the model's motors
/// rise with 0.0125 s and fall with 0.025 s; the single lag here is the rise constant.
pub const X500: Vehicle = Vehicle {
    name: "x500",
    params: QuadParams {
        m: 2.064,
        g: 9.81,
        d: 0.246,
        ixx: 0.0217,
        iyy: 0.0217,
        izz: 0.040,
        b: 8.549e-6,
        kappa: 0.016 * 8.549e-6,
        omega_max: 1000.0,
    },
    actuators: Some(Actuators {
        omega_min: 0.0,
        omega_max: 1000.0,
        motor_tau: 0.0125,
        layout: Layout::X,
    }),
};

/// The names of [`PRESETS`], in order.
pub const NAMES: [&str; PRESETS.len()] = {
    let mut out = [""; PRESETS.len()];
    let mut i = 0;
    while i < PRESETS.len() {
        out[i] = PRESETS[i].name;
        i += 1;
    }
    out
};

/// The preset called `name`.
pub fn preset(name: &str) -> Option<Vehicle> {
    PRESETS.iter().copied().find(|v| v.name == name)
}

/// The preset called `name`, or an error (field `vehicle`) listing the presets: the check of a
/// preset name for every way in (Python, scenario files, the C ABI).
pub fn named(name: &str) -> Result<Vehicle, CoreError> {
    preset(name).ok_or(CoreError::UnknownName {
        field: "vehicle",
        names: &NAMES,
    })
}

impl Vehicle {
    /// Ratio of the rotors' largest thrust to the vehicle's weight (infinite without limits).
    pub fn thrust_to_weight(&self) -> f64 {
        match &self.actuators {
            Some(a) => {
                4.0 * self.params.b * a.omega_max * a.omega_max / (self.params.m * self.params.g)
            }
            None => f64::INFINITY,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn presets_are_valid_and_match_their_sources() {
        for v in PRESETS {
            assert!(v.params.validate().is_ok(), "{}", v.name);
            if let Some(a) = v.actuators {
                assert!(a.validate().is_ok(), "{}", v.name);
                assert_eq!(a.omega_max, v.params.omega_max, "{}", v.name);
            }
            assert_eq!(preset(v.name), Some(v));
        }
        assert_eq!(PAPER.params, QuadParams::default());
        assert!(preset("concorde").is_none());
        assert_eq!(
            NAMES,
            ["paper", "crazyflie", "hummingbird", "px4-sih", "x500"]
        );
        assert_eq!(named("x500"), Ok(X500));
        assert_eq!(
            named("concorde").unwrap_err().to_string(),
            "vehicle must be one of paper, crazyflie, hummingbird, px4-sih, x500"
        );
        // Thrust-to-weight ratios of real-vehicles.md: Crazyflie 1.95, Hummingbird 10,
        // SIH 2.0, x500 1.7.
        for (v, expected) in [
            (CRAZYFLIE, 1.95),
            (HUMMINGBIRD, 10.22),
            (PX4_SIH, 2.04),
            (X500, 1.69),
        ] {
            assert!(
                (v.thrust_to_weight() - expected).abs() < 0.02,
                "{} {}",
                v.name,
                v.thrust_to_weight()
            );
        }
        // The Crazyflie hovers at 72 % of its top speed.
        let hover = Actuators::hover_speed(&CRAZYFLIE.params) / 2500.0;
        assert!((hover - 0.716).abs() < 0.005, "{hover}");
    }
}
