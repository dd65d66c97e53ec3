//! brume-render: the runtime engine. A scene file (TOML, OBJ meshes, IES/EULUMDAT profiles)
//! becomes a [`Renderer`], built once, that renders frame after frame on Vulkan: the raster
//! subpass (fogged surfaces, depth) and the compute scatter pass (the airlight of every light,
//! by the [`Method`] chosen), with frames in flight.
//!
//! It depends on `brume-vk` (the device layer), `brume-tables` (the f64 tables it uploads) and
//! `brume-photometry` (profiles). It must not depend on the offline tools (`brume-reference`:
//! the CPU integrator's renderer, comparison, probe, stability), which check it.
//!
//! - scenes: [`scene`], [`mesh`], [`camera`], [`profiles`];
//! - what a scene compiles to: [`variant`], [`methods`] (one module per airlight method);
//! - the GPU side: [`gpu`] (data layout shared with GLSL, pass interfaces, programs),
//!   [`passes`] (raster, scatter), [`engine`] (built once), [`frames`] (one frame in flight),
//!   [`renderer`] (the ring and its API), [`tables`] and [`table_cache`];
//! - output: [`frame`] (the layers in host memory), [`exr_io`], [`output`] (which paths may be
//!   written, and writing them whole or not at all).

pub mod camera;
pub mod cull;
pub mod engine;
pub mod error;
pub mod exr_io;
pub mod frame;
pub mod frames;
pub mod gpu;
pub mod host_view;
pub mod mesh;
pub mod methods;
pub mod output;
pub mod passes;
pub mod profiles;
pub mod renderer;
pub mod scene;
pub mod shaders;
pub mod shared_frame;
pub mod table_cache;
pub mod tables;
pub mod variant;

pub use engine::{Pass, RendererOptions};
pub use error::{Error, Result};
pub use frame::{FrameImages, PassTimes};
pub use methods::Method;
pub use renderer::{FrameState, FrameTicket, HostFrame, Renderer};
pub use scene::{LightKind, Scene};
pub use variant::Variant;
