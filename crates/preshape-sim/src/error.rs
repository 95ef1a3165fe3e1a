//! The simulators' one error type.

use preshape_core::ParamError;

/// Why a scene, a sensor or a file of the simulators cannot be used.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SimError {
    /// A mesh or PCD file that cannot be read, or holds what no scene can use.
    #[error("{0}")]
    File(String),
    /// A simulated sensor's parameter out of its range.
    #[error("{0}")]
    Param(#[from] ParamError),
}
