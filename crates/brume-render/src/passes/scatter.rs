//! The compute scatter pass (and the trivial floor pass that `brume bench` compares it with).
//! Its interface is the frame data, the raster pass's depth and colour, the two output images,
//! the profile webs (profile lights only) and the tables of the method, each bound by name.

use crate::error::Result;
use crate::gpu::interface::{Interface, Slot};
use crate::gpu::program::{Program, GROUP_SIZE};
use crate::methods::{FrameBinding, MethodResource};
use brume_vk::buffer::memory_barrier;
use brume_vk::pipeline::{DescriptorLayout, DescriptorSet, Pipeline};
use brume_vk::shader::Stage;
use brume_vk::{vk, Buffer, Context, MemoryLocation};
use std::sync::Arc;

/// SPIR-V of the scatter and floor passes, and of the walk pass where the method lists its
/// walks (`AirlightMethod::lists_walks`).
pub struct ScatterShaders {
    pub scatter: Vec<u32>,
    pub floor: Vec<u32>,
    pub walk: Option<Vec<u32>>,
    /// The scatter pass for frames whose profile lamps all have pixel records
    /// (`PIXEL_RECORDS_ONLY`: without the slice tables' code, which llvmpipe would run masked).
    pub scatter_records: Option<Vec<u32>>,
}

impl ScatterShaders {
    /// `walks`: whether `program` has the walk list (`walk_defines`); `records`: whether the
    /// method keeps pixel records (`AirlightMethod::keeps_pixel_records`).
    pub fn compile(program: &Program, walks: bool, records: bool) -> Result<ScatterShaders> {
        let scatter_records = if records {
            let mut only = program.clone();
            only.defines.push(("PIXEL_RECORDS_ONLY".into(), "1".into()));
            Some(only.compile("scatter.comp", Stage::Compute)?)
        } else {
            None
        };
        Ok(ScatterShaders {
            scatter: program.compile("scatter.comp", Stage::Compute)?,
            floor: program.compile("floor.comp", Stage::Compute)?,
            walk: if walks { Some(program.compile("walk.comp", Stage::Compute)?) } else { None },
            scatter_records,
        })
    }
}

/// Invocations per group of the walk pass (`walk.comp`), one listed pixel each.
pub const WALK_GROUP: u32 = 64;
/// The most groups in a row of the walk pass's dispatch: the least maxComputeWorkGroupCount that
/// Vulkan allows (more rows follow for more listed pixels).
pub const WALK_MAX_GROUPS: u32 = 65_535;
/// `walk_pixels`' header (`shaders/walk_list.glsl`): the indirect dispatch, the pixels listed,
/// the items taken, padding.
const WALK_HEADER_UINTS: u64 = 8;
/// Per listed pixel: its coordinates, its last item, the light position of an overflow.
const WALK_PIXEL_UINTS: u64 = 3;
/// Bytes of one walk item (light position, theta from, theta to, the item before it).
const WALK_ITEM_BYTES: u64 = 16;

/// The least maxStorageBufferRange that Vulkan allows, which bounds the walk items (the pixel
/// list is checked against the device's own range when the engine is built).
pub const WALK_STORAGE_RANGE: u64 = 1 << 27;

/// The walks a slot's list holds at first for `pixels` pixels: three per pixel (the city asks
/// for 2.6 per pixel at 160×90 and 2.5 at 1280×720, the demo 0.7, the sharp spot at 160×90
/// 0.17, the headlamp pair at 320×180 0.01). Where a dispatch needs more, the pixels past the
/// last walk that fit walk their remaining profile lights whole (`walk_push`: the same bound,
/// slower), and every slot grows its list for its next frame (`Renderer::walk_room`,
/// `FrameSlot::grow_walk_items`).
pub fn walk_item_capacity(pixels: u64) -> u64 {
    (WALK_ITEMS_PER_PIXEL * pixels).clamp(1024, MAX_WALK_ITEMS)
}

/// The walks per pixel a list has room for at first (`walk_item_capacity`).
const WALK_ITEMS_PER_PIXEL: u64 = 3;

/// The most walks a walk list holds: those that fit `WALK_STORAGE_RANGE`.
pub const MAX_WALK_ITEMS: u64 = WALK_STORAGE_RANGE / WALK_ITEM_BYTES;

/// The bytes per pixel of one slot's walk list (at its first capacity).
pub const WALK_BYTES_PER_PIXEL: u64 = 4 * WALK_PIXEL_UINTS + WALK_ITEMS_PER_PIXEL * WALK_ITEM_BYTES;

/// The macro definitions of the walk list (`walk_list.glsl`; its capacity is its buffer's length).
pub fn walk_defines() -> Vec<(String, String)> {
    vec![
        ("WALK_LIST".into(), "1".into()),
        ("WALK_GROUP".into(), format!("{WALK_GROUP}u")),
        ("WALK_MAX_GROUPS".into(), format!("{WALK_MAX_GROUPS}u")),
    ]
}

