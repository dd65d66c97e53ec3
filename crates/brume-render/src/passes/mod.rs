//! The passes of a frame, each a pipeline built once and recorded into every frame slot.

pub mod raster;
pub mod scatter;
