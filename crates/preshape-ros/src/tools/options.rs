//! The tools' time options: finite seconds within a bound.

use crate::RosError;

/// The longest wait or run a tool takes: 30 days.
pub const MAX_SECONDS: f64 = 30.0 * 86400.0;

/// A tool option's seconds as a Duration: finite and in [0, MAX_SECONDS], or the reason.
pub(super) fn seconds(
    tool: &'static str,
    option: &'static str,
    value: f64,
) -> Result<std::time::Duration, RosError> {
    if value.is_finite() && (0.0..=MAX_SECONDS).contains(&value) {
        Ok(std::time::Duration::from_secs_f64(value))
    } else {
        Err(RosError::BadValue {
            tool,
            option,
            value,
            why: format!("must be a finite number of seconds in [0, {MAX_SECONDS}]"),
        })
    }
}
