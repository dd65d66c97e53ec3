//! The renderer: built once from a scene (device, pipelines, tables, the recorded frame), then
//! asked for any number of frames, each with its own camera and lights. A frame is
//!
//! 1. the raster subpass (fogged surface colour, depth),
//! 2. the compute scatter pass (distance from depth, airlight of every light added),
//! 3. the copy of the layers to host memory.

use crate::camera::CameraBasis;
use crate::error::{Error, Result};
use crate::frame::{FrameImages, PassTimes};
use crate::gpu_frame;
use crate::raster::{self, RasterPass, RasterShaders};
use crate::scatter::{ScatterPass, ScatterShaders};
use crate::scene::{CameraDesc, Medium, PointLight, Scene};
use crate::tables;
use brume_tables::tail::TailLayout;
use brume_vk::query::TimestampPool;
use brume_vk::{vk, Buffer, Context, ContextOptions, Image, MemoryLocation};

#[derive(Clone, Debug)]
pub struct RendererOptions {
    pub context: ContextOptions,
    pub table_layout: TailLayout,
}

impl Default for RendererOptions {
    fn default() -> Self {
        RendererOptions { context: ContextOptions::default(), table_layout: TailLayout::standard() }
    }
}

/// What changes from frame to frame.
#[derive(Clone, Debug)]
pub struct FrameState {
    pub camera: CameraDesc,
    pub lights: Vec<PointLight>,
}

impl FrameState {
    pub fn of_scene(scene: &Scene) -> FrameState {
        FrameState { camera: scene.camera.clone(), lights: scene.lights.clone() }
    }
}

/// Timestamp indices of a frame.
const TS_START: u32 = 0;
const TS_RASTER: u32 = 1;
const TS_SCATTER: u32 = 2;

pub struct Renderer {
    ctx: Context,
    extent: vk::Extent2D,
    medium: Medium,
    light_count: usize,
    frame_data: Buffer,
    colour: Image,
    depth: Image,
    out_final: Image,
    out_airlight: Image,
    table: Image,
    sampler: vk::Sampler,
    raster: RasterPass,
    scatter: ScatterPass,
    readback: [Buffer; 3],
    timestamps: TimestampPool,
    floor_timestamps: TimestampPool,
    frame_cb: vk::CommandBuffer,
    floor_cb: vk::CommandBuffer,
    /// Bytes of table textures on the device.
    pub table_bytes: usize,
}

impl Renderer {
    pub fn new(scene: &Scene, options: &RendererOptions) -> Result<Renderer> {
        // Everything that can fail for reasons other than the device comes first, before any
        // Vulkan object exists.
        let raster_shaders = RasterShaders::compile()?;
        let scatter_shaders = ScatterShaders::compile(&scene.medium, &options.table_layout)?;
        let tail = tables::tail_table(scene.medium.phase, options.table_layout);
        let ctx = Context::new(&options.context)?;
        let extent = vk::Extent2D { width: scene.width, height: scene.height };
        let pixels = (scene.width * scene.height) as u64;
        let attachment = |name, format, usage| Image::new_2d(&ctx, name, extent, format, usage);
        let colour = attachment(
            "surface colour",
            raster::COLOUR_FORMAT,
            vk::ImageUsageFlags::COLOR_ATTACHMENT | vk::ImageUsageFlags::SAMPLED | vk::ImageUsageFlags::TRANSFER_SRC,
        )?;
        let depth =
            attachment("depth", raster::DEPTH_FORMAT, vk::ImageUsageFlags::DEPTH_STENCIL_ATTACHMENT | vk::ImageUsageFlags::SAMPLED)?;
        let storage = vk::ImageUsageFlags::STORAGE | vk::ImageUsageFlags::TRANSFER_SRC;
        let out_final = attachment("final radiance", vk::Format::R32G32B32A32_SFLOAT, storage)?;
        let out_airlight = attachment("airlight", vk::Format::R32G32B32A32_SFLOAT, storage)?;

        let table = tables::upload(&ctx, &tail)?;

        let frame_bytes = (gpu_frame::HEADER_BYTES + gpu_frame::LIGHT_BYTES * scene.lights.len().max(1)) as u64;
        let frame_data = Buffer::new(&ctx, "frame data", frame_bytes, vk::BufferUsageFlags::STORAGE_BUFFER, MemoryLocation::CpuToGpu)?;
        let sampler_info = vk::SamplerCreateInfo::default()
            .mag_filter(vk::Filter::NEAREST)
            .min_filter(vk::Filter::NEAREST)
            .address_mode_u(vk::SamplerAddressMode::CLAMP_TO_EDGE)
            .address_mode_v(vk::SamplerAddressMode::CLAMP_TO_EDGE);
        let sampler = unsafe { ctx.device.create_sampler(&sampler_info, None) }?;

        let raster = RasterPass::new(&ctx, &raster_shaders, &scene.triangles, &colour, &depth, &frame_data)?;
        let scatter = ScatterPass::new(&ctx, &scatter_shaders)?;
        let set = &scatter.set;
        set.write_buffer(&ctx, 0, frame_data.buffer);
        set.write_image(&ctx, 1, depth.view, raster::DEPTH_READ_LAYOUT, sampler);
        set.write_image(&ctx, 2, colour.view, vk::ImageLayout::SHADER_READ_ONLY_OPTIMAL, sampler);
        set.write_image(&ctx, 3, table.view, vk::ImageLayout::SHADER_READ_ONLY_OPTIMAL, sampler);
        set.write_image(&ctx, 4, out_final.view, vk::ImageLayout::GENERAL, vk::Sampler::null());
        set.write_image(&ctx, 5, out_airlight.view, vk::ImageLayout::GENERAL, vk::Sampler::null());

        let readback_buffer = |name| Buffer::new(&ctx, name, pixels * 16, vk::BufferUsageFlags::TRANSFER_DST, MemoryLocation::GpuToCpu);
        let readback = [readback_buffer("final readback")?, readback_buffer("airlight readback")?, readback_buffer("surface readback")?];
        let timestamps = TimestampPool::new(&ctx, 3)?;
        let floor_timestamps = TimestampPool::new(&ctx, 2)?;
        let frame_cb = ctx.allocate_command_buffer()?;
        let floor_cb = ctx.allocate_command_buffer()?;
        let renderer = Renderer {
            ctx,
            extent,
            medium: scene.medium.clone(),
            light_count: scene.lights.len(),
            frame_data,
            colour,
            depth,
            out_final,
            out_airlight,
            table,
            sampler,
            raster,
            scatter,
            readback,
            timestamps,
            floor_timestamps,
            frame_cb,
            floor_cb,
            table_bytes: tail.bytes(),
        };
        renderer.record_frame()?;
        renderer.record_floor()?;
        Ok(renderer)
    }

