//! The core's error type: every invalid input is reported with the field it concerns and the
//! range it must lie in, so that a binding can raise a precise exception.

use core::fmt;

/// What went wrong when a configuration was checked.
#[derive(Debug, Clone, PartialEq)]
pub enum CoreError {
    /// A number outside its allowed range (or not finite).
    OutOfRange {
        field: &'static str,
        value: f64,
        allowed: &'static str,
    },
    /// A structural problem that [`WrongCount`](Self::WrongCount) and
    /// [`UnknownName`](Self::UnknownName) do not say, whose `reason` goes on the field's
    /// sentence: `"must be at least 1"`, `"needs an IMU: ..."` (shown `field reason`).
    Invalid {
        field: &'static str,
        reason: &'static str,
    },
    /// A field refused by a rule that is a sentence of its own, `why`: `"a GPS-class receiver
    /// measures no attitude: ..."` (shown `field: why`).
    Refused {
        field: &'static str,
        why: &'static str,
    },
    /// A number above a limit that another field sets: `field` must be at most `limit`, the
    /// value of `what` in `unit` (a disturbance's onset and the flight's duration).
    AboveLimit {
        field: &'static str,
        value: f64,
        what: &'static str,
        limit: f64,
        unit: &'static str,
    },
    /// A list of `got` entries where `min..=max` of them (`what`) are needed.
    WrongCount {
        field: &'static str,
        what: &'static str,
        min: usize,
        max: usize,
        got: usize,
    },
    /// A name that is none of `names` (a binding adds the name it was given).
    UnknownName {
        field: &'static str,
        names: &'static [&'static str],
    },
    /// A flight of `periods = round(duration * rate_hz)` control periods, outside `[1, max]`:
    /// the error is the duration's, and says what the count came to.
    PeriodCount {
        duration: f64,
        rate_hz: f64,
        periods: f64,
        max: f64,
    },
    /// A gain too large for the control rate: `gain * h` (or the quantity `what` built from
    /// it) must stay below `limit` for the discrete-time law to be stable at the rate `rate_hz`
    /// of the loop it runs in, named `rate_name` (`rate_hz`, or `outer_rate_hz` for the
    /// position law run slower).
    TooFastForRate {
        field: &'static str,
        what: &'static str,
        product: f64,
        limit: f64,
        rate_name: &'static str,
        rate_hz: f64,
    },
}

impl CoreError {
    /// The field the error is about, e.g. `"params.m"`.
    pub fn field(&self) -> &'static str {
        match self {
            CoreError::OutOfRange { field, .. }
            | CoreError::Invalid { field, .. }
            | CoreError::Refused { field, .. }
            | CoreError::AboveLimit { field, .. }
            | CoreError::WrongCount { field, .. }
            | CoreError::UnknownName { field, .. }
            | CoreError::TooFastForRate { field, .. } => field,
            CoreError::PeriodCount { .. } => "duration",
        }
    }
}

/// A number as a message shows it: in full where that is short (`-0.5`, `1200`), with an
/// exponent where the full form would run to many digits (`-1e200`, `2.5e-9`), so that a
/// message stays one line for any input.
pub(crate) struct Num(pub(crate) f64);

impl fmt::Display for Num {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let size = self.0.abs();
        if size != 0.0 && !(1e-4..1e16).contains(&size) && size.is_finite() {
            write!(f, "{:e}", self.0)
        } else {
            write!(f, "{}", self.0)
        }
    }
}

impl fmt::Display for CoreError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            CoreError::OutOfRange {
                field,
                value,
                allowed,
            } => write!(f, "{field} must be {allowed}, got {}", Num(*value)),
            CoreError::Invalid { field, reason } => write!(f, "{field} {reason}"),
            CoreError::Refused { field, why } => write!(f, "{field}: {why}"),
            CoreError::AboveLimit {
                field,
                value,
                what,
                limit,
                unit,
            } => write!(
                f,
                "{field} must be at most {what} ({} {unit}), got {}",
                Num(*limit),
                Num(*value)
            ),
            CoreError::WrongCount {
                field,
                what,
                min,
                max,
                got,
            } if min == max => write!(f, "{field} must have {min} {what}, got {got}"),
            CoreError::WrongCount {
                field,
                what,
                min,
                max,
                got,
            } => write!(
                f,
                "{field} must have between {min} and {max} {what}, got {got}"
            ),
            CoreError::UnknownName { field, names } => {
                write!(f, "{field} must be one of ")?;
                for (i, name) in names.iter().enumerate() {
                    let sep = if i == 0 { "" } else { ", " };
                    write!(f, "{sep}{name}")?;
                }
                Ok(())
            }
            CoreError::PeriodCount {
                duration,
                rate_hz,
                periods,
                max,
            } => write!(
                f,
                "duration = {} s at rate_hz = {} Hz is {} control periods \
                 (round(duration * rate_hz)); a flight has 1 to {max:.0}",
                Num(*duration),
                Num(*rate_hz),
                Num(crate::math::round(*periods))
            ),
            CoreError::TooFastForRate {
                field,
                what,
                product,
                limit,
                rate_name,
                rate_hz,
            } => write!(
                f,
                "{field} is too large for {rate_name} = {rate_hz}: {what} = {product:.4} must be below \
                 {limit:.4} (lower the gain or raise {rate_name})"
            ),
        }
    }
}

