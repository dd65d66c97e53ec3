//! The engine: everything a renderer builds once and never changes, shared by every frame
//! slot (`frames.rs`): the device, the variant, the pipelines, the profile webs, the method's
//! tables and the sampler.
//!
//! Everything that can fail for reasons other than the device (the method's refusal, shader
//! compilation, table baking) comes before the device is made; every Vulkan object frees
//! itself on drop, so a failure at any later step leaks nothing.

use crate::error::{Error, Result};
use crate::gpu::program;
use crate::methods::{Method, MethodInputs};
use crate::passes::raster::{RasterPass, RasterShaders};
use crate::passes::scatter::{ScatterPass, ScatterShaders};
use crate::profiles;
use crate::scene::{LightKind, Medium, ProfileRef, Scene};
use crate::tables::{self, TableSource, Uploaded};
use crate::variant::Variant;
use brume_tables::Phase;
use brume_vk::pipeline::Sampler;
use brume_vk::{vk, Buffer, Context, ContextOptions, MemoryLocation};

#[derive(Clone, Debug)]
pub struct RendererOptions {
    pub context: ContextOptions,
    /// Build only what the scene needs (default); `false` builds the all-features variant.
    pub prune: bool,
    pub method: Method,
    /// Frames that may be on the GPU at once (1 to 4; 2 by default): frame n + 1 is recorded
    /// and submitted while frame n is still running.
    pub frames_in_flight: usize,
    /// Compositor mode: the host gives each frame's surface radiance and distances
    /// ([`crate::renderer::HostFrame`]) in place of brume's raster pass (`docs/compositor.md`).
    pub compositor: bool,
    /// Light culling (`cull.rs`; on by default); `None` evaluates every light at every pixel.
    /// Scenes with fewer than `cull::MIN_LIGHTS` lights are never culled.
    pub cull: Option<crate::cull::CullSettings>,
    /// The most lights a frame may have (at most `MAX_LIGHT_CAPACITY`; `None`: the larger of
    /// `DEFAULT_LIGHT_CAPACITY` and the scene's lights): lights may be added, removed, switched
    /// and dimmed per frame up to it without a rebuild, of the kinds and profiles the scene had
    /// (`docs/culling.md`).
    pub light_capacity: Option<usize>,
    /// The walks one scatter dispatch may list for the walk pass at first (slice tables with
    /// profile lights; `None`: three per pixel, `passes::scatter::walk_item_capacity`). Past it
    /// a pixel's remaining profile lights are walked whole instead (the same bound, slower), and
    /// the list grows for the frame slot's next frames; a small capacity tests that.
    pub walk_items: Option<u64>,
    /// Pixel records for profile lamps fixed to the camera (off by default): a lamp at the same
    /// pose relative to the camera as in the frame before gets, once, a record per pixel of its
    /// ray's airlight, built on the host in the background (seconds per lamp at 320×180 on two
    /// cores; about 16 times that at 1280×720; the slice tables serve it meanwhile, and
    /// `Renderer::wait_for_pixel_records` waits), and is read from it from then on at a
    /// fraction of the slice tables' cost (`methods/slices/records.rs`; docs/method.md, "Pixel
    /// records for lamps fixed to the camera"). Grey media only (the record holds one channel).
    pub pixel_records: bool,
}

pub const DEFAULT_LIGHT_CAPACITY: usize = 256;
/// The lights that fit one uniform buffer of 64 KiB (maxUniformBufferRange on lavapipe and
/// most desktop GPUs; a device with less takes fewer, checked when a renderer is built) after
/// the frame header, 64 bytes each.
pub const MAX_LIGHT_CAPACITY: usize =
    (65536 - std::mem::size_of::<crate::gpu::layout::FrameHeader>()) / std::mem::size_of::<crate::gpu::layout::GpuLight>();

/// The capacity a renderer gets: the one asked for, or the larger of `DEFAULT_LIGHT_CAPACITY`
/// and the scene's lights.
pub fn light_capacity(requested: Option<usize>, scene_lights: usize) -> usize {
    requested.unwrap_or(DEFAULT_LIGHT_CAPACITY.max(scene_lights))
}

impl Default for RendererOptions {
    fn default() -> Self {
        RendererOptions {
            context: ContextOptions::default(),
            prune: true,
            method: Method::default(),
            frames_in_flight: 2,
            compositor: false,
            cull: Some(crate::cull::CullSettings::default()),
            light_capacity: None,
            walk_items: None,
            pixel_records: false,
        }
    }
}