/// One frame slot's walk list (`shaders/walk_list.glsl`): the listed pixels behind the walk
/// pass's indirect dispatch, and the walks.
pub struct WalkList {
    pub pixels: Buffer,
    pub items: Buffer,
    /// The header of `pixels` after each dispatch's walk pass, one after the other
    /// (`WalkList::counts`).
    pub header: Buffer,
}

/// The most scatter dispatches a frame records (one per `LIGHTS_PER_DISPATCH` lights of the
/// largest light capacity), each with a header copied back.
const MAX_BATCHES: u64 = (crate::engine::MAX_LIGHT_CAPACITY as u64).div_ceil(LIGHTS_PER_DISPATCH as u64) + 1;

impl WalkList {
    /// For `pixels` pixels and `items` walks.
    pub fn new(ctx: &Context, pixels: u64, items: u64) -> Result<WalkList> {
        let usage = vk::BufferUsageFlags::STORAGE_BUFFER
            | vk::BufferUsageFlags::TRANSFER_DST
            | vk::BufferUsageFlags::TRANSFER_SRC
            | vk::BufferUsageFlags::INDIRECT_BUFFER;
        Ok(WalkList {
            pixels: Buffer::new(ctx, "walk list: pixels", WalkList::pixel_bytes(pixels), usage, MemoryLocation::GpuOnly)?,
            items: WalkList::item_buffer(ctx, items)?,
            header: Buffer::new(
                ctx,
                "walk list: header",
                4 * WALK_HEADER_UINTS * MAX_BATCHES,
                vk::BufferUsageFlags::TRANSFER_DST,
                MemoryLocation::GpuToCpu,
            )?,
        })
    }

    /// A buffer of `items` walks (at most `MAX_WALK_ITEMS`).
    pub fn item_buffer(ctx: &Context, items: u64) -> Result<Buffer> {
        let bytes = WALK_ITEM_BYTES * items.clamp(1, MAX_WALK_ITEMS);
        Ok(Buffer::new(ctx, "walk list: items", bytes, vk::BufferUsageFlags::STORAGE_BUFFER, MemoryLocation::GpuOnly)?)
    }

    /// The walks the list holds.
    pub fn capacity(&self) -> u64 {
        self.items.size() / WALK_ITEM_BYTES
    }

    /// Records the copy of the list's header for `counts`, after dispatch `batch`'s walk pass.
    fn copy_header(&self, device: &ash::Device, cb: vk::CommandBuffer, batch: u32) {
        let bytes = 4 * WALK_HEADER_UINTS;
        let region = [vk::BufferCopy { src_offset: 0, dst_offset: bytes * batch as u64, size: bytes }];
        memory_barrier(
            device,
            cb,
            (vk::PipelineStageFlags::COMPUTE_SHADER, vk::AccessFlags::SHADER_WRITE),
            (vk::PipelineStageFlags::TRANSFER, vk::AccessFlags::TRANSFER_READ),
        );
        unsafe { device.cmd_copy_buffer(cb, self.pixels.raw(), self.header.raw(), &region) };
    }

    /// The pixels listed by the slot's last frame, over its `batches` dispatches, and the most
    /// walks one dispatch asked for (past the capacity where the list filled up: those pixels
    /// walked their lights whole).
    pub fn counts(&self, batches: u32) -> Result<(u32, u32)> {
        let n = WALK_HEADER_UINTS as usize;
        let h: Vec<u32> = self.header.read(n * batches.max(1) as usize)?;
        Ok(h.chunks_exact(n).fold((0, 0), |(pixels, items), c| (pixels + c[3], items.max(c[4]))))
    }

    /// Bytes on the device.
    pub fn bytes(&self) -> u64 {
        self.pixels.size() + self.items.size()
    }

    /// The bytes of the pixel list for `pixels` pixels (a storage buffer: at most
    /// maxStorageBufferRange).
    pub fn pixel_bytes(pixels: u64) -> u64 {
        4 * (WALK_HEADER_UINTS + WALK_PIXEL_UINTS * pixels)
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
    /// The walk pass, where the method lists its walks.
    pub walk: Option<Pipeline>,
    /// The scatter pass for frames read wholly from pixel records (`ScatterShaders`).
    pub scatter_records: Option<Pipeline>,
}

impl ScatterPass {
    /// What the scatter shader reads and writes; `floor.comp` uses `frame`, `depth_image` and
    /// `out_airlight` of the same set. `frame_buffers` are the method's per-frame tables.
    /// `profiles`: the scene's profiles (0 without profile lights).
    /// `walks`: with the walk list (`walk_pixels`, `walk_items`).
    pub fn interface(
        profiles: usize,
        light_capacity: usize,
        resources: &[MethodResource],
        frame_buffers: &[FrameBinding],
        walks: bool,
    ) -> Interface {
        let c = vk::ShaderStageFlags::COMPUTE;
        let mut i = Interface::new();
        i.add("frame", Slot::FrameData { lights: light_capacity.max(1) as u32 }, c)
            .add("depth_image", Slot::Sampler2D, c)
            .add("surface_image", Slot::Sampler2D, c)
            // Read back by the walk pass, which adds its walks.
            .add("out_final", if walks { Slot::Image { format: "rgba32f" } } else { Slot::WriteImage { format: "rgba32f" } }, c)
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
        if walks {
            i.add("walk_pixels", Slot::Buffer { element: "uint" }, c).add("walk_items", Slot::Buffer { element: "uvec4" }, c);
        }
        i
    }

