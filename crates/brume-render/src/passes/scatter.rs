//! The compute scatter pass (and the trivial floor pass that `brume bench` compares it with).
//! Its interface is the frame data, the raster pass's depth and colour, the two output images,
//! the profile webs (profile lights only) and the tables of the method, each bound by name.

use crate::error::Result;
use crate::gpu::interface::{Interface, Slot};
use crate::gpu::program::{Program, GROUP_SIZE};
use crate::methods::{FrameBinding, FrameElement, MethodResource, ResourceData};
use brume_vk::pipeline::{DescriptorLayout, DescriptorSet, Pipeline};
use brume_vk::shader::Stage;
use brume_vk::{vk, Context};
use std::sync::Arc;

/// SPIR-V of the scatter and floor passes.
pub struct ScatterShaders {
    pub scatter: Vec<u32>,
    pub floor: Vec<u32>,
}

impl ScatterShaders {
    pub fn compile(program: &Program) -> Result<ScatterShaders> {
        Ok(ScatterShaders {
            scatter: program.compile("scatter.comp", Stage::Compute)?,
            floor: program.compile("floor.comp", Stage::Compute)?,
        })
    }
}

pub struct ScatterPass {
    interface: Interface,
    set_layout: Arc<DescriptorLayout>,
    pub scatter: Pipeline,
    pub floor: Pipeline,
}

impl ScatterPass {
    /// What the scatter shader reads and writes; `floor.comp` uses `frame`, `depth_image` and
    /// `out_airlight` of the same set. `frame_buffers` are the method's per-frame tables.
    pub fn interface(profiles: bool, light_capacity: usize, resources: &[MethodResource], frame_buffers: &[FrameBinding]) -> Interface {
        let c = vk::ShaderStageFlags::COMPUTE;
        let mut i = Interface::new();
        i.add("frame", Slot::FrameData { lights: light_capacity.max(1) as u32 }, c)
            .add("depth_image", Slot::Sampler2D, c)
            .add("surface_image", Slot::Sampler2D, c)
            .add("out_final", Slot::WriteImage { format: "rgba32f" }, c)
            .add("out_airlight", Slot::WriteImage { format: "rgba32f" }, c);
        if profiles {
            i.add("profile_dir", Slot::ReadBuffer { element: "ProfileEntry" }, c).add(
                "profile_data",
                Slot::ReadBuffer { element: "float" },
                c,
            );
        }
        for r in resources {
            let slot = match r.data {
                ResourceData::Layers { .. } => Slot::Sampler2DArray,
                ResourceData::Floats(_) => Slot::ReadBuffer { element: "float" },
            };
            i.add(r.name, slot, c);
        }
        for b in frame_buffers {
            let element = match b.element {
                FrameElement::Float => "float",
                FrameElement::Vec4 => "vec4",
                FrameElement::Uint => "uint",
                FrameElement::Struct(s) => s,
            };
            let slot = if b.array { Slot::ReadBufferArray { element, count: b.count } } else { Slot::ReadBuffer { element } };
            i.add(b.name, slot, c);
        }
        i
    }

    pub fn new(ctx: &Context, interface: Interface, shaders: &ScatterShaders) -> Result<ScatterPass> {
        let set_layout = interface.layout(ctx)?;
        let scatter = Pipeline::compute(ctx, &shaders.scatter, &set_layout, 0)?;
        let floor = Pipeline::compute(ctx, &shaders.floor, &set_layout, 0)?;
        Ok(ScatterPass { interface, set_layout, scatter, floor })
    }

    pub fn interface_ref(&self) -> &Interface {
        &self.interface
    }

    /// A fresh descriptor set of the pass (the caller writes each binding by name).
    pub fn new_set(&self, ctx: &Context) -> Result<DescriptorSet> {
        Ok(DescriptorSet::new(ctx, &self.set_layout)?)
    }

    pub fn binding(&self, name: &str) -> u32 {
        self.interface.binding(name)
    }

    pub fn dispatch(&self, device: &ash::Device, cb: vk::CommandBuffer, pipeline: &Pipeline, set: &DescriptorSet, extent: vk::Extent2D) {
        pipeline.dispatch(device, cb, set.raw(), [extent.width.div_ceil(GROUP_SIZE), extent.height.div_ceil(GROUP_SIZE), 1]);
    }
}
