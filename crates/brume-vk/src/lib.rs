//! brume-vk: the Vulkan device layer. Nothing in here knows about fog.
//!
//! One file per Vulkan concept: [`instance`] (loader, instance, validation messages),
//! [`physical_device`] (listing and choosing devices), [`context`] (logical device, queue,
//! allocator, one-shot submits), [`buffer`], [`image`], [`shader`] (GLSL through shaderc),
//! [`pipeline`], [`query`] (timestamps).

pub mod buffer;
pub mod context;
pub mod error;
pub mod image;
pub mod instance;
pub mod physical_device;
pub mod pipeline;
pub mod query;
pub mod shader;

pub use ash::vk;
pub use buffer::Buffer;
pub use context::{Context, ContextOptions, Validation};
pub use error::{Error, Result};
pub use gpu_allocator::MemoryLocation;
pub use image::Image;
pub use physical_device::DeviceInfo;
