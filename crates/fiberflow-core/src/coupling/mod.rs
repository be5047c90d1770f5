//! Two-way drag coupling between fibers and fluid. (Interface placeholder; the fiber work fills it.)
use serde::{Deserialize, Serialize};

#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct CouplingParams {}
