//! Massless tracer markers advected by the flow. (Interface placeholder; the fiber work fills it.)
use serde::{Deserialize, Serialize};

#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct TracerSet {}
