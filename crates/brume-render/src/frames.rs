//! A frame slot: what one frame in flight owns. Its frame data, attachments, output images,
//! framebuffer, descriptor sets, command buffer (recorded once: only the frame data changes
//! between frames), timestamps and readback buffers. The renderer keeps a ring of them.

use crate::camera::CameraBasis;
use crate::engine::Engine;
use crate::error::Result;
use crate::gpu::frame_data;
use crate::passes::raster::{self, DEPTH_READ_LAYOUT};
use crate::shared_frame::SharedFrame;
use brume_vk::buffer::barrier_to_host;
use brume_vk::external::{acquire_from_external, release_to_external};
use brume_vk::pipeline::{DescriptorSet, Framebuffer};
use brume_vk::query::TimestampPool;
use brume_vk::{vk, Buffer, CommandBuffer, Image, MemoryLocation};

/// Timestamp indices of a frame.
pub const TS_START: u32 = 0;
pub const TS_RASTER: u32 = 1;
pub const TS_SCATTER: u32 = 2;
/// After the readback copies.
pub const TS_END: u32 = 3;

/// What one readback buffer holds.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Readout {
    /// RGBA32F: final radiance, distance in alpha (scatter variant).
    Final,
    Airlight,
    /// RGBA32F fogged surface colour.
    Surface,
    /// D32 depth (variant without scatter pass).
    Depth,
}

/// A submitted frame not yet read.
#[derive(Clone, Copy, Debug)]
pub struct Pending {
    pub frame: u64,
    /// The timeline value its submission signals.
    pub timeline_value: u64,
    /// Its camera (depth becomes distance along the ray on the host without a scatter pass).
    pub camera: CameraBasis,
    /// Host time spent building the method's tables for it, nanoseconds.
    pub tables_ns: f64,
    /// Host time spent building its tile lists (culling), nanoseconds.
    pub cull_ns: f64,
}

/// Compositor mode's per-slot part: the host's frame in upload buffers, copied each frame
/// into the distance image and the surface colour image that the scatter pass reads.
pub struct HostUpload {
    /// RGBA32F surface radiance leaving each surface towards the eye, before attenuation.
    pub surface: Buffer,
    /// f32 distance along each pixel's ray, metres (+inf for sky).
    pub distance: Buffer,
    pub distance_image: Image,
}

/// The scatter pass's per-slot part.
pub struct ScatterTargets {
    pub out_final: Image,
    pub out_airlight: Image,
    /// Where the method lists its walks for the walk pass.
    pub walks: Option<crate::passes::scatter::WalkList>,
    pub set: DescriptorSet,
}

pub struct FrameSlot {
    pub frame_data: Buffer,
    /// The method's per-frame tables: per binding of `Engine::frame_buffers`, its texel buffer
    /// (grown as frames need).
    pub frame_tables: Vec<Buffer>,
    /// What each part of each of `frame_tables` was last written with, and at which byte offset.
    frame_table_contents: Vec<Vec<Option<(u64, std::sync::Arc<Vec<u8>>)>>>,
    pub colour: Image,
    pub depth: Image,
    pub framebuffer: Framebuffer,
    pub raster_set: DescriptorSet,
    pub scatter: Option<ScatterTargets>,
    pub host: Option<HostUpload>,
    pub cb: CommandBuffer,
    pub timestamps: TimestampPool,
    pub readback: Vec<(Readout, Buffer)>,
    pub pending: Option<Pending>,
    /// The shared host memory (`Renderer::shared`'s index) the command buffer is recorded
    /// with, if any.
    pub recorded_for: Option<usize>,
    /// The scatter pass's dispatches as recorded (`ScatterPass::batches`: one per
    /// `LIGHTS_PER_DISPATCH` lights without culling); re-recorded when a frame needs another count.
    pub light_batches: u32,
    /// Whether the scatter pass is recorded as its variant for frames read wholly from pixel
    /// records (`ScatterPass::scatter_records`).
    pub records_only: bool,
}