#[cfg(feature = "std")]
impl std::error::Error for CoreError {}

/// Check that `value` is finite and strictly positive.
pub fn positive(field: &'static str, value: f64) -> Result<f64, CoreError> {
    if value.is_finite() && value > 0.0 {
        Ok(value)
    } else {
        Err(CoreError::OutOfRange {
            field,
            value,
            allowed: "finite and > 0",
        })
    }
}

/// Check that `value` is finite and not negative.
pub fn non_negative(field: &'static str, value: f64) -> Result<f64, CoreError> {
    if value.is_finite() && value >= 0.0 {
        Ok(value)
    } else {
        Err(CoreError::OutOfRange {
            field,
            value,
            allowed: "finite and >= 0",
        })
    }
}

/// Check that `value` is finite and not negative; `allowed` says so with the unit
/// (`"finite and >= 0 kg"`).
pub fn non_negative_in(
    field: &'static str,
    value: f64,
    allowed: &'static str,
) -> Result<f64, CoreError> {
    if value.is_finite() && value >= 0.0 {
        Ok(value)
    } else {
        Err(CoreError::OutOfRange {
            field,
            value,
            allowed,
        })
    }
}

/// The field names of a vector's components, `["prefix[0]", "prefix[1]", ...]` (or with
/// channel names, `["noise.sd[x]", ...]`): an error about one component names it, in the
/// `&'static str` that [`CoreError`] holds.
macro_rules! indexed_fields {
    ($prefix:literal; $($index:literal),+ $(,)?) => {
        [$(concat!($prefix, "[", $index, "]")),+]
    };
}
pub(crate) use indexed_fields;

/// Check that `value` is finite.
pub fn finite(field: &'static str, value: f64) -> Result<f64, CoreError> {
    if value.is_finite() {
        Ok(value)
    } else {
        Err(CoreError::OutOfRange {
            field,
            value,
            allowed: "finite",
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn checks_name_the_field() {
        let e = positive("params.m", -1.0).unwrap_err();
        assert_eq!(e.field(), "params.m");
        assert!(positive("x", f64::NAN).is_err());
        assert!(non_negative("x", 0.0).is_ok());
        assert!(finite("x", f64::INFINITY).is_err());
        let e = non_negative_in("payload", -0.5, "finite and >= 0 kg").unwrap_err();
        assert_eq!(
            e.to_string(),
            "payload must be finite and >= 0 kg, got -0.5"
        );
        assert!(non_negative_in("payload", f64::INFINITY, "finite").is_err());
    }

    #[test]
    fn huge_and_tiny_values_are_shown_with_an_exponent() {
        let shown = |v: f64| positive("params.m", v).unwrap_err().to_string();
        assert_eq!(shown(-1e200), "params.m must be finite and > 0, got -1e200");
        assert_eq!(
            shown(-2.5e-9),
            "params.m must be finite and > 0, got -2.5e-9"
        );
        assert_eq!(shown(-0.5), "params.m must be finite and > 0, got -0.5");
        assert_eq!(shown(-1200.0), "params.m must be finite and > 0, got -1200");
        assert_eq!(shown(0.0), "params.m must be finite and > 0, got 0");
        assert_eq!(shown(f64::NAN), "params.m must be finite and > 0, got NaN");
        assert_eq!(
            shown(f64::NEG_INFINITY),
            "params.m must be finite and > 0, got -inf"
        );
        let e = CoreError::PeriodCount {
            duration: 1e30,
            rate_hz: 1000.0,
            periods: 1e33,
            max: 1e9,
        };
        assert!(
            e.to_string()
                .starts_with("duration = 1e30 s at rate_hz = 1000 Hz is 1e33 control periods"),
            "{e}"
        );
    }

    #[test]
    fn messages_say_the_count_the_limit_and_the_names() {
        let e = CoreError::WrongCount {
            field: "trajectory.points",
            what: "points",
            min: 2,
            max: 33,
            got: 1,
        };
        assert_eq!(
            e.to_string(),
            "trajectory.points must have between 2 and 33 points, got 1"
        );
        let e = CoreError::WrongCount {
            field: "trajectory.durations",
            what: "values (one per segment)",
            min: 2,
            max: 2,
            got: 1,
        };
        assert_eq!(
            e.to_string(),
            "trajectory.durations must have 2 values (one per segment), got 1"
        );
        let e = CoreError::AboveLimit {
            field: "disturbances.onset[x]",
            value: 50.0,
            what: "the duration",
            limit: 40.0,
            unit: "s",
        };
        assert_eq!(
            e.to_string(),
            "disturbances.onset[x] must be at most the duration (40 s), got 50"
        );
        let e = CoreError::UnknownName {
            field: "vehicle",
            names: &["paper", "crazyflie"],
        };
        assert_eq!(e.field(), "vehicle");
        assert_eq!(e.to_string(), "vehicle must be one of paper, crazyflie");
    }

    #[test]
    fn indexed_fields_name_each_component() {
        const F: [&str; 3] = indexed_fields!("wind.mean"; 0, 1, 2);
        assert_eq!(F, ["wind.mean[0]", "wind.mean[1]", "wind.mean[2]"]);
        const C: [&str; 2] = indexed_fields!("noise.sd"; "x", "y");
        assert_eq!(C, ["noise.sd[x]", "noise.sd[y]"]);
    }
}
