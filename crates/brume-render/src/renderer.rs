//! The renderer: built once from a scene (device, pipelines, tables, the recorded frame), then
//! asked for any number of frames, each with its own camera and lights. A frame is
//!
//! 1. the raster subpass (fogged surface colour, depth),
//! 2. the compute scatter pass (distance from depth, airlight of every light added), unless
//!    the scene's [`Variant`] leaves it out (no scattering medium, or no lights),
//! 3. the copy of the requested layers to host memory.

use crate::camera::{CameraBasis, NEAR};
use crate::error::{Error, Result};
use crate::frame::{FrameImages, PassTimes};
use crate::gpu_frame;
use crate::method::Method;
use crate::profiles;
use crate::raster::{self, RasterPass, RasterShaders};
use crate::scatter::{self, ScatterPass, ScatterShaders};
use crate::scene::{CameraDesc, Light, Medium, Scene};
use crate::tables::{self, TableSource};
use crate::variant::Variant;
use brume_tables::great_circle::CircleLayout;
use brume_tables::vec3::norm;
use brume_tables::Phase;
use brume_vk::buffer::barrier_to_host;
use brume_vk::query::TimestampPool;
use brume_vk::{vk, Buffer, Context, ContextOptions, Image, MemoryLocation};

#[derive(Clone, Debug)]
pub struct RendererOptions {
    pub context: ContextOptions,
    /// Build only what the scene needs (default); `false` builds the all-features variant.
    pub prune: bool,
    pub method: Method,
}

impl Default for RendererOptions {
    fn default() -> Self {
        RendererOptions { context: ContextOptions::default(), prune: true, method: Method::default() }
    }
}

/// What changes from frame to frame.
#[derive(Clone, Debug)]
pub struct FrameState {
    pub camera: CameraDesc,
    pub lights: Vec<Light>,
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

/// What one readback buffer holds.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Readout {
    /// RGBA32F: final radiance, distance in alpha (scatter variant).
    Final,
    Airlight,
    /// RGBA32F fogged surface colour.
    Surface,
    /// D32 depth (variant without scatter pass).
    Depth,
}

/// The scatter pass and what only it uses.
struct ScatterParts {
    out_final: Image,
    out_airlight: Image,
    table: Option<Image>,
    pass: ScatterPass,
    floor_cb: vk::CommandBuffer,
    floor_timestamps: TimestampPool,
}