impl FrameSlot {
    pub fn new(engine: &Engine, light_capacity: usize) -> Result<FrameSlot> {
        let ctx = &engine.ctx;
        let extent = engine.extent;
        let pixels = (extent.width * extent.height) as u64;
        let attachment = |name, format, usage| Image::new_2d(ctx, name, extent, format, usage);
        let transfer = vk::ImageUsageFlags::TRANSFER_SRC;
        let compositor = engine.variant.compositor;
        // In compositor mode the host's surface radiance is copied into it.
        let upload = if compositor { vk::ImageUsageFlags::TRANSFER_DST } else { vk::ImageUsageFlags::empty() };
        let colour = attachment(
            "surface colour",
            raster::COLOUR_FORMAT,
            vk::ImageUsageFlags::COLOR_ATTACHMENT | vk::ImageUsageFlags::SAMPLED | transfer | upload,
        )?;
        let host = if compositor {
            let staging = |name, bytes| Buffer::new(ctx, name, bytes, vk::BufferUsageFlags::TRANSFER_SRC, MemoryLocation::CpuToGpu);
            Some(HostUpload {
                surface: staging("host surface", pixels * 16)?,
                distance: staging("host distance", pixels * 4)?,
                distance_image: attachment(
                    "host distance",
                    vk::Format::R32_SFLOAT,
                    vk::ImageUsageFlags::SAMPLED | vk::ImageUsageFlags::TRANSFER_DST,
                )?,
            })
        } else {
            None
        };
        let depth = attachment(
            "depth",
            raster::DEPTH_FORMAT,
            vk::ImageUsageFlags::DEPTH_STENCIL_ATTACHMENT | vk::ImageUsageFlags::SAMPLED | transfer,
        )?;
        let frame_data = Buffer::new(
            ctx,
            "frame data",
            frame_data::bytes(light_capacity),
            vk::BufferUsageFlags::UNIFORM_BUFFER,
            MemoryLocation::CpuToGpu,
        )?;
        let framebuffer = engine.raster.framebuffer(ctx, &colour, &depth)?;
        let mut frame_tables = Vec::new();
        for b in &engine.frame_buffers {
            frame_tables.push(table_buffer(ctx, b, 256)?);
        }
        let profiles = engine.profile_buffers.as_ref().map(|(d, w)| (d, w));
        let raster_set = engine.raster.set(ctx, &frame_data, profiles)?;
        for (b, buffer) in engine.frame_buffers.iter().zip(&frame_tables) {
            if let Some(binding) = engine.raster.binding_of(b.name) {
                raster_set.write_texel_buffer(binding, buffer.view());
            }
        }
        let scatter = match &engine.scatter {
            None => None,
            Some(pass) => {
                let storage = vk::ImageUsageFlags::STORAGE | transfer;
                let out_final = attachment("final radiance", vk::Format::R32G32B32A32_SFLOAT, storage)?;
                let out_airlight = attachment("airlight", vk::Format::R32G32B32A32_SFLOAT, storage)?;
                let set = pass.new_set(ctx)?;
                let sampler = engine.sampler.raw();
                set.write_buffer(pass.binding("frame"), frame_data.raw());
                match &host {
                    Some(h) => set.write_image(
                        pass.binding("depth_image"),
                        h.distance_image.view(),
                        vk::ImageLayout::SHADER_READ_ONLY_OPTIMAL,
                        sampler,
                    ),
                    None => set.write_image(pass.binding("depth_image"), depth.view(), DEPTH_READ_LAYOUT, sampler),
                }
                set.write_image(pass.binding("surface_image"), colour.view(), vk::ImageLayout::SHADER_READ_ONLY_OPTIMAL, sampler);
                set.write_image(pass.binding("out_final"), out_final.view(), vk::ImageLayout::GENERAL, vk::Sampler::null());
                set.write_image(pass.binding("out_airlight"), out_airlight.view(), vk::ImageLayout::GENERAL, vk::Sampler::null());
                if let Some((dir, webs)) = &engine.profile_buffers {
                    set.write_buffer(pass.binding("profile_dir"), dir.raw());
                    set.write_texel_buffer(pass.binding("profile_data"), webs.view());
                }
                for (b, buffer) in engine.frame_buffers.iter().zip(&frame_tables) {
                    set.write_texel_buffer(pass.binding(b.name), buffer.view());
                }
                for (name, table) in &engine.method_tables {
                    table.bind(&set, pass.binding(name), sampler);
                }
                let walks = match pass.walk {
                    Some(_) => {
                        let list = crate::passes::scatter::WalkList::new(ctx, pixels, engine.walk_items)?;
                        set.write_buffer(pass.binding("walk_pixels"), list.pixels.raw());
                        set.write_buffer(pass.binding("walk_items"), list.items.raw());
                        Some(list)
                    }
                    None => None,
                };
                Some(ScatterTargets { out_final, out_airlight, walks, set })
            }
        };
        let layers = engine.variant.layers;
        let readouts: Vec<Readout> = if engine.scatter.is_some() {
            // The host's surface is its own: compositor mode reads no surface layer back.
            [(Readout::Final, true), (Readout::Airlight, layers.airlight), (Readout::Surface, layers.surface && !compositor)]
        } else {
            [(Readout::Surface, true), (Readout::Depth, layers.depth), (Readout::Airlight, false)]
        }
        .into_iter()
        .filter(|(_, on)| *on)
        .map(|(r, _)| r)
        .collect();
        let mut readback = Vec::new();
        for r in readouts {
            let bytes = if r == Readout::Depth { pixels * 4 } else { pixels * 16 };
            readback.push((r, Buffer::new(ctx, "readback", bytes, vk::BufferUsageFlags::TRANSFER_DST, MemoryLocation::GpuToCpu)?));
        }
        let timestamps = TimestampPool::new(ctx, 4)?;
        let cb = ctx.allocate_command_buffer()?;
        let slot = FrameSlot {
            frame_data,
            frame_table_contents: vec![Vec::new(); frame_tables.len()],
            frame_tables,
            colour,
            depth,
            framebuffer,
            raster_set,
            scatter,
            host,
            cb,
            timestamps,
            readback,
            pending: None,
            recorded_for: None,
            light_batches: 1,
            records_only: false,
        };
        slot.record(engine, None)?;
        Ok(slot)
    }

