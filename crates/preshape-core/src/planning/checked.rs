//! A hand and planner parameters that passed their checks, once, where they enter the planner:
//! what the planner's steps take, so that an unchecked configuration cannot reach them.

use crate::config::PlannerParams;
use crate::error::Error;
use crate::hand::HandModel;

/// A checked hand and planner parameters.
#[derive(Debug, Clone, Copy)]
pub struct Checked<'a> {
    hand: &'a HandModel,
    params: &'a PlannerParams,
}

impl<'a> Checked<'a> {
    /// The hand and the parameters, once both pass their checks.
    pub fn new(hand: &'a HandModel, params: &'a PlannerParams) -> Result<Self, Error> {
        hand.validate()?;
        params.validate()?;
        Ok(Checked { hand, params })
    }

    /// The hand.
    pub fn hand(&self) -> &'a HandModel {
        self.hand
    }

    /// The planner parameters.
    pub fn params(&self) -> &'a PlannerParams {
        self.params
    }

    /// The same hand with other parameters derived from these, in range by construction (the
    /// abduction search's coarser sampling: a larger resolution keeps every bound).
    pub(crate) fn with_params<'b>(&self, params: &'b PlannerParams) -> Checked<'b>
    where
        'a: 'b,
    {
        debug_assert!(params.validate().is_ok());
        Checked {
            hand: self.hand,
            params,
        }
    }
}
