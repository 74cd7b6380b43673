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
    /// A structural problem: a wrong count, an unknown name.
    Invalid {
        field: &'static str,
        reason: &'static str,
    },
    /// A gain too large for the control rate: `gain * h` (or the quantity `what` built from
    /// it) must stay below `limit` for the discrete-time law to be stable at `rate_hz`.
    TooFastForRate {
        field: &'static str,
        what: &'static str,
        product: f64,
        limit: f64,
        rate_hz: f64,
    },
}

impl CoreError {
    /// The field the error is about, e.g. `"params.m"`.
    pub fn field(&self) -> &'static str {
        match self {
            CoreError::OutOfRange { field, .. }
            | CoreError::Invalid { field, .. }
            | CoreError::TooFastForRate { field, .. } => field,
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
            } => write!(f, "{field} must be {allowed}, got {value}"),
            CoreError::Invalid { field, reason } => write!(f, "{field}: {reason}"),
            CoreError::TooFastForRate {
                field,
                what,
                product,
                limit,
                rate_hz,
            } => write!(
                f,
                "{field} is too large for rate_hz = {rate_hz}: {what} = {product:.4} must be below {limit:.4} \
                 (lower the gain or raise the control rate)"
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
    }
}