    /// The slot's walk list (`None` without a walk pass).
    pub fn walk_list(&self) -> Option<&crate::passes::scatter::WalkList> {
        self.scatter.as_ref().and_then(|s| s.walks.as_ref())
    }

    /// Replaces the slot's walk list's items with room for `items` walks (a frame asked for
    /// more than it held) and re-records the command buffer; the slot's frame must not be in
    /// flight.
    pub fn grow_walk_items(&mut self, engine: &Engine, items: u64) -> Result<()> {
        let (Some(pass), Some(s)) = (&engine.scatter, &mut self.scatter) else { return Ok(()) };
        let Some(w) = &mut s.walks else { return Ok(()) };
        w.items = crate::passes::scatter::WalkList::item_buffer(&engine.ctx, items)?;
        s.set.write_buffer(pass.binding("walk_items"), w.items.raw());
        self.record(engine, None)?;
        self.recorded_for = None;
        Ok(())
    }

    /// Writes the method's tables of one frame into the slot, growing (and rebinding) a buffer
    /// that is too small; the slot's frame must not be in flight. Re-records the slot's command
    /// buffer when a buffer was replaced (a bound descriptor changed).
    pub fn write_frame_tables(&mut self, engine: &Engine, tables: &[crate::methods::FrameBuffer]) -> Result<()> {
        let mut replaced = false;
        // Each binding's buffer must hold the whole frame's parts before any is written.
        let mut ends = vec![0u64; engine.frame_buffers.len()];
        let mut slots = Vec::with_capacity(tables.len());
        for t in tables {
            let k = engine.frame_buffers.iter().position(|b| b.name == t.name).expect("the method fills its own buffers");
            ends[k] = ends[k].max(t.offset + t.bytes.len() as u64);
            slots.push(k);
        }
        for (t, &k) in tables.iter().zip(&slots) {
            let binding = &engine.frame_buffers[k];
            let end = ends[k];
            let limit = engine.ctx.limits().max_texel_buffer_elements * binding.element.format().1;
            let fix = if t.name.starts_with("pixel_") {
                "leave out --pixel-records (RendererOptions::pixel_records), or render a smaller image or fewer lamps fixed to the camera"
            } else {
                "render fewer profile lamps in view or a smaller image, or with --method cells, which keeps no slice tables"
            };
            if let Some(message) = crate::tables::texel_buffer_excess(&format!("the {} table of a frame", t.name), end, limit, fix) {
                return Err(crate::error::Error::Other(message));
            }
            let contents = &mut self.frame_table_contents[k];
            if contents.len() <= t.index as usize {
                contents.resize(t.index as usize + 1, None);
            }
            let buffer = &mut self.frame_tables[k];
            if buffer.size() < end {
                *buffer = table_buffer(&engine.ctx, binding, (end * 5 / 4).clamp(256, limit))?;
                if let (Some(pass), Some(s)) = (&engine.scatter, &self.scatter) {
                    s.set.write_texel_buffer(pass.binding(t.name), buffer.view());
                }
                if let Some(b) = engine.raster.binding_of(t.name) {
                    self.raster_set.write_texel_buffer(b, buffer.view());
                }
                replaced = true;
                // The new buffer holds none of the parts written to the old one.
                contents.iter_mut().for_each(|c| *c = None);
            }
            if contents[t.index as usize].as_ref().is_some_and(|(at, c)| *at == t.offset && std::sync::Arc::ptr_eq(c, &t.bytes)) {
                continue;
            }
            buffer.write_at(t.offset as usize, t.bytes.as_slice())?;
            contents[t.index as usize] = Some((t.offset, t.bytes.clone()));
        }
        if replaced {
            self.record(engine, None)?;
            self.recorded_for = None;
        }
        Ok(())
    }