pub struct Renderer {
    ctx: Context,
    extent: vk::Extent2D,
    medium: Medium,
    variant: Variant,
    /// Kind and profile of each light, which every frame must keep.
    lights: Vec<(&'static str, Option<usize>)>,
    profile_webs: Option<Buffer>,
    circle_tables: Option<Buffer>,
    /// Each profile's great-circle table and where it came from.
    pub circle_sources: Vec<(String, TableSource)>,
    frame_data: Buffer,
    colour: Image,
    depth: Image,
    sampler: vk::Sampler,
    raster: RasterPass,
    scatter: Option<ScatterParts>,
    readback: Vec<(Readout, Buffer)>,
    passes: Vec<&'static str>,
    timestamps: TimestampPool,
    frame_cb: vk::CommandBuffer,
    /// Bytes of table textures on the device.
    pub table_bytes: usize,
    /// Each table the variant uses and where it came from.
    pub table_sources: Vec<(Phase, TableSource)>,
}

impl Renderer {
    pub fn new(scene: &Scene, options: &RendererOptions) -> Result<Renderer> {
        let mut variant = Variant::for_scene(scene, options.prune);
        variant.method = options.method;
        // Everything that can fail for reasons other than the device comes first, before any
        // Vulkan object exists.
        if let (Method::Paper { .. }, Some(i)) = (variant.method, scene.lights.iter().position(|l| l.kind() == "profile")) {
            return Err(Error::Other(format!(
                "method {} has no form for profile lights (light[{i}] of {}): the paper's polynomial needs moments of I that \
                 brume does not tabulate (docs/method.md); use table, quad:N, march:N or dn",
                variant.method,
                scene.path.display()
            )));
        }
        let raster_shaders = RasterShaders::compile(&variant)?;
        let method_tables = if variant.scatter { tables::for_method(&variant.method, &variant.phases) } else { None };
        let layout = method_tables.as_ref().and_then(|t| t.layout);
        let scatter_shaders = if variant.scatter { Some(ScatterShaders::compile(&variant, layout.as_ref())?) } else { None };
        let ctx = Context::new(&options.context)?;
        let extent = vk::Extent2D { width: scene.width, height: scene.height };
        let pixels = (scene.width * scene.height) as u64;
        let attachment = |name, format, usage| Image::new_2d(&ctx, name, extent, format, usage);
        let transfer = vk::ImageUsageFlags::TRANSFER_SRC;
        let colour = attachment(
            "surface colour",
            raster::COLOUR_FORMAT,
            vk::ImageUsageFlags::COLOR_ATTACHMENT | vk::ImageUsageFlags::SAMPLED | transfer,
        )?;
        let depth = attachment(
            "depth",
            raster::DEPTH_FORMAT,
            vk::ImageUsageFlags::DEPTH_STENCIL_ATTACHMENT | vk::ImageUsageFlags::SAMPLED | transfer,
        )?;
        let frame_bytes = (gpu_frame::HEADER_BYTES + gpu_frame::LIGHT_BYTES * scene.lights.len().max(1)) as u64;
        let frame_data = Buffer::new(&ctx, "frame data", frame_bytes, vk::BufferUsageFlags::STORAGE_BUFFER, MemoryLocation::CpuToGpu)?;
        let storage = |name: &str, values: &[f32]| -> Result<Buffer> {
            let mut b = Buffer::new(&ctx, name, (values.len() * 4) as u64, vk::BufferUsageFlags::STORAGE_BUFFER, MemoryLocation::CpuToGpu)?;
            b.write(values)?;
            Ok(b)
        };
        let profile_webs =
            if variant.has_kind("profile") { Some(storage("profile webs", &profiles::pack_webs(&scene.profiles))?) } else { None };
        let (circle_tables, circle_sources) = if variant.uses_circle_tables() {
            let (values, sources) = profiles::circle_tables(&scene.profiles, CircleLayout::DEFAULT);
            (Some(storage("great-circle tables", &values)?), sources)
        } else {
            (None, Vec::new())
        };
        let sampler_info = vk::SamplerCreateInfo::default()
            .mag_filter(vk::Filter::NEAREST)
            .min_filter(vk::Filter::NEAREST)
            .address_mode_u(vk::SamplerAddressMode::CLAMP_TO_EDGE)
            .address_mode_v(vk::SamplerAddressMode::CLAMP_TO_EDGE);
        let sampler = unsafe { ctx.device.create_sampler(&sampler_info, None) }?;
        let raster = RasterPass::new(&ctx, &raster_shaders, &scene.triangles, &colour, &depth, &frame_data, profile_webs.as_ref())?;

        let mut passes = vec!["raster"];
        let scatter = match &scatter_shaders {
            None => None,
            Some(shaders) => {
                let storage = vk::ImageUsageFlags::STORAGE | transfer;
                let out_final = attachment("final radiance", vk::Format::R32G32B32A32_SFLOAT, storage)?;
                let out_airlight = attachment("airlight", vk::Format::R32G32B32A32_SFLOAT, storage)?;
                let table = match &method_tables {
                    Some(t) => Some(t.upload(&ctx)?),
                    None => None,
                };
                let pass = ScatterPass::new(&ctx, shaders, &variant, table.is_some())?;
                let set = &pass.set;
                set.write_buffer(&ctx, 0, frame_data.buffer);
                set.write_image(&ctx, 1, depth.view, raster::DEPTH_READ_LAYOUT, sampler);
                set.write_image(&ctx, 2, colour.view, vk::ImageLayout::SHADER_READ_ONLY_OPTIMAL, sampler);
                if let Some(table) = &table {
                    set.write_image(&ctx, scatter::TABLE_BINDING, table.view, vk::ImageLayout::SHADER_READ_ONLY_OPTIMAL, sampler);
                }
                if let Some(webs) = &profile_webs {
                    set.write_buffer(&ctx, scatter::PROFILE_BINDING, webs.buffer);
                }
                if let Some(circles) = &circle_tables {
                    set.write_buffer(&ctx, scatter::CIRCLE_BINDING, circles.buffer);
                }
                set.write_image(&ctx, 4, out_final.view, vk::ImageLayout::GENERAL, vk::Sampler::null());
                set.write_image(&ctx, 5, out_airlight.view, vk::ImageLayout::GENERAL, vk::Sampler::null());
                passes.push("scatter");
                let floor_cb = ctx.allocate_command_buffer()?;
                let floor_timestamps = TimestampPool::new(&ctx, 2)?;
                Some(ScatterParts { out_final, out_airlight, table, pass, floor_cb, floor_timestamps })
            }
        };

        let layers = variant.layers;
        let readouts: Vec<Readout> = if variant.scatter {
            [(Readout::Final, true), (Readout::Airlight, layers.airlight), (Readout::Surface, layers.surface)]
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
            readback.push((r, Buffer::new(&ctx, "readback", bytes, vk::BufferUsageFlags::TRANSFER_DST, MemoryLocation::GpuToCpu)?));
        }
        passes.push("readback");
        let timestamps = TimestampPool::new(&ctx, 3)?;
        let frame_cb = ctx.allocate_command_buffer()?;
        let table_bytes =
            method_tables.as_ref().map(|t| t.bytes()).unwrap_or(0) + circle_tables.as_ref().map(|b| b.size as usize).unwrap_or(0);
        let table_sources = method_tables.map(|t| t.sources).unwrap_or_default();
        let renderer = Renderer {
            ctx,
            extent,
            medium: scene.medium.clone(),
            variant,
            lights: scene.lights.iter().map(|l| l.emitter_key()).collect(),
            profile_webs,
            circle_tables,
            circle_sources,
            frame_data,
            colour,
            depth,
            sampler,
            raster,
            scatter,
            readback,
            passes,
            timestamps,
            frame_cb,
            table_bytes,
            table_sources,
        };
        renderer.record_frame()?;
        if let Some(s) = &renderer.scatter {
            renderer.record_floor(s)?;
        }
        Ok(renderer)
    }

