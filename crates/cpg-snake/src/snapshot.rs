//! A simulator state that can be restored: the rapier world, the CPG and the step counter,
//! tagged with the fingerprint of the scene it belongs to.

use crate::SnakeParams;
use crate::cpg::Cpg;
use crate::world::World;

/// The complete simulator state: restoring it reproduces the future bit for bit.
#[derive(Clone)]
pub struct Snapshot {
    pub(crate) world: World,
    pub(crate) cpg: Cpg,
    pub(crate) step: u64,
    pub(crate) contact: bool,
    pub(crate) fingerprint: u64,
    /// The parameters of the simulator it was taken of, to name what differs on a refusal.
    pub(crate) params: SnakeParams,
}

impl std::fmt::Debug for Snapshot {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Snapshot")
            .field("step", &self.step)
            .field("lambda", &self.cpg.lambda())
            .field("contact", &self.contact)
            .finish_non_exhaustive()
    }
}