    /// Records the slot's frame: raster (or, in compositor mode, the host's upload, or its
    /// shared memory), scatter, copies to the readback buffers (and to the shared output).
    pub fn record(&self, engine: &Engine, shared: Option<&SharedFrame>) -> Result<()> {
        let d = engine.ctx.device();
        let cb = self.cb.raw();
        let family = engine.ctx.queue_family();
        unsafe { d.begin_command_buffer(cb, &vk::CommandBufferBeginInfo::default()) }?;
        self.timestamps.reset(d, cb);
        self.timestamps.write(d, cb, vk::PipelineStageFlags::TOP_OF_PIPE, TS_START);
        match &self.host {
            // The host's writes to the upload buffers are visible to the device at submission.
            Some(h) => {
                let sources = match shared {
                    Some(s) => {
                        for b in [&s.surface, &s.distance, &s.output] {
                            acquire_from_external(d, cb, b.raw(), family, vk::PipelineStageFlags::TRANSFER);
                        }
                        [s.surface.raw(), s.distance.raw()]
                    }
                    None => [h.surface.raw(), h.distance.raw()],
                };
                for (image, buffer) in [(&self.colour, sources[0]), (&h.distance_image, sources[1])] {
                    let dst = vk::ImageLayout::TRANSFER_DST_OPTIMAL;
                    let (transfer, compute) = (vk::PipelineStageFlags::TRANSFER, vk::PipelineStageFlags::COMPUTE_SHADER);
                    // The previous frame's scatter pass read it (and the readback copied from it).
                    image.barrier(
                        d,
                        cb,
                        vk::ImageLayout::UNDEFINED,
                        dst,
                        vk::AccessFlags::empty(),
                        vk::AccessFlags::TRANSFER_WRITE,
                        compute | transfer,
                        transfer,
                    );
                    image.copy_from_buffer(d, cb, dst, buffer);
                    let read = vk::ImageLayout::SHADER_READ_ONLY_OPTIMAL;
                    image.barrier(d, cb, dst, read, vk::AccessFlags::TRANSFER_WRITE, vk::AccessFlags::SHADER_READ, transfer, compute);
                }
                if let Some(s) = shared {
                    for b in [&s.surface, &s.distance] {
                        release_to_external(d, cb, b.raw(), family, vk::PipelineStageFlags::TRANSFER);
                    }
                }
            }
            None => engine.raster.record(d, cb, &self.framebuffer, &self.raster_set, engine.extent),
        }
        self.timestamps.write(d, cb, vk::PipelineStageFlags::BOTTOM_OF_PIPE, TS_RASTER);
        if let (Some(pass), Some(s)) = (&engine.scatter, &self.scatter) {
            for image in [&s.out_final, &s.out_airlight] {
                image.discard_for_compute_writes(d, cb);
            }
            pass.dispatch_batches(d, cb, &s.set, engine.extent, self.light_batches, s.walks.as_ref(), self.records_only);
            for image in [&s.out_final, &s.out_airlight] {
                image.compute_writes_to_transfer_reads(d, cb);
            }
        }
        self.timestamps.write(d, cb, vk::PipelineStageFlags::BOTTOM_OF_PIPE, TS_SCATTER);
        let to_transfer = |image: &Image, from, src_access, src_stage| {
            image.barrier(
                d,
                cb,
                from,
                vk::ImageLayout::TRANSFER_SRC_OPTIMAL,
                src_access,
                vk::AccessFlags::TRANSFER_READ,
                src_stage,
                vk::PipelineStageFlags::TRANSFER,
            )
        };
        let attachment_stages = vk::PipelineStageFlags::COLOR_ATTACHMENT_OUTPUT
            | vk::PipelineStageFlags::LATE_FRAGMENT_TESTS
            | vk::PipelineStageFlags::COMPUTE_SHADER;
        let attachment_writes = vk::AccessFlags::COLOR_ATTACHMENT_WRITE | vk::AccessFlags::DEPTH_STENCIL_ATTACHMENT_WRITE;
        for (readout, buffer) in &self.readback {
            let image = match readout {
                Readout::Final => &self.scatter.as_ref().expect("scatter variant").out_final,
                Readout::Airlight => &self.scatter.as_ref().expect("scatter variant").out_airlight,
                Readout::Surface => {
                    to_transfer(&self.colour, vk::ImageLayout::SHADER_READ_ONLY_OPTIMAL, attachment_writes, attachment_stages);
                    &self.colour
                }
                Readout::Depth => {
                    to_transfer(&self.depth, DEPTH_READ_LAYOUT, attachment_writes, attachment_stages);
                    &self.depth
                }
            };
            image.copy_to_buffer(d, cb, vk::ImageLayout::TRANSFER_SRC_OPTIMAL, buffer.raw());
            if let (Readout::Final, Some(s)) = (readout, shared) {
                image.copy_to_buffer(d, cb, vk::ImageLayout::TRANSFER_SRC_OPTIMAL, s.output.raw());
                release_to_external(d, cb, s.output.raw(), family, vk::PipelineStageFlags::TRANSFER);
            }
        }
        barrier_to_host(d, cb, vk::PipelineStageFlags::TRANSFER, vk::AccessFlags::TRANSFER_WRITE);
        self.timestamps.write(d, cb, vk::PipelineStageFlags::BOTTOM_OF_PIPE, TS_END);
        unsafe { d.end_command_buffer(cb) }?;
        Ok(())
    }
}

/// A texel buffer of `bytes` for a per-frame binding.
fn table_buffer(ctx: &brume_vk::Context, b: &crate::methods::FrameBinding, bytes: u64) -> Result<Buffer> {
    let (format, texel_bytes) = b.element.format();
    Ok(Buffer::texels(ctx, b.name, bytes, format, texel_bytes)?)
}
