//! The compute scatter pass (and the trivial floor pass that `brume bench` compares it with).
//! Its interface is the frame data, the raster pass's depth and colour, the two output images,
//! the profile webs (profile lights only) and the tables of the method, each bound by name.

use crate::error::Result;
use crate::gpu::interface::{Interface, Slot};
use crate::gpu::program::{Program, GROUP_SIZE};
use crate::methods::{FrameBinding, MethodResource};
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

/// The most lights one dispatch of the scatter pass evaluates per pixel without culling: more
/// are split into batches of dispatches, each adding its lights' airlight to what the batches
/// before it wrote (`scatter.comp`, `LightBatch`). lavapipe ends every loop of an invocation
/// once all its loops together have run 65 535 iterations, and 142 lights at one pixel (the
/// city, 52 of them profile lamps, some walked) ran past that (docs/culling.md, "The city").
/// A walk is capped at about a thousand pieces (`methods::table::cell_max_pieces`), so 16 lamps
/// that all walk stay within the budget. A culled pass evaluates only its tile's list, in one
/// dispatch.
pub const LIGHTS_PER_DISPATCH: u32 = 16;

/// The push constant of the scatter pass: the lights `[first, end)` of this dispatch.
pub const LIGHT_BATCH_BYTES: u32 = std::mem::size_of::<[u32; 2]>() as u32;

pub struct ScatterPass {
    interface: Interface,
    set_layout: Arc<DescriptorLayout>,
    pub scatter: Pipeline,
    pub floor: Pipeline,
}

impl ScatterPass {
    /// What the scatter shader reads and writes; `floor.comp` uses `frame`, `depth_image` and
    /// `out_airlight` of the same set. `frame_buffers` are the method's per-frame tables.
    /// `profiles`: the scene's profiles (0 without profile lights).
    pub fn interface(profiles: usize, light_capacity: usize, resources: &[MethodResource], frame_buffers: &[FrameBinding]) -> Interface {
        let c = vk::ShaderStageFlags::COMPUTE;
        let mut i = Interface::new();
        i.add("frame", Slot::FrameData { lights: light_capacity.max(1) as u32 }, c)
            .add("depth_image", Slot::Sampler2D, c)
            .add("surface_image", Slot::Sampler2D, c)
            .add("out_final", Slot::WriteImage { format: "rgba32f" }, c)
            // Read back by each light batch after the first (LIGHTS_PER_DISPATCH).
            .add("out_airlight", Slot::Image { format: "rgba32f" }, c);
        if profiles > 0 {
            i.add("profile_dir", Slot::UniformArray { element: "ProfileEntry", count: profiles as u32 }, c).add(
                "profile_data",
                Slot::TexelBuffer { sampler: "samplerBuffer" },
                c,
            );
        }
        for r in resources {
            i.add(r.name, r.data.slot(), c);
        }
        for b in frame_buffers {
            i.add(b.name, Slot::TexelBuffer { sampler: b.element.sampler() }, c);
        }
        i
    }

    pub fn new(ctx: &Context, interface: Interface, shaders: &ScatterShaders) -> Result<ScatterPass> {
        let set_layout = interface.layout(ctx)?;
        let scatter = Pipeline::compute(ctx, &shaders.scatter, &set_layout, LIGHT_BATCH_BYTES)?;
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
        pipeline.dispatch(device, cb, set.raw(), groups(extent));
    }

    /// Records the scatter pass as `batches` dispatches of `LIGHTS_PER_DISPATCH` lights each
    /// (the last one's range runs to the end of the frame's lights, and a range past them adds
    /// nothing, so any count gives the whole sum), each after the one before it has written its
    /// images.
    pub fn dispatch_batches(&self, device: &ash::Device, cb: vk::CommandBuffer, set: &DescriptorSet, extent: vk::Extent2D, batches: u32) {
        let batches = batches.max(1);
        let [x, y, z] = groups(extent);
        self.scatter.bind(device, cb, set.raw());
        for k in 0..batches {
            if k > 0 {
                let written = [vk::MemoryBarrier::default()
                    .src_access_mask(vk::AccessFlags::SHADER_WRITE)
                    .dst_access_mask(vk::AccessFlags::SHADER_READ | vk::AccessFlags::SHADER_WRITE)];
                let compute = vk::PipelineStageFlags::COMPUTE_SHADER;
                unsafe { device.cmd_pipeline_barrier(cb, compute, compute, vk::DependencyFlags::empty(), &written, &[], &[]) };
            }
            let end = if k + 1 == batches { u32::MAX } else { (k + 1) * LIGHTS_PER_DISPATCH };
            let range = [k * LIGHTS_PER_DISPATCH, end];
            unsafe {
                device.cmd_push_constants(cb, self.scatter.layout(), vk::ShaderStageFlags::COMPUTE, 0, bytemuck::cast_slice(&range));
                device.cmd_dispatch(cb, x, y, z);
            }
        }
    }

    /// The dispatches that a frame of `lights` lights needs: one when culled (each pixel walks
    /// its tile's list), else one per `LIGHTS_PER_DISPATCH` lights.
    pub fn batches(culled: bool, lights: usize) -> u32 {
        if culled {
            1
        } else {
            (lights as u32).div_ceil(LIGHTS_PER_DISPATCH).max(1)
        }
    }
}

/// The workgroups that cover an image of `extent`.
fn groups(extent: vk::Extent2D) -> [u32; 3] {
    [extent.width.div_ceil(GROUP_SIZE), extent.height.div_ceil(GROUP_SIZE), 1]
}