/// The passes a frame records.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Pass {
    Raster,
    /// Compositor mode: the host's surface radiance and distances copied to the device.
    Upload,
    Scatter,
    /// The cell walks the scatter pass listed (slice tables with profile lights), after each of
    /// its dispatches; timed with it.
    Walk,
    Readback,
}

impl Pass {
    pub fn name(self) -> &'static str {
        match self {
            Pass::Raster => "raster",
            Pass::Upload => "upload",
            Pass::Scatter => "scatter",
            Pass::Walk => "walk",
            Pass::Readback => "readback",
        }
    }
}

pub struct Engine {
    pub(crate) ctx: Context,
    pub(crate) extent: vk::Extent2D,
    pub(crate) medium: Medium,
    pub(crate) variant: Variant,
    /// The most lights a frame may have.
    pub(crate) light_capacity: usize,
    pub(crate) profiles: Vec<ProfileRef>,
    /// The names and element types of the method's per-frame tables.
    pub(crate) frame_buffers: Vec<crate::methods::FrameBinding>,
    pub(crate) sampler: Sampler,
    /// The profile directory and webs (profile lights only).
    pub(crate) profile_buffers: Option<(Buffer, Buffer)>,
    /// The method's tables, with the names they are bound by.
    pub(crate) method_tables: Vec<(&'static str, Uploaded)>,
    pub(crate) raster: RasterPass,
    pub(crate) scatter: Option<ScatterPass>,
    /// The walk list's capacity in walks (with a walk pass).
    pub(crate) walk_items: u64,
    /// Bytes of the method's tables on the device.
    pub table_bytes: usize,
    /// Each table and where it came from.
    pub table_sources: Vec<(String, TableSource)>,
}

impl Engine {
    /// The engine, and the method's builder of per-frame tables (which the renderer owns).
    pub fn new(scene: &Scene, options: &RendererOptions) -> Result<(Engine, Option<Box<dyn crate::methods::FrameTables>>)> {
        let capacity = light_capacity(options.light_capacity, scene.lights.len());
        if !(1..=MAX_LIGHT_CAPACITY).contains(&capacity) || scene.lights.len() > capacity {
            return Err(Error::Other(format!(
                "light capacity {capacity} must be 1 to {MAX_LIGHT_CAPACITY} and at least the scene's {} light(s) ({}); \
                 give a larger capacity",
                scene.lights.len(),
                scene.path.display()
            )));
        }
        let mut variant = Variant::for_scene(scene, options.prune);
        variant.method = options.method.clone();
        variant.compositor = options.compositor;
        variant.cull = options.cull.filter(|_| variant.scatter && scene.lights.len() >= crate::cull::MIN_LIGHTS);
        if let (true, Some(why)) = (options.compositor, &variant.no_scatter_reason) {
            return Err(Error::Scene {
                path: scene.path.clone(),
                line: None,
                message: format!(
                    "compositor mode needs the scatter pass, which this scene leaves out because {why}; give the scene fog \
                     (albedo above 0) and at least one light"
                ),
            });
        }
        let method = &variant.method;
        if let Some((i, light)) = scene.lights.iter().enumerate().find(|(_, l)| !method.has_form_for(l.kind())) {
            let others: Vec<String> = crate::methods::FAMILIES
                .iter()
                .map(|f| (f.parse)(None).or_else(|_| (f.parse)(Some("4"))).expect("every family parses a plain or :4 name"))
                .zip(crate::methods::FAMILIES)
                .filter(|(m, _)| m.has_form_for(light.kind()))
                .map(|(_, f)| f.usage.to_string())
                .collect();
            return Err(Error::Other(format!(
                "method {method} has no form for {} lights (light[{i}] of {}): {}; use {}",
                light.kind(),
                scene.path.display(),
                method.imp().describe(light.kind()),
                others.join(", ")
            )));
        }
        let phases: &[Phase] = &variant.phases;
        // Any light of a frame may be a profile light when the scene has them.
        let profile_lights = if variant.has_kind(LightKind::Profile) { capacity } else { 0 };
        let inputs = MethodInputs {
            phases,
            profiles: &scene.profiles,
            kinds: &variant.light_kinds,
            profile_lights,
            pixel_records: options.pixel_records,
        };
        let resources = if variant.scatter { method.imp().resources(&inputs) } else { Vec::new() };
        let frame_tables = if variant.scatter { method.imp().frame_tables(&inputs) } else { None };
        let mut frame_buffers = frame_tables.as_ref().map(|t| t.buffers()).unwrap_or_default();
        if variant.cull.is_some() {
            frame_buffers.push(crate::cull::TILE_LISTS);
        }
        let profiles = variant.has_kind(LightKind::Profile);
        // The profile directory's entries (a uniform array, one per profile the scene loaded).
        let profile_count = if profiles { scene.profiles.len().max(1) } else { 0 };
        let cull_defines = variant.cull.map(|c| crate::cull::defines(&c, scene.width, scene.height)).unwrap_or_default();
        let raster_interface = RasterPass::interface(profile_count, capacity, variant.cull.is_some());
        let mut raster_program = program::plain_program(&variant, &raster_interface);
        raster_program.defines.extend(cull_defines.iter().cloned());
        let raster_shaders = RasterShaders::compile(&raster_program)?;
        let walks = variant.scatter && method.imp().lists_walks(&inputs);
        let pixels = scene.width as u64 * scene.height as u64;
        let walk_items = options
            .walk_items
            .unwrap_or_else(|| crate::passes::scatter::walk_item_capacity(pixels))
            .clamp(1, crate::passes::scatter::MAX_WALK_ITEMS);
        let scatter_parts = if variant.scatter {
            let interface = ScatterPass::interface(profile_count, capacity, &resources, &frame_buffers, walks);
            let mut program = program::scatter_program(&variant, &inputs, &interface);
            program.defines.extend(cull_defines);
            if walks {
                program.defines.extend(crate::passes::scatter::walk_defines());
            }
            let records = method.imp().keeps_pixel_records(&inputs);
            let shaders = ScatterShaders::compile(&program, walks, records)?;
            Some((interface, shaders))
        } else {
            None
        };

        let ctx = Context::new(&options.context)?;
        let extent = vk::Extent2D { width: scene.width, height: scene.height };
        let webs = profiles.then(|| profiles::pack_webs(&scene.profiles));
        let slot_bytes = SLOT_BYTES_PER_PIXEL
            + if options.compositor { COMPOSITOR_BYTES_PER_PIXEL } else { 0 }
            + if walks { crate::passes::scatter::WALK_BYTES_PER_PIXEL } else { 0 };
        let frame_bytes = crate::gpu::frame_data::bytes(capacity);
        if frame_bytes > ctx.limits().max_uniform_buffer_range {
            let fits = crate::gpu::frame_data::lights_fitting(ctx.limits().max_uniform_buffer_range);
            return Err(Error::Other(format!(
                "light capacity {capacity} needs {frame_bytes} bytes of frame data, above this device's uniform buffer limit of \
                 {} bytes (maxUniformBufferRange): give a capacity of at most {fits}",
                ctx.limits().max_uniform_buffer_range
            )));
        }
        check_device_limits(
            scene,
            ctx.limits(),
            slot_bytes * options.frames_in_flight.max(1) as u64,
            webs.as_ref().map(|(_, d)| d.len() * 4).unwrap_or(0),
            profile_count,
            if walks { crate::passes::scatter::WalkList::pixel_bytes(pixels) } else { 0 },
        )?;
        let profile_buffers = if let Some((dir, data)) = webs {
            let mut webs = Buffer::texels(&ctx, "profile webs", (data.len() * 4) as u64, vk::Format::R32_SFLOAT, 4)?;
            webs.write(&data)?;
            let dir_bytes = std::mem::size_of_val(dir.as_slice()) as u64;
            let mut directory =
                Buffer::new(&ctx, "profile directory", dir_bytes, vk::BufferUsageFlags::UNIFORM_BUFFER, MemoryLocation::CpuToGpu)?;
            directory.write(&dir)?;
            Some((directory, webs))
        } else {
            None
        };
        let mut method_tables = Vec::new();
        for r in &resources {
            method_tables.push((r.name, tables::upload(&ctx, r)?));
        }
        let sampler = Sampler::nearest_clamped(&ctx)?;
        let raster = RasterPass::new(&ctx, raster_interface, &raster_shaders, &scene.triangles, extent)?;
        let scatter = match scatter_parts {
            Some((interface, shaders)) => Some(ScatterPass::new(&ctx, interface, &shaders)?),
            None => None,
        };
        let engine = Engine {
            ctx,
            extent,
            medium: scene.medium.clone(),
            light_capacity: capacity,
            profiles: scene.profiles.clone(),
            frame_buffers,
            sampler,
            profile_buffers,
            method_tables,
            raster,
            scatter,
            walk_items,
            table_bytes: resources.iter().map(|r| r.bytes()).sum(),
            table_sources: resources.into_iter().flat_map(|r| r.sources).collect(),
            variant,
        };
        Ok((engine, frame_tables))
    }

