//! brume-vk: the Vulkan device layer. Nothing in here knows about fog; nothing here depends on
//! another brume crate.
//!
//! One file per Vulkan concept: [`instance`] (loader, instance, validation messages),
//! [`physical_device`] (listing and choosing devices, their limits), [`device`] (the logical
//! device and allocator every object keeps alive), [`context`] (queue, command pool, one-shot
//! submits), [`command`], [`buffer`], [`image`], [`shader`] (GLSL through shaderc),
//! [`pipeline`] (descriptor sets, pipelines, render passes, samplers), [`external`] (memory
//! shared with another device as a file descriptor), [`query`]
//! (timestamps), [`sync`] (timeline semaphores). Every object destroys itself on drop.

pub mod buffer;
pub mod command;
pub mod context;
pub mod device;
pub mod error;
pub mod external;
pub mod image;
pub mod instance;
pub mod physical_device;
pub mod pipeline;
pub mod query;
pub mod shader;
pub mod sync;

pub use ash::vk;
pub use buffer::Buffer;
pub use command::CommandBuffer;
pub use context::{Context, ContextOptions, Validation};
pub use error::{Error, Result};
pub use gpu_allocator::MemoryLocation;
pub use image::Image;
pub use physical_device::{DeviceInfo, DeviceLimits};
