//! brume-render: scenes, the Vulkan frame (raster subpass + compute scatter pass), EXR output,
//! and the CPU reference renderer that every GPU image is checked against.

pub mod camera;
pub mod compare;
pub mod error;
pub mod exr_io;
pub mod frame;
pub mod gpu_frame;
pub mod mesh;
pub mod method;
pub mod probe;
pub mod profiles;
pub mod raster;
pub mod reference;
pub mod renderer;
pub mod scatter;
pub mod scene;
pub mod shaders;
pub mod stability;
pub mod table_cache;
pub mod tables;
pub mod variant;

pub use error::{Error, Result};
pub use frame::{FrameImages, PassTimes};
pub use method::Method;
pub use renderer::{FrameState, Renderer, RendererOptions};
pub use scene::Scene;
pub use variant::Variant;