    pub fn context(&self) -> &Context {
        &self.ctx
    }

    /// Bytes of SPIR-V in the scatter pipeline.
    pub fn scatter_spirv_bytes(&self) -> usize {
        self.scatter.scatter.spirv_bytes
    }

    fn record_frame(&self) -> Result<()> {
        let d = &self.ctx.device;
        let cb = self.frame_cb;
        unsafe { d.begin_command_buffer(cb, &vk::CommandBufferBeginInfo::default()) }?;
        self.timestamps.reset(d, cb);
        self.timestamps.write(d, cb, vk::PipelineStageFlags::TOP_OF_PIPE, TS_START);
        self.raster.record(d, cb, self.extent);
        self.timestamps.write(d, cb, vk::PipelineStageFlags::BOTTOM_OF_PIPE, TS_RASTER);
        for image in [&self.out_final, &self.out_airlight] {
            image.barrier(
                d,
                cb,
                vk::ImageLayout::UNDEFINED,
                vk::ImageLayout::GENERAL,
                vk::AccessFlags::empty(),
                vk::AccessFlags::SHADER_WRITE,
                vk::PipelineStageFlags::TRANSFER,
                vk::PipelineStageFlags::COMPUTE_SHADER,
            );
        }
        self.scatter.dispatch(d, cb, &self.scatter.scatter, self.extent);
        self.timestamps.write(d, cb, vk::PipelineStageFlags::BOTTOM_OF_PIPE, TS_SCATTER);
        for image in [&self.out_final, &self.out_airlight] {
            image.barrier(
                d,
                cb,
                vk::ImageLayout::GENERAL,
                vk::ImageLayout::TRANSFER_SRC_OPTIMAL,
                vk::AccessFlags::SHADER_WRITE,
                vk::AccessFlags::TRANSFER_READ,
                vk::PipelineStageFlags::COMPUTE_SHADER,
                vk::PipelineStageFlags::TRANSFER,
            );
        }
        self.colour.barrier(
            d,
            cb,
            vk::ImageLayout::SHADER_READ_ONLY_OPTIMAL,
            vk::ImageLayout::TRANSFER_SRC_OPTIMAL,
            vk::AccessFlags::empty(),
            vk::AccessFlags::TRANSFER_READ,
            vk::PipelineStageFlags::COMPUTE_SHADER,
            vk::PipelineStageFlags::TRANSFER,
        );
        let sources = [&self.out_final, &self.out_airlight, &self.colour];
        for (image, buffer) in sources.iter().zip(&self.readback) {
            image.copy_to_buffer(d, cb, vk::ImageLayout::TRANSFER_SRC_OPTIMAL, buffer.buffer);
        }
        let to_host =
            vk::MemoryBarrier::default().src_access_mask(vk::AccessFlags::TRANSFER_WRITE).dst_access_mask(vk::AccessFlags::HOST_READ);
        unsafe {
            d.cmd_pipeline_barrier(
                cb,
                vk::PipelineStageFlags::TRANSFER,
                vk::PipelineStageFlags::HOST,
                vk::DependencyFlags::empty(),
                &[to_host],
                &[],
                &[],
            );
            d.end_command_buffer(cb)
        }?;
        Ok(())
    }