    pub fn context(&self) -> &Context {
        &self.ctx
    }

    pub fn variant(&self) -> &Variant {
        &self.variant
    }

    /// The passes a frame records, in order.
    pub fn passes(&self) -> &[&'static str] {
        &self.passes
    }

    /// Bytes of SPIR-V in the scatter pipeline (0 without one).
    pub fn scatter_spirv_bytes(&self) -> usize {
        self.scatter.as_ref().map(|s| s.pass.scatter.spirv_bytes).unwrap_or(0)
    }

    fn record_frame(&self) -> Result<()> {
        let d = &self.ctx.device;
        let cb = self.frame_cb;
        unsafe { d.begin_command_buffer(cb, &vk::CommandBufferBeginInfo::default()) }?;
        self.timestamps.reset(d, cb);
        self.timestamps.write(d, cb, vk::PipelineStageFlags::TOP_OF_PIPE, TS_START);
        self.raster.record(d, cb, self.extent);
        self.timestamps.write(d, cb, vk::PipelineStageFlags::BOTTOM_OF_PIPE, TS_RASTER);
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
        if let Some(s) = &self.scatter {
            for image in [&s.out_final, &s.out_airlight] {
                image.discard_for_compute_writes(d, cb);
            }
            s.pass.dispatch(d, cb, &s.pass.scatter, self.extent);
            for image in [&s.out_final, &s.out_airlight] {
                to_transfer(image, vk::ImageLayout::GENERAL, vk::AccessFlags::SHADER_WRITE, vk::PipelineStageFlags::COMPUTE_SHADER);
            }
        }
        self.timestamps.write(d, cb, vk::PipelineStageFlags::BOTTOM_OF_PIPE, TS_SCATTER);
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
                    to_transfer(&self.depth, raster::DEPTH_READ_LAYOUT, attachment_writes, attachment_stages);
                    &self.depth
                }
            };
            image.copy_to_buffer(d, cb, vk::ImageLayout::TRANSFER_SRC_OPTIMAL, buffer.buffer);
        }
        barrier_to_host(d, cb, vk::PipelineStageFlags::TRANSFER, vk::AccessFlags::TRANSFER_WRITE);
        unsafe { d.end_command_buffer(cb) }?;
        Ok(())
    }

    /// The floor pass: after a frame, depth is still readable; it writes the airlight image.
    fn record_floor(&self, s: &ScatterParts) -> Result<()> {
        let d = &self.ctx.device;
        let cb = s.floor_cb;
        unsafe { d.begin_command_buffer(cb, &vk::CommandBufferBeginInfo::default()) }?;
        s.floor_timestamps.reset(d, cb);
        s.out_airlight.discard_for_compute_writes(d, cb);
        s.floor_timestamps.write(d, cb, vk::PipelineStageFlags::TOP_OF_PIPE, 0);
        s.pass.dispatch(d, cb, &s.pass.floor, self.extent);
        s.floor_timestamps.write(d, cb, vk::PipelineStageFlags::BOTTOM_OF_PIPE, 1);
        unsafe { d.end_command_buffer(cb) }?;
        Ok(())
    }

    /// Renders one frame and reads back the layers the scene asks for.
    pub fn render(&mut self, state: &FrameState) -> Result<(FrameImages, PassTimes)> {
        if state.lights.len() != self.lights.len() {
            return Err(Error::Other(format!(
                "a frame has {} lights but the renderer was built for {}; build a renderer per light count",
                state.lights.len(),
                self.lights.len()
            )));
        }
        if let Some(i) = (0..self.lights.len()).find(|&i| state.lights[i].emitter_key() != self.lights[i]) {
            return Err(Error::Other(format!(
                "light[{i}] of the frame is a {} light with profile {:?}, but the renderer was built for a {} light with profile {:?}; \
                 a frame may move lights, not change their kind or profile",
                state.lights[i].kind(),
                state.lights[i].emitter_key().1,
                self.lights[i].0,
                self.lights[i].1
            )));
        }
        let camera = CameraBasis::new(&state.camera, self.extent.width, self.extent.height);
        self.frame_data.write(&gpu_frame::pack(&camera, &self.medium, self.variant.phase_layer, &state.lights))?;
        self.ctx.submit_and_wait(self.frame_cb)?;
        let ts = self.timestamps.read_ns(&self.ctx)?;
        let times = PassTimes { raster_ns: ts[1] - ts[0], scatter_ns: ts[2] - ts[1] };
        let n = (self.extent.width * self.extent.height) as usize;
        let layers = self.variant.layers;
        let mut frame = FrameImages { width: self.extent.width, height: self.extent.height, ..Default::default() };
        let rgb = |v: &[f32; 4]| [v[0], v[1], v[2]];
        for (readout, buffer) in &self.readback {
            match readout {
                Readout::Final => {
                    let v: Vec<[f32; 4]> = buffer.read(n)?;
                    frame.radiance = v.iter().map(rgb).collect();
                    if layers.depth {
                        frame.depth = v.iter().map(|p| p[3]).collect();
                    }
                }
                Readout::Airlight => frame.airlight = buffer.read::<[f32; 4]>(n)?.iter().map(rgb).collect(),
                Readout::Surface => frame.surface = buffer.read::<[f32; 4]>(n)?.iter().map(rgb).collect(),
                Readout::Depth => {
                    // Infinite reversed-z: view distance = NEAR / depth; 0 is the sky.
                    let z: Vec<f32> = buffer.read(n)?;
                    let w = self.extent.width;
                    frame.depth =
                        z.iter()
                            .enumerate()
                            .map(|(k, &z)| {
                                if z > 0.0 {
                                    (NEAR / z as f64 * norm(camera.ray(k as u32 % w, k as u32 / w))) as f32
                                } else {
                                    f32::INFINITY
                                }
                            })
                            .collect();
                }
            }
        }
        if self.scatter.is_none() {
            // No scattering: the fogged surface is the whole image and the airlight is zero.
            frame.radiance = frame.surface.clone();
            if !layers.surface {
                frame.surface.clear();
            }
            if layers.airlight {
                frame.airlight = vec![[0.0; 3]; n];
            }
        }
        Ok((frame, times))
    }

    /// GPU time of the floor pass (reads depth, writes colour), nanoseconds, after a frame;
    /// `None` for a variant without a scatter pass.
    pub fn floor_pass_ns(&mut self) -> Result<Option<f64>> {
        let Some(s) = &self.scatter else { return Ok(None) };
        self.ctx.submit_and_wait(s.floor_cb)?;
        let ts = s.floor_timestamps.read_ns(&self.ctx)?;
        Ok(Some(ts[1] - ts[0]))
    }
}

impl Drop for Renderer {
    fn drop(&mut self) {
        let ctx = &self.ctx;
        unsafe {
            let _ = ctx.device.device_wait_idle();
            ctx.device.free_command_buffers(ctx.command_pool, &[self.frame_cb]);
        }
        self.timestamps.destroy(ctx);
        for (_, b) in &mut self.readback {
            b.destroy(ctx);
        }
        if let Some(s) = &mut self.scatter {
            unsafe { ctx.device.free_command_buffers(ctx.command_pool, &[s.floor_cb]) };
            s.floor_timestamps.destroy(ctx);
            s.pass.destroy(ctx);
            for image in [Some(&mut s.out_final), Some(&mut s.out_airlight), s.table.as_mut()].into_iter().flatten() {
                image.destroy(ctx);
            }
        }
        self.raster.destroy(ctx);
        unsafe { ctx.device.destroy_sampler(self.sampler, None) };
        self.frame_data.destroy(ctx);
        for b in [self.profile_webs.as_mut(), self.circle_tables.as_mut()].into_iter().flatten() {
            b.destroy(ctx);
        }
        self.colour.destroy(ctx);
        self.depth.destroy(ctx);
    }
}