    pub fn context(&self) -> &Context {
        &self.ctx
    }

    pub fn variant(&self) -> &Variant {
        &self.variant
    }

    /// The passes a frame records, in order.
    pub fn passes(&self) -> Vec<Pass> {
        let mut p = vec![if self.variant.compositor { Pass::Upload } else { Pass::Raster }];
        if self.scatter.is_some() {
            p.push(Pass::Scatter);
        }
        if self.scatter.as_ref().is_some_and(|s| s.walk.is_some()) {
            p.push(Pass::Walk);
        }
        p.push(Pass::Readback);
        p
    }

    /// Bytes of SPIR-V in the scatter pipeline (0 without one).
    pub fn scatter_spirv_bytes(&self) -> usize {
        self.scatter.as_ref().map(|s| s.scatter.spirv_bytes).unwrap_or(0)
    }
}

/// Bytes per pixel of one frame slot on the device: surface colour and the two scatter outputs
/// (RGBA32F), depth (f32), and up to three RGBA32F readback buffers (`frames.rs`).
const SLOT_BYTES_PER_PIXEL: u64 = 16 + 4 + 16 + 16 + 3 * 16;
/// What compositor mode adds per pixel and slot: the host's surface and distances in upload
/// buffers (RGBA32F, f32) and the distance image (f32).
const COMPOSITOR_BYTES_PER_PIXEL: u64 = 16 + 4 + 4;
/// The largest single allocation per pixel: one RGBA32F image or readback buffer.
const LARGEST_BYTES_PER_PIXEL: u64 = 16;

/// Every device limit a scene can exceed, checked before anything is built, with the key to
/// change and the largest value that fits (issue 15, item 5: past maxStorageBufferRange the
/// webs rendered garbage when validation was off; 16384² failed with "out of memory").
/// `slot_bytes`: bytes per pixel of all frame slots together; `profiles`: the entries of the
/// profile directory (0 without profile lights); `walk_bytes`: the walk list's pixel entries, a
/// storage buffer (0 without a walk pass).
fn check_device_limits(
    scene: &Scene,
    limits: &brume_vk::DeviceLimits,
    slot_bytes: u64,
    web_bytes: usize,
    profiles: usize,
    walk_bytes: u64,
) -> Result<()> {
    let at = |message: String| Error::Scene { path: scene.path.clone(), line: None, message };
    let side = limits.max_image_dimension_2d;
    for (key, n) in [("output.width", scene.width), ("output.height", scene.height)] {
        if n > side {
            return Err(at(format!("{key} = {n} is above this device's largest image side, {side} (maxImageDimension2D)")));
        }
    }
    let pixels = scene.width as u64 * scene.height as u64;
    // The largest size with the scene's aspect ratio whose `per_pixel` bytes fit in `budget`.
    let fitting = |budget: u64, per_pixel: u64| {
        let k = ((budget / per_pixel) as f64 / pixels as f64).sqrt().min(1.0);
        format!("{}×{}", (scene.width as f64 * k).floor() as u64, (scene.height as f64 * k).floor() as u64)
    };
    let mib = |b: u64| b as f64 / (1u64 << 20) as f64;
    let largest = pixels * LARGEST_BYTES_PER_PIXEL;
    if largest > limits.max_allocation_bytes {
        return Err(at(format!(
            "output.width × output.height = {}×{} needs images of {:.0} MiB, above this device's largest allocation of {:.0} MiB \
             (maxMemoryAllocationSize); the largest image of this shape that fits is {}",
            scene.width,
            scene.height,
            mib(largest),
            mib(limits.max_allocation_bytes),
            fitting(limits.max_allocation_bytes, LARGEST_BYTES_PER_PIXEL)
        )));
    }
    let total = pixels * slot_bytes;
    if total > limits.max_heap_bytes {
        return Err(at(format!(
            "output.width × output.height = {}×{} needs {:.0} MiB for its frames in flight, above this device's memory of \
             {:.0} MiB; the largest image of this shape that fits is {}",
            scene.width,
            scene.height,
            mib(total),
            mib(limits.max_heap_bytes),
            fitting(limits.max_heap_bytes, slot_bytes)
        )));
    }
    // The webs are one texel buffer of R32F (`passes::raster`, `passes::scatter`).
    let web_limit = (limits.max_texel_buffer_elements * 4).min(limits.max_allocation_bytes);
    let files = || {
        let sizes: Vec<String> = scene
            .profiles
            .iter()
            .map(|p| {
                format!("{} ({:.1} MiB)", p.path.display(), mib(4 * (p.profile.cd.len() + p.profile.h.len() + p.profile.v.len()) as u64))
            })
            .collect();
        sizes.join(", ")
    };
    let fix = "resample the finest web to fewer angles";
    if let Some(message) = tables::texel_buffer_excess("the profile webs' buffer", web_bytes as u64, web_limit, fix) {
        return Err(at(format!("{message}: {}", files())));
    }
    // The profile directory is a uniform buffer (`passes::raster`, `passes::scatter`).
    let dir_bytes = (profiles * std::mem::size_of::<crate::gpu::layout::ProfileEntry>()) as u64;
    if dir_bytes > limits.max_uniform_buffer_range {
        return Err(at(format!(
            "the scene loads {profiles} profiles, whose directory needs {dir_bytes} bytes, above this device's uniform buffer \
             limit of {} bytes (maxUniformBufferRange): load fewer distinct profile files",
            limits.max_uniform_buffer_range
        )));
    }
    if walk_bytes > limits.max_storage_buffer_range {
        return Err(at(format!(
            "output.width × output.height = {}×{} needs a walk list of {} MiB, above this device's storage buffer limit of {} MiB \
             (maxStorageBufferRange); give a smaller output, or --method cells (which lists no walks)",
            scene.width,
            scene.height,
            walk_bytes >> 20,
            limits.max_storage_buffer_range >> 20
        )));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn scene(width: u32, height: u32) -> Scene {
        let text =
            format!("[output]\nwidth = {width}\nheight = {height}\n[camera]\nposition = [0, 1, 0]\nlook_at = [0, 1, -10]\nvfov_deg = 45\n");
        Scene::parse(std::path::Path::new("limits.toml"), &text).unwrap()
    }

    fn lavapipe() -> brume_vk::DeviceLimits {
        brume_vk::DeviceLimits {
            max_storage_buffer_range: 128 << 20,
            max_uniform_buffer_range: 65536,
            max_texel_buffer_elements: 1 << 27,
            max_image_dimension_2d: 16384,
            max_image_array_layers: 2048,
            max_allocation_bytes: 2 << 30,
            max_heap_bytes: 24 << 30,
            max_compute_work_group_count: [65535; 3],
        }
    }

    /// Issue 15, item 5: every limit a scene can exceed is an error naming it, with what fits.
    #[test]
    fn device_limits_are_checked_with_the_key_and_what_fits() {
        assert!(check_device_limits(&scene(1280, 720), &lavapipe(), 2 * SLOT_BYTES_PER_PIXEL, 1 << 20, 1, 0).is_ok());
        let webs =
            check_device_limits(&scene(64, 64), &lavapipe(), 2 * SLOT_BYTES_PER_PIXEL, (512 << 20) + 4, 1, 0).unwrap_err().to_string();
        assert!(webs.contains("maxTexelBufferElements") && webs.contains("512 MiB"), "{webs}");
        // 2 048 entries of 32 bytes fill lavapipe's 64 KiB of uniform buffer; one more does not.
        assert!(check_device_limits(&scene(64, 64), &lavapipe(), SLOT_BYTES_PER_PIXEL, 1 << 20, 2048, 0).is_ok());
        let dir = check_device_limits(&scene(64, 64), &lavapipe(), SLOT_BYTES_PER_PIXEL, 1 << 20, 2049, 0).unwrap_err().to_string();
        assert!(dir.contains("maxUniformBufferRange") && dir.contains("2049 profiles"), "{dir}");
        let big = check_device_limits(&scene(16384, 16384), &lavapipe(), SLOT_BYTES_PER_PIXEL, 0, 0, 0).unwrap_err().to_string();
        assert!(big.contains("maxMemoryAllocationSize") && big.contains("11585×11585"), "{big}");
        let small_side = brume_vk::DeviceLimits { max_image_dimension_2d: 4096, ..lavapipe() };
        let side = check_device_limits(&scene(8000, 100), &small_side, SLOT_BYTES_PER_PIXEL, 0, 0, 0).unwrap_err().to_string();
        assert!(side.contains("output.width = 8000") && side.contains("maxImageDimension2D"), "{side}");
        let small_heap = brume_vk::DeviceLimits { max_heap_bytes: 1 << 30, ..lavapipe() };
        let heap = check_device_limits(&scene(4096, 4096), &small_heap, 3 * SLOT_BYTES_PER_PIXEL, 0, 0, 0).unwrap_err().to_string();
        assert!(heap.contains("frames in flight") && heap.contains("largest image of this shape"), "{heap}");
        let walks = check_device_limits(&scene(64, 64), &lavapipe(), SLOT_BYTES_PER_PIXEL, 0, 0, (128 << 20) + 4).unwrap_err().to_string();
        assert!(walks.contains("maxStorageBufferRange") && walks.contains("--method cells"), "{walks}");
    }
}
