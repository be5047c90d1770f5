//! Fibers added to or removed from a running simulation between steps: the set changes as a
//! block ([`crate::fibers::edit`]) and the fiber stages' per-particle scratch is resized with it,
//! so the next step sees consistent sizes. The fluid is untouched; an added fiber starts with
//! the velocities it was built with.

use crate::error::SimResult;
use crate::fibers::FiberSet;
use crate::sim::Simulation;

impl Simulation {
    /// Append the fibers of `set` (built for this domain); returns the new fiber count.
    pub fn add_fibers(&mut self, set: FiberSet) -> usize {
        self.state.fibers.append(set);
        self.workspace.fibers.prepare(&self.state.fibers);
        self.state.fibers.fiber_count()
    }

    /// Remove fiber `f` (its particles, pins and drives); later fibers move down by one.
    pub fn remove_fiber(&mut self, f: usize) -> SimResult<()> {
        self.state.fibers.remove_fiber(f)?;
        self.workspace.fibers.prepare(&self.state.fibers);
        Ok(())
    }
}
