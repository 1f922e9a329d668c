//! The 8-wide packet backend (under construction: traces with the scalar reference for now).
use glam::Vec3;

use crate::scalar::{RayCounts, ScalarBackend};
use crate::scene::Scene;

pub struct PacketBackend<'a>(ScalarBackend<'a>);

impl<'a> PacketBackend<'a> {
    pub fn new(scene: &'a Scene) -> Self {
        PacketBackend(ScalarBackend::new(scene))
    }
    pub fn trace_row(&self, row: u32, out: &mut [Vec3]) -> RayCounts {
        self.0.trace_row(row, out)
    }
}

pub fn instruction_set() -> &'static str {
    "pending"
}