    /// The floor pass: after a frame, depth is still readable; it writes the airlight image.
    fn record_floor(&self) -> Result<()> {
        let d = &self.ctx.device;
        let cb = self.floor_cb;
        unsafe { d.begin_command_buffer(cb, &vk::CommandBufferBeginInfo::default()) }?;
        self.floor_timestamps.reset(d, cb);
        self.out_airlight.barrier(
            d,
            cb,
            vk::ImageLayout::UNDEFINED,
            vk::ImageLayout::GENERAL,
            vk::AccessFlags::empty(),
            vk::AccessFlags::SHADER_WRITE,
            vk::PipelineStageFlags::TRANSFER,
            vk::PipelineStageFlags::COMPUTE_SHADER,
        );
        self.floor_timestamps.write(d, cb, vk::PipelineStageFlags::TOP_OF_PIPE, 0);
        self.scatter.dispatch(d, cb, &self.scatter.floor, self.extent);
        self.floor_timestamps.write(d, cb, vk::PipelineStageFlags::BOTTOM_OF_PIPE, 1);
        unsafe { d.end_command_buffer(cb) }?;
        Ok(())
    }

    fn upload_state(&mut self, state: &FrameState) -> Result<()> {
        if state.lights.len() != self.light_count {
            return Err(Error::Other(format!(
                "a frame has {} lights but the renderer was built for {}; build a renderer per light count",
                state.lights.len(),
                self.light_count
            )));
        }
        let camera = CameraBasis::new(&state.camera, self.extent.width, self.extent.height);
        let data = gpu_frame::pack(&camera, &self.medium, &state.lights);
        self.frame_data.write(&data)?;
        Ok(())
    }

    /// Renders one frame and reads it back.
    pub fn render(&mut self, state: &FrameState) -> Result<(FrameImages, PassTimes)> {
        self.upload_state(state)?;
        self.ctx.submit_and_wait(self.frame_cb)?;
        let ts = self.timestamps.read_ns(&self.ctx)?;
        let times = PassTimes { raster_ns: ts[1] - ts[0], scatter_ns: ts[2] - ts[1] };
        let n = (self.extent.width * self.extent.height) as usize;
        let final_rgba: Vec<[f32; 4]> = self.readback[0].read(n)?;
        let air_rgba: Vec<[f32; 4]> = self.readback[1].read(n)?;
        let surface_rgba: Vec<[f32; 4]> = self.readback[2].read(n)?;
        let rgb = |v: &[f32; 4]| [v[0], v[1], v[2]];
        let frame = FrameImages {
            width: self.extent.width,
            height: self.extent.height,
            radiance: final_rgba.iter().map(rgb).collect(),
            surface: surface_rgba.iter().map(rgb).collect(),
            airlight: air_rgba.iter().map(rgb).collect(),
            depth: final_rgba.iter().map(|v| v[3]).collect(),
            edge: None,
        };
        Ok((frame, times))
    }

    /// GPU time of the floor pass (reads depth, writes colour), nanoseconds. Call after a frame.
    pub fn floor_pass_ns(&mut self) -> Result<f64> {
        self.ctx.submit_and_wait(self.floor_cb)?;
        let ts = self.floor_timestamps.read_ns(&self.ctx)?;
        Ok(ts[1] - ts[0])
    }
}

impl Drop for Renderer {
    fn drop(&mut self) {
        let ctx = &self.ctx;
        unsafe {
            let _ = ctx.device.device_wait_idle();
            ctx.device.free_command_buffers(ctx.command_pool, &[self.frame_cb, self.floor_cb]);
        }
        self.timestamps.destroy(ctx);
        self.floor_timestamps.destroy(ctx);
        for b in &mut self.readback {
            b.destroy(ctx);
        }
        self.scatter.destroy(ctx);
        self.raster.destroy(ctx);
        unsafe { ctx.device.destroy_sampler(self.sampler, None) };
        self.frame_data.destroy(ctx);
        for image in [&mut self.colour, &mut self.depth, &mut self.out_final, &mut self.out_airlight, &mut self.table] {
            image.destroy(ctx);
        }
    }
}
