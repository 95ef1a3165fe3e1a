//! The one error every parameter check gives: which parameter, its value, and why it cannot be
//! used. The planner's, the objects', the segmentation's, the simulated camera's and the node's
//! checks all speak it, so a caller (the node, the command line) reports any of them the same way.

/// A parameter that cannot be used.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{}{name} = {value}: {why}", if section.is_empty() { String::new() } else { format!("{section}.") })]
pub struct ParamError {
    /// Its section: `planner`, `objects`, `segmentation`, `camera`; empty for a node's own
    /// top-level parameters.
    pub section: &'static str,
    /// Its name in the section.
    pub name: &'static str,
    /// Its value (an integer or a vector component as a number).
    pub value: f64,
    /// What it must be instead.
    pub why: &'static str,
}

impl ParamError {
    /// `Ok` when `value` is finite and `ok` holds, else the error.
    pub fn check(
        section: &'static str,
        name: &'static str,
        value: f64,
        ok: bool,
        why: &'static str,
    ) -> Result<(), ParamError> {
        if value.is_finite() && ok {
            Ok(())
        } else {
            Err(ParamError {
                section,
                name,
                value,
                why,
            })
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_check_refuses_what_is_out_of_range_or_not_finite() {
        assert!(ParamError::check("planner", "x", 1.0, true, "must be 1").is_ok());
        let e = ParamError::check("planner", "x", 2.0, false, "must be 1").unwrap_err();
        assert_eq!(e.to_string(), "planner.x = 2: must be 1");
        assert!(ParamError::check("objects", "y", f64::NAN, true, "must be finite").is_err());
        let e = ParamError::check("", "max_points", 0.0, false, "must be at least 1").unwrap_err();
        assert_eq!(e.to_string(), "max_points = 0: must be at least 1");
    }
}
