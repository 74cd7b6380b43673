//! Vehicle presets by name. Only the paper's quadrotor so far; real vehicles with their rotors
//! and motors come with the rotor plant.

use crate::params::QuadParams;

/// The rotors' limits and motors of a vehicle. No preset has any yet: every vehicle here has
/// the paper's ideal actuation (`T` and `tau` applied exactly).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Actuators {}

/// A quadrotor: its rigid body and rotor coefficients, and its rotors' limits and motors
/// (`None`: the paper's ideal actuation).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Vehicle {
    pub name: &'static str,
    pub params: QuadParams,
    pub actuators: Option<Actuators>,
}

/// The paper's Table 1 with Luukkonen's rotor coefficients ([`QuadParams::default`]); ideal
/// actuators.
pub fn paper() -> Vehicle {
    Vehicle {
        name: "paper",
        params: QuadParams::default(),
        actuators: None,
    }
}

/// The preset called `name`.
pub fn preset(name: &str) -> Option<Vehicle> {
    [paper()].into_iter().find(|v| v.name == name)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn presets_by_name() {
        let p = preset("paper").unwrap();
        assert_eq!(p.params, QuadParams::default());
        assert!(p.actuators.is_none());
        assert!(preset("Paper").is_none() && preset("").is_none());
    }
}
