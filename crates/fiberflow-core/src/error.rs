//! Errors raised by the simulation: bad parameters, and runs that stop being finite.
use std::fmt;

#[derive(Clone, Debug, PartialEq)]
/// Why a simulation call failed.
pub enum SimError {
    /// A parameter is out of range; the message names it.
    InvalidParameter(String),
    /// A stage produced NaN/Inf or a blow-up.
    Diverged {
        /// The stage that failed (its timer name).
        stage: &'static str,
        /// The step it failed in.
        step: u64,
        /// What went wrong, in one line.
        detail: String,
    },
    /// A time step above a method's stability limit.
    UnstableTimeStep(String),
}

impl fmt::Display for SimError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            SimError::InvalidParameter(m) => write!(f, "{m}"),
            SimError::Diverged { stage, step, detail } => {
                write!(f, "simulation diverged in stage '{stage}' at step {step}: {detail}")
            }
            SimError::UnstableTimeStep(m) => write!(f, "{m}"),
        }
    }
}

impl SimError {
    /// The error with `step` as the step of a [`SimError::Diverged`] (a stage reports its
    /// divergence without knowing the step; the step loop fills it in).
    pub fn at_step(self, step: u64) -> Self {
        match self {
            SimError::Diverged { stage, detail, .. } => SimError::Diverged { stage, step, detail },
            other => other,
        }
    }
}

impl std::error::Error for SimError {}

/// The result of a simulation call.
pub type SimResult<T> = Result<T, SimError>;

/// Shorthand for an [`SimError::InvalidParameter`].
pub fn invalid<T>(msg: impl Into<String>) -> SimResult<T> {
    Err(SimError::InvalidParameter(msg.into()))
}
