//! Fibers: chains of particles joined by stretch and bending springs. (Interface placeholder;
//! the fiber work fills this module.)
use serde::{Deserialize, Serialize};

/// All fibers of a simulation, struct-of-arrays with an offsets array.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct FiberSet {}

impl FiberSet {
    pub fn particle_count(&self) -> usize {
        0
    }
}