    pub fn new(ctx: &Context, interface: Interface, shaders: &ScatterShaders) -> Result<ScatterPass> {
        let set_layout = interface.layout(ctx)?;
        let scatter = Pipeline::compute(ctx, &shaders.scatter, &set_layout, LIGHT_BATCH_BYTES)?;
        let floor = Pipeline::compute(ctx, &shaders.floor, &set_layout, 0)?;
        let walk = match &shaders.walk {
            Some(spirv) => Some(Pipeline::compute(ctx, spirv, &set_layout, LIGHT_BATCH_BYTES)?),
            None => None,
        };
        let scatter_records = match &shaders.scatter_records {
            Some(spirv) => Some(Pipeline::compute(ctx, spirv, &set_layout, LIGHT_BATCH_BYTES)?),
            None => None,
        };
        Ok(ScatterPass { interface, set_layout, scatter, floor, walk, scatter_records })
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
    /// images; with a walk list, each followed by the walk pass over the pixels it listed.
    /// `records_only`: the frame's profile lamps all have pixel records (`scatter_records`).
    #[allow(clippy::too_many_arguments)]
    pub fn dispatch_batches(
        &self,
        device: &ash::Device,
        cb: vk::CommandBuffer,
        set: &DescriptorSet,
        extent: vk::Extent2D,
        batches: u32,
        walks: Option<&WalkList>,
        records_only: bool,
    ) {
        let scatter = if records_only { self.scatter_records.as_ref().unwrap_or(&self.scatter) } else { &self.scatter };
        let batches = batches.max(1);
        let [x, y, z] = groups(extent);
        let compute = vk::PipelineStageFlags::COMPUTE_SHADER;
        let barrier =
            |src_stage, src_access, dst_stage, dst_access| memory_barrier(device, cb, (src_stage, src_access), (dst_stage, dst_access));
        let shader_rw = vk::AccessFlags::SHADER_READ | vk::AccessFlags::SHADER_WRITE;
        let indirect = vk::PipelineStageFlags::DRAW_INDIRECT;
        let walk = self.walk.as_ref().zip(walks);
        for k in 0..batches {
            if k > 0 {
                barrier(compute, vk::AccessFlags::SHADER_WRITE, compute, shader_rw);
            }
            let end = if k + 1 == batches { u32::MAX } else { (k + 1) * LIGHTS_PER_DISPATCH };
            let range = [k * LIGHTS_PER_DISPATCH, end];
            if let Some((_, list)) = walk {
                // An empty list (no groups yet, one row of them), after the walk pass before
                // (or the slot's last frame) and the copy of its header have read it.
                let transfer = vk::PipelineStageFlags::TRANSFER;
                let read = shader_rw | vk::AccessFlags::INDIRECT_COMMAND_READ | vk::AccessFlags::TRANSFER_READ;
                barrier(compute | indirect | transfer, read, transfer, vk::AccessFlags::TRANSFER_WRITE);
                let header = [0u32, 1, 1, 0, 0, 0, 0, 0];
                unsafe { device.cmd_update_buffer(cb, list.pixels.raw(), 0, bytemuck::cast_slice(&header)) };
                barrier(vk::PipelineStageFlags::TRANSFER, vk::AccessFlags::TRANSFER_WRITE, compute, shader_rw);
            }
            scatter.bind(device, cb, set.raw());
            unsafe {
                device.cmd_push_constants(cb, scatter.layout(), vk::ShaderStageFlags::COMPUTE, 0, bytemuck::cast_slice(&range));
                device.cmd_dispatch(cb, x, y, z);
            }
            if let Some((pipeline, list)) = walk {
                barrier(compute, vk::AccessFlags::SHADER_WRITE, compute | indirect, shader_rw | vk::AccessFlags::INDIRECT_COMMAND_READ);
                pipeline.bind(device, cb, set.raw());
                unsafe {
                    device.cmd_push_constants(cb, pipeline.layout(), vk::ShaderStageFlags::COMPUTE, 0, bytemuck::cast_slice(&range));
                    device.cmd_dispatch_indirect(cb, list.pixels.raw(), 0);
                }
                list.copy_header(device, cb, k);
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
