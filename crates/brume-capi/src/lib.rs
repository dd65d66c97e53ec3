//! brume's C ABI (`include/brume.h`): a renderer opened from a scene file, its camera, lights and
//! fog set per frame without a rebuild, and frames rendered into the host's buffer.
//!
//! Every entry point catches panics (nothing unwinds into C), returns an `int32_t` code (0 is
//! success, see `BRUME_*` in the header) and, on failure, sets a thread-local message that
//! `brume_last_error` returns, naming the bad argument. A failed call leaves the renderer as it
//! was. Handles are opaque; one renderer per thread, or external synchronisation.

use brume_render::camera::CameraBasis;
use brume_render::host_view::{camera_from_matrices, DepthProjection, DepthRange};
use brume_render::renderer::SharedId;
use brume_render::scene::{extinction_of_visibility, view_problem, Emitter, Light, ViewProblem, MAX_COORDINATE, MIN_VISIBILITY_M};
use brume_render::shared_frame::HostMemory;
use brume_render::{FrameImages, FrameState, FrameTicket, HostFrame, Renderer, RendererOptions, Scene};
use brume_tables::vec3::unit;
use brume_vk::external::MemoryFd;
use std::cell::RefCell;
use std::ffi::{c_char, CStr, CString};

pub const BRUME_OK: i32 = 0;
/// A NULL pointer, a value out of range, a buffer too small.
pub const BRUME_INVALID_ARGUMENT: i32 = 1;
/// The scene, the device or the frame failed (the message says why).
pub const BRUME_FAILED: i32 = 2;
/// A bug inside brume (a caught panic).
pub const BRUME_INTERNAL: i32 = 3;

thread_local! {
    static LAST_ERROR: RefCell<CString> = RefCell::new(CString::default());
}

fn set_error(message: String) {
    let c = CString::new(message.replace('\0', " ")).unwrap_or_default();
    LAST_ERROR.with(|e| *e.borrow_mut() = c);
}

/// An error code with its message.
struct Fail(i32, String);

fn invalid(message: impl Into<String>) -> Fail {
    Fail(BRUME_INVALID_ARGUMENT, message.into())
}

/// Runs `f`, catching panics; sets the thread's message on failure.
fn guard(f: impl FnOnce() -> Result<(), Fail>) -> i32 {
    match std::panic::catch_unwind(std::panic::AssertUnwindSafe(f)) {
        Ok(Ok(())) => {
            set_error(String::new());
            BRUME_OK
        }
        Ok(Err(Fail(code, message))) => {
            set_error(message);
            code
        }
        Err(p) => {
            let what = p.downcast_ref::<&str>().map(|s| s.to_string()).or_else(|| p.downcast_ref::<String>().cloned()).unwrap_or_default();
            set_error(format!("internal error (please report): {what}"));
            BRUME_INTERNAL
        }
    }
}

/// `BrumeOpenOptions::mode`.
pub const BRUME_MODE_STANDALONE: u32 = 0;
pub const BRUME_MODE_COMPOSITOR: u32 = 1;
/// `BrumeDepthProjection::range`.
pub const BRUME_DEPTH_ZERO_TO_ONE: u32 = 0;
pub const BRUME_DEPTH_MINUS_ONE_TO_ONE: u32 = 1;

/// Options of `brume_open_with`, version 1 (its size).
#[repr(C)]
pub struct BrumeOpenOptions {
    pub struct_size: u32,
    pub mode: u32,
    /// 1 to 4; 0 for the default, 2.
    pub frames_in_flight: u32,
    /// Version 2: the most lights a frame may have; 0 for the default, 256.
    pub light_capacity: u32,
    /// Version 3: 1 for pixel records of profile lamps fixed to the camera
    /// (`RendererOptions::pixel_records`), 0 (the default) for none.
    pub pixel_records: u32,
}

/// The size of version 1 of `BrumeOpenOptions` (without `light_capacity`), still accepted.
const OPEN_OPTIONS_V1_BYTES: usize = 12;
/// The size of version 2 (without `pixel_records`), still accepted.
const OPEN_OPTIONS_V2_BYTES: usize = 16;

/// The host's depth-buffer convention, version 1 (its size).
#[repr(C)]
#[derive(Clone, Copy)]
pub struct BrumeDepthProjection {
    pub struct_size: u32,
    pub range: u32,
    pub reversed: u32,
    pub near_m: f32,
    pub far_m: f32,
}

/// One allocation of the host's device memory, exported as an opaque file descriptor.
#[repr(C)]
#[derive(Clone, Copy)]
pub struct BrumeSharedMemory {
    pub fd: i32,
    pub memory_type_index: u32,
    pub size: u64,
}

/// The host's memory for zero-copy compositor frames, version 1 (its size).
#[repr(C)]
pub struct BrumeHostMemory {
    pub struct_size: u32,
    pub device_uuid: [u8; 16],
    pub driver_uuid: [u8; 16],
    pub surface: BrumeSharedMemory,
    pub distance: BrumeSharedMemory,
    pub output: BrumeSharedMemory,
}

/// Which of a renderer's two pipelines a frame ran on: standalone (brume's raster pass) or
/// compositor (the host's surfaces). Each is built when first needed.
#[derive(Clone, Copy, PartialEq, Debug)]
enum Mode {
    Standalone,
    Compositor,
}

/// An opened renderer: the scene as loaded, the frame's state, and its device renderers.
pub struct BrumeRenderer {
    scene: Scene,
    state: FrameState,
    frames_in_flight: usize,
    light_capacity: usize,
    pixel_records: bool,
    /// Per light of `state`, the scene light it was made from (its kind, profile and intensity
    /// at a scale of 1).
    templates: Vec<usize>,
    standalone: Option<Renderer>,
    compositor: Option<Renderer>,
}

impl BrumeRenderer {
    /// The renderer of `mode`, built now if this is its first frame.
    fn renderer(&mut self, mode: Mode) -> Result<&mut Renderer, Fail> {
        let slot = match mode {
            Mode::Standalone => &mut self.standalone,
            Mode::Compositor => &mut self.compositor,
        };
        if slot.is_none() {
            let options = RendererOptions {
                compositor: mode == Mode::Compositor,
                frames_in_flight: self.frames_in_flight,
                light_capacity: Some(self.light_capacity),
                pixel_records: self.pixel_records,
                ..RendererOptions::default()
            };
            *slot = Some(Renderer::new(&self.scene, &options).map_err(|e| Fail(BRUME_FAILED, e.to_string()))?);
        }
        Ok(slot.as_mut().expect("built above"))
    }
}

/// A ticket names its frame and, in its lowest bit, the pipeline it ran on.
fn ticket_of(mode: Mode, t: FrameTicket) -> u64 {
    t.0 * 2 + (mode == Mode::Compositor) as u64
}

fn frame_of(ticket: u64) -> (Mode, FrameTicket) {
    (if ticket & 1 == 1 { Mode::Compositor } else { Mode::Standalone }, FrameTicket(ticket / 2))
}

fn renderer_mut<'a>(r: *mut BrumeRenderer, function: &str) -> Result<&'a mut BrumeRenderer, Fail> {
    unsafe { r.as_mut() }.ok_or_else(|| invalid(format!("{function}: the renderer is NULL")))
}

/// Three finite floats from `p` (not NULL), as f64.
fn vec3(p: *const f32, function: &str, name: &str) -> Result<[f64; 3], Fail> {
    if p.is_null() {
        return Err(invalid(format!("{function}: {name} is NULL")));
    }
    let v = unsafe { std::slice::from_raw_parts(p, 3) };
    if v.iter().any(|x| !x.is_finite()) {
        return Err(invalid(format!("{function}: {name} = {v:?} is not finite")));
    }
    Ok([v[0] as f64, v[1] as f64, v[2] as f64])
}

fn position(p: *const f32, function: &str, name: &str) -> Result<[f64; 3], Fail> {
    let v = vec3(p, function, name)?;
    if v.iter().any(|c| c.abs() > MAX_COORDINATE) {
        return Err(invalid(format!("{function}: {name} = {v:?} is beyond ±{MAX_COORDINATE:e} m")));
    }
    Ok(v)
}

/// Opens `scene_toml_path` in standalone mode: loads the scene and builds the device, tables
/// and pipelines.
///
/// # Safety
/// `scene_toml_path` is NULL or a NUL-terminated string; `out` is NULL or writable.
#[no_mangle]
pub unsafe extern "C" fn brume_open(scene_toml_path: *const c_char, out: *mut *mut BrumeRenderer) -> i32 {
    brume_open_with(scene_toml_path, std::ptr::null(), out)
}

/// Opens a scene with options (NULL: the defaults of `brume_open`); builds the pipeline of the
/// mode asked for now, the other one on its first frame.
///
/// # Safety
/// As `brume_open`; `options` NULL or a `BrumeOpenOptions` of `struct_size` bytes.
#[no_mangle]
pub unsafe extern "C" fn brume_open_with(
    scene_toml_path: *const c_char,
    options: *const BrumeOpenOptions,
    out: *mut *mut BrumeRenderer,
) -> i32 {
    guard(|| {
        let f = "brume_open_with";
        if out.is_null() {
            return Err(invalid(format!("{f}: out is NULL")));
        }
        *out = std::ptr::null_mut();
        if scene_toml_path.is_null() {
            return Err(invalid(format!("{f}: scene_toml_path is NULL")));
        }
        // 0: the default, resolved once the scene is loaded.
        let (mode, frames_in_flight, light_capacity, pixel_records) = match options.as_ref() {
            None => (Mode::Standalone, 2, 0, false),
            Some(o) => {
                if (o.struct_size as usize) < OPEN_OPTIONS_V1_BYTES {
                    return Err(invalid(format!(
                        "{f}: options->struct_size = {} is smaller than any BrumeOpenOptions ({OPEN_OPTIONS_V1_BYTES} bytes or \
                         more): set it to sizeof(BrumeOpenOptions)",
                        o.struct_size
                    )));
                }
                let mode = match o.mode {
                    BRUME_MODE_STANDALONE => Mode::Standalone,
                    BRUME_MODE_COMPOSITOR => Mode::Compositor,
                    m => {
                        return Err(invalid(format!(
                            "{f}: options->mode = {m} is not BRUME_MODE_STANDALONE (0) or BRUME_MODE_COMPOSITOR (1)"
                        )))
                    }
                };
                let n = if o.frames_in_flight == 0 { 2 } else { o.frames_in_flight as usize };
                if n > 4 {
                    return Err(invalid(format!("{f}: options->frames_in_flight = {n} must be 1 to 4 (0 for 2)")));
                }
                // A version 1 client's struct ends before light_capacity.
                let capacity = if (o.struct_size as usize) < OPEN_OPTIONS_V2_BYTES { 0 } else { o.light_capacity as usize };
                // A version 2 client's struct ends before pixel_records.
                let records = if (o.struct_size as usize) < std::mem::size_of::<BrumeOpenOptions>() { 0 } else { o.pixel_records };
                if records > 1 {
                    return Err(invalid(format!("{f}: options->pixel_records = {records} must be 0 (off) or 1 (on)")));
                }
                let max = brume_render::engine::MAX_LIGHT_CAPACITY;
                if capacity > max {
                    return Err(invalid(format!("{f}: options->light_capacity = {capacity} must be at most {max} (0 for the default)")));
                }
                (mode, n, capacity, records == 1)
            }
        };
        let path = CStr::from_ptr(scene_toml_path).to_str().map_err(|_| invalid(format!("{f}: scene_toml_path is not UTF-8")))?;
        let scene = Scene::load(std::path::Path::new(path)).map_err(|e| Fail(BRUME_FAILED, e.to_string()))?;
        let state = FrameState::of_scene(&scene);
        let light_capacity = brume_render::engine::light_capacity(Some(light_capacity).filter(|&n| n > 0), scene.lights.len());
        if scene.lights.len() > light_capacity {
            return Err(invalid(format!(
                "{f}: the scene {path} has {} lights, more than options->light_capacity = {light_capacity}",
                scene.lights.len()
            )));
        }
        let templates = (0..scene.lights.len()).collect();
        let mut r =
            BrumeRenderer { scene, state, frames_in_flight, light_capacity, pixel_records, templates, standalone: None, compositor: None };
        r.renderer(mode)?;
        *out = Box::into_raw(Box::new(r));
        Ok(())
    })
}

/// Closes a renderer; NULL is a no-op.
///
/// # Safety
/// `r` is NULL or a renderer from `brume_open`, not used after.
#[no_mangle]
pub unsafe extern "C" fn brume_close(r: *mut BrumeRenderer) {
    if !r.is_null() {
        let _ = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| drop(Box::from_raw(r))));
    }
}

/// The message of this thread's last failed call ("" after a success); valid until the next call
/// on this thread.
#[no_mangle]
pub extern "C" fn brume_last_error() -> *const c_char {
    LAST_ERROR.with(|e| e.borrow().as_ptr())
}

/// The image size of the renderer's scene.
///
/// # Safety
/// Pointers are NULL or valid.
#[no_mangle]
pub unsafe extern "C" fn brume_size(r: *const BrumeRenderer, width: *mut u32, height: *mut u32) -> i32 {
    guard(|| {
        let r = r.as_ref().ok_or_else(|| invalid("brume_size: the renderer is NULL"))?;
        if width.is_null() || height.is_null() {
            return Err(invalid("brume_size: width or height is NULL"));
        }
        *width = r.scene.width;
        *height = r.scene.height;
        Ok(())
    })
}

/// Sets the camera of the next frames.
///
/// # Safety
/// `r` valid; the vectors NULL or 3 floats (`up` NULL: [0, 1, 0]).
#[no_mangle]
pub unsafe extern "C" fn brume_set_camera(
    r: *mut BrumeRenderer,
    position_m: *const f32,
    look_at: *const f32,
    up: *const f32,
    vfov_deg: f32,
) -> i32 {
    guard(|| {
        let f = "brume_set_camera";
        let r = renderer_mut(r, f)?;
        let p = position(position_m, f, "position")?;
        let l = position(look_at, f, "look_at")?;
        let u = if up.is_null() { [0.0, 1.0, 0.0] } else { unit(vec3(up, f, "up")?).ok_or_else(|| invalid(format!("{f}: up is zero")))? };
        if !(vfov_deg > 0.0 && vfov_deg < 180.0) {
            return Err(invalid(format!("{f}: vfov_deg = {vfov_deg} must be between 0 and 180 degrees")));
        }
        match view_problem(p, l, u) {
            Some(ViewProblem::NoDirection) => return Err(invalid(format!("{f}: look_at equals position"))),
            Some(ViewProblem::UpParallel) => return Err(invalid(format!("{f}: up is parallel to the view direction"))),
            None => {}
        }
        let c = &mut r.state.camera;
        (c.position, c.look_at, c.up, c.vfov_deg) = (p, l, u, vfov_deg as f64);
        Ok(())
    })
}

/// Moves light `index` of the next frames, re-aims it (profile lights; `aim` NULL keeps it) and
/// scales the intensity of the scene light it was made from (0 is off).
///
/// # Safety
/// `r` valid; `position_m` 3 floats; `aim` NULL or 3 floats.
#[no_mangle]
pub unsafe extern "C" fn brume_set_light(
    r: *mut BrumeRenderer,
    index: u32,
    position_m: *const f32,
    aim: *const f32,
    intensity_scale: f32,
) -> i32 {
    guard(|| {
        let f = "brume_set_light";
        let r = renderer_mut(r, f)?;
        let n = r.state.lights.len();
        let i = index as usize;
        if i >= n {
            return Err(invalid(format!("{f}: index {index} is out of range; the next frame has {n} light(s)")));
        }
        let light = placed(r, r.templates[i], r.state.lights[i].clone(), position_m, aim, intensity_scale, f)?;
        r.state.lights[i] = light;
        Ok(())
    })
}

/// `light` moved to `position_m`, re-aimed by `aim` (NULL keeps its aim) and given the intensity of
/// scene light `template` times `intensity_scale`.
unsafe fn placed(
    r: &BrumeRenderer,
    template: usize,
    mut light: Light,
    position_m: *const f32,
    aim: *const f32,
    intensity_scale: f32,
    f: &str,
) -> Result<Light, Fail> {
    let p = position(position_m, f, "position")?;
    if !(intensity_scale.is_finite() && intensity_scale >= 0.0) {
        return Err(invalid(format!("{f}: intensity_scale = {intensity_scale} must be a finite number ≥ 0")));
    }
    light.position = p;
    light.intensity = r.scene.lights[template].intensity.map(|c| c * intensity_scale as f64);
    if let (Emitter::Profile { frame, .. }, false) = (&mut light.emitter, aim.is_null()) {
        *frame = frame.reaimed(vec3(aim, f, "aim")?).ok_or_else(|| invalid(format!("{f}: aim is zero")))?;
    }
    Ok(light)
}

/// Adds a light to the next frames: a copy of scene light `like` (its kind, profile and
/// aim), placed as `brume_set_light` places it; its index (the last) in `*index`. No rebuild, up
/// to the capacity given at open (`BrumeOpenOptions::light_capacity`).
///
/// # Safety
/// `r` valid; `position_m` 3 floats; `aim` NULL or 3 floats; `index` NULL or valid.
#[no_mangle]
pub unsafe extern "C" fn brume_add_light(
    r: *mut BrumeRenderer,
    like: u32,
    position_m: *const f32,
    aim: *const f32,
    intensity_scale: f32,
    index: *mut u32,
) -> i32 {
    guard(|| {
        let f = "brume_add_light";
        let r = renderer_mut(r, f)?;
        let n = r.scene.lights.len();
        let t = like as usize;
        if t >= n {
            return Err(invalid(format!("{f}: like = {like} is out of range; the scene has {n} light(s) to copy")));
        }
        if r.state.lights.len() >= r.light_capacity {
            return Err(invalid(format!(
                "{f}: the next frame has {} lights already, the renderer's capacity; open it with a larger \
                 BrumeOpenOptions::light_capacity, or remove a light first",
                r.state.lights.len()
            )));
        }
        let light = placed(r, t, r.scene.lights[t].clone(), position_m, aim, intensity_scale, f)?;
        r.state.lights.push(light);
        r.templates.push(t);
        if let Some(out) = index.as_mut() {
            *out = (r.state.lights.len() - 1) as u32;
        }
        Ok(())
    })
}

/// Removes light `index` from the next frames; the last light takes its index.
///
/// # Safety
/// `r` valid.
#[no_mangle]
pub unsafe extern "C" fn brume_remove_light(r: *mut BrumeRenderer, index: u32) -> i32 {
    guard(|| {
        let f = "brume_remove_light";
        let r = renderer_mut(r, f)?;
        let n = r.state.lights.len();
        if index as usize >= n {
            return Err(invalid(format!("{f}: index {index} is out of range; the next frame has {n} light(s)")));
        }
        r.state.lights.swap_remove(index as usize);
        r.templates.swap_remove(index as usize);
        Ok(())
    })
}

/// The number of lights of the next frame.
///
/// # Safety
/// `r` valid; `count` valid.
#[no_mangle]
pub unsafe extern "C" fn brume_light_count(r: *const BrumeRenderer, count: *mut u32) -> i32 {
    guard(|| {
        let f = "brume_light_count";
        let r = unsafe { r.as_ref() }.ok_or_else(|| invalid(format!("{f}: the renderer is NULL")))?;
        let out = count.as_mut().ok_or_else(|| invalid(format!("{f}: count is NULL")))?;
        *out = r.state.lights.len() as u32;
        Ok(())
    })
}

/// Sets the fog's visibility (meteorological optical range) for the next frames; no rebuild.
///
/// # Safety
/// `r` valid.
#[no_mangle]
pub unsafe extern "C" fn brume_set_visibility(r: *mut BrumeRenderer, visibility_m: f32) -> i32 {
    guard(|| {
        let f = "brume_set_visibility";
        let r = renderer_mut(r, f)?;
        let sigma_t = extinction_of_visibility(visibility_m as f64).ok_or_else(|| {
            invalid(format!("{f}: visibility_m = {visibility_m} must be a number of metres of at least {MIN_VISIBILITY_M:.1}"))
        })?;
        r.state.medium.extinction = [sigma_t; 3];
        Ok(())
    })
}

/// Sets the camera of the next frames from the host's view (world to view) and projection
/// matrices, column-major (`m[4 * column + row]`), as glm's `lookAt` and `perspective` make them.
///
/// # Safety
/// `r` valid; `view` and `projection` NULL or 16 floats.
#[no_mangle]
pub unsafe extern "C" fn brume_set_camera_matrices(r: *mut BrumeRenderer, view: *const f32, projection: *const f32) -> i32 {
    guard(|| {
        let f = "brume_set_camera_matrices";
        let r = renderer_mut(r, f)?;
        let (v, p) = (matrix(view, f, "view")?, matrix(projection, f, "projection")?);
        let camera = camera_from_matrices(&v, &p, r.scene.width, r.scene.height).map_err(|e| invalid(format!("{f}: {e}")))?;
        if camera.position.iter().any(|c| c.abs() > MAX_COORDINATE) {
            return Err(invalid(format!("{f}: the view matrix puts the eye at {:?}, beyond ±{MAX_COORDINATE:e} m", camera.position)));
        }
        r.state.camera = camera;
        Ok(())
    })
}

/// Sixteen floats from `p` (not NULL), as f64.
fn matrix(p: *const f32, function: &str, name: &str) -> Result<[f64; 16], Fail> {
    if p.is_null() {
        return Err(invalid(format!("{function}: {name} is NULL")));
    }
    let m = unsafe { std::slice::from_raw_parts(p, 16) };
    Ok(std::array::from_fn(|k| m[k] as f64))
}

/// Fills `*out` with the depth convention of the host's projection matrix (column-major) in
/// `range`.
///
/// # Safety
/// `projection` NULL or 16 floats; `out` NULL or writable.
#[no_mangle]
pub unsafe extern "C" fn brume_depth_projection_from_matrix(projection: *const f32, range: u32, out: *mut BrumeDepthProjection) -> i32 {
    guard(|| {
        let f = "brume_depth_projection_from_matrix";
        if out.is_null() {
            return Err(invalid(format!("{f}: out is NULL")));
        }
        let m = matrix(projection, f, "projection")?;
        let p = DepthProjection::from_matrix(&m, depth_range(range, f)?).map_err(|e| invalid(format!("{f}: {e}")))?;
        *out = BrumeDepthProjection {
            struct_size: std::mem::size_of::<BrumeDepthProjection>() as u32,
            range,
            reversed: p.reversed as u32,
            near_m: p.near as f32,
            far_m: p.far as f32,
        };
        Ok(())
    })
}

fn depth_range(range: u32, f: &str) -> Result<DepthRange, Fail> {
    match range {
        BRUME_DEPTH_ZERO_TO_ONE => Ok(DepthRange::ZeroToOne),
        BRUME_DEPTH_MINUS_ONE_TO_ONE => Ok(DepthRange::MinusOneToOne),
        other => Err(invalid(format!(
            "{f}: range = {other} is not BRUME_DEPTH_ZERO_TO_ONE (0: Vulkan, Direct3D) or BRUME_DEPTH_MINUS_ONE_TO_ONE (1: OpenGL)"
        ))),
    }
}

fn depth_projection(p: *const BrumeDepthProjection, f: &str) -> Result<DepthProjection, Fail> {
    let p = unsafe { p.as_ref() }.ok_or_else(|| invalid(format!("{f}: projection is NULL")))?;
    let size = std::mem::size_of::<BrumeDepthProjection>();
    if (p.struct_size as usize) < size {
        return Err(invalid(format!(
            "{f}: projection->struct_size = {} is smaller than this library's BrumeDepthProjection ({size} bytes): set it to \
             sizeof(BrumeDepthProjection)",
            p.struct_size
        )));
    }
    if p.reversed > 1 {
        return Err(invalid(format!("{f}: projection->reversed = {} must be 0 or 1", p.reversed)));
    }
    DepthProjection::new(depth_range(p.range, f)?, p.reversed == 1, p.near_m as f64, p.far_m as f64)
        .map_err(|e| invalid(format!("{f}: {e}")))
}

/// The host's buffer must be there and hold width × height × 4 floats.
fn check_buffer(r: &BrumeRenderer, rgba: *mut f32, floats: usize, f: &str) -> Result<(), Fail> {
    let need = r.scene.width as usize * r.scene.height as usize * 4;
    if rgba.is_null() {
        return Err(invalid(format!("{f}: rgba is NULL")));
    }
    if floats < need {
        return Err(invalid(format!("{f}: the buffer holds {floats} floats; {need} are needed (width × height × 4)")));
    }
    Ok(())
}

/// Copies a frame's radiance into the host's buffer (A = 1; the buffer checked by the caller).
fn copy_out(image: &FrameImages, rgba: *mut f32, f: &str) -> Result<(), Fail> {
    let need = image.width as usize * image.height as usize * 4;
    if !image.all_finite() {
        return Err(Fail(BRUME_FAILED, format!("{f}: the image has non-finite values (please report the scene)")));
    }
    let out = unsafe { std::slice::from_raw_parts_mut(rgba, need) };
    for (px, c) in out.chunks_exact_mut(4).zip(&image.radiance) {
        px.copy_from_slice(&[c[0], c[1], c[2], 1.0]);
    }
    Ok(())
}

fn failed(f: &str) -> impl Fn(brume_render::Error) -> Fail + '_ {
    move |e| Fail(BRUME_FAILED, format!("{f}: {e}"))
}

/// Submits a frame of the current state on `mode`'s renderer (built first if need be).
fn submit(r: &mut BrumeRenderer, mode: Mode, host: Option<&HostFrame>, f: &str) -> Result<u64, Fail> {
    if let Some(h) = host {
        // The host frame's own errors (a NaN, a negative distance) are the caller's.
        h.check(r.scene.width, r.scene.height).map_err(|e| invalid(format!("{f}: {e}")))?;
    }
    let state = r.state.clone();
    let renderer = r.renderer(mode)?;
    let t = match host {
        None => renderer.submit(&state),
        Some(h) => renderer.submit_composite(&state, h),
    }
    .map_err(failed(f))?;
    Ok(ticket_of(mode, t))
}

/// Waits for a frame and writes it into the host's buffer (checked first, so that a bad
/// buffer does not lose the frame).
fn read(r: &mut BrumeRenderer, ticket: u64, rgba: *mut f32, floats: usize, f: &str) -> Result<(), Fail> {
    check_buffer(r, rgba, floats, f)?;
    let (renderer, t) = renderer_of_ticket(r, ticket, f)?;
    let (image, _) = renderer.read(t).map_err(failed(f))?;
    check_validation(renderer, f)?;
    copy_out(&image, rgba, f)
}

/// The renderer a ticket's frame was submitted to, and the frame.
fn renderer_of_ticket<'a>(r: &'a mut BrumeRenderer, ticket: u64, f: &str) -> Result<(&'a mut Renderer, FrameTicket), Fail> {
    let (mode, t) = frame_of(ticket);
    let renderer = match mode {
        Mode::Standalone => r.standalone.as_mut(),
        Mode::Compositor => r.compositor.as_mut(),
    };
    Ok((renderer.ok_or_else(|| invalid(format!("{f}: ticket {ticket} names no frame in flight")))?, t))
}

/// With the validation layer on (`BRUME_VALIDATION=1`), anything it reported fails the call
/// that waited for the frame: the tests of this library rely on it.
fn check_validation(renderer: &Renderer, f: &str) -> Result<(), Fail> {
    let ctx = renderer.context();
    match ctx.validation_errors() {
        0 => Ok(()),
        n => Err(Fail(
            BRUME_INTERNAL,
            format!("{f}: the Vulkan validation layer reported {n} error(s) (please report): {}", ctx.validation_messages().join("; ")),
        )),
    }
}

/// The host's surface radiance: width × height × 4 floats (not NULL).
fn host_surface<'a>(r: &BrumeRenderer, surface: *const f32, f: &str) -> Result<&'a [[f32; 4]], Fail> {
    if surface.is_null() {
        return Err(invalid(format!("{f}: surface_rgba is NULL")));
    }
    let n = r.scene.width as usize * r.scene.height as usize;
    Ok(unsafe { std::slice::from_raw_parts(surface as *const [f32; 4], n) })
}

fn host_floats<'a>(r: &BrumeRenderer, p: *const f32, f: &str, name: &str) -> Result<&'a [f32], Fail> {
    if p.is_null() {
        return Err(invalid(format!("{f}: {name} is NULL")));
    }
    Ok(unsafe { std::slice::from_raw_parts(p, r.scene.width as usize * r.scene.height as usize) })
}

/// Distances along the current camera's rays of the host's depth buffer.
fn distances_of_depth(r: &BrumeRenderer, depth: *const f32, projection: *const BrumeDepthProjection, f: &str) -> Result<Vec<f32>, Fail> {
    let p = depth_projection(projection, f)?;
    let depth = host_floats(r, depth, f, "depth")?;
    let camera = CameraBasis::new(&r.state.camera, r.scene.width, r.scene.height);
    p.distances(&camera, depth).map_err(|e| invalid(format!("{f}: {e}")))
}

/// Submits a frame of the current state and returns at once; `*ticket` names it for
/// `brume_read`. At most as many frames as the renderer has in flight (2) may wait unread.
///
/// # Safety
/// `r` valid; `ticket` NULL or writable.
#[no_mangle]
pub unsafe extern "C" fn brume_submit_render(r: *mut BrumeRenderer, ticket: *mut u64) -> i32 {
    guard(|| {
        let f = "brume_submit_render";
        let r = renderer_mut(r, f)?;
        if ticket.is_null() {
            return Err(invalid(format!("{f}: ticket is NULL")));
        }
        *ticket = submit(r, Mode::Standalone, None, f)?;
        Ok(())
    })
}

/// Compositor: submits a frame onto the host's surfaces at the host's distances and returns at
/// once (the inputs are copied; the host may reuse them).
///
/// # Safety
/// `r` valid; `surface_rgba` width × height × 4 floats, `distance_m` width × height floats;
/// `ticket` NULL or writable.
#[no_mangle]
pub unsafe extern "C" fn brume_submit_composite(
    r: *mut BrumeRenderer,
    surface_rgba: *const f32,
    distance_m: *const f32,
    ticket: *mut u64,
) -> i32 {
    guard(|| {
        let f = "brume_submit_composite";
        let r = renderer_mut(r, f)?;
        if ticket.is_null() {
            return Err(invalid(format!("{f}: ticket is NULL")));
        }
        let host = HostFrame { surface: host_surface(r, surface_rgba, f)?, distance: host_floats(r, distance_m, f, "distance_m")? };
        *ticket = submit(r, Mode::Compositor, Some(&host), f)?;
        Ok(())
    })
}

/// As `brume_submit_composite`, with the host's depth buffer and its projection.
///
/// # Safety
/// As `brume_submit_composite`; `depth` width × height floats; `projection` NULL or valid.
#[no_mangle]
pub unsafe extern "C" fn brume_submit_composite_depth(
    r: *mut BrumeRenderer,
    surface_rgba: *const f32,
    depth: *const f32,
    projection: *const BrumeDepthProjection,
    ticket: *mut u64,
) -> i32 {
    guard(|| {
        let f = "brume_submit_composite_depth";
        let r = renderer_mut(r, f)?;
        if ticket.is_null() {
            return Err(invalid(format!("{f}: ticket is NULL")));
        }
        let distance = distances_of_depth(r, depth, projection, f)?;
        let host = HostFrame { surface: host_surface(r, surface_rgba, f)?, distance: &distance };
        *ticket = submit(r, Mode::Compositor, Some(&host), f)?;
        Ok(())
    })
}

/// Waits for the submitted frame `ticket` (of either mode) and writes it into `rgba` as
/// `brume_render` does.
///
/// # Safety
/// `r` valid; `rgba` NULL or `floats` writable floats.
#[no_mangle]
pub unsafe extern "C" fn brume_read(r: *mut BrumeRenderer, ticket: u64, rgba: *mut f32, floats: usize) -> i32 {
    guard(|| {
        let f = "brume_read";
        let r = renderer_mut(r, f)?;
        read(r, ticket, rgba, floats, f)
    })
}

/// Renders the current state with brume's own raster pass into `rgba` (width × height × 4
/// floats, top row first, A = 1); R, G, B equal what `brume render` writes for that state.
///
/// # Safety
/// `r` valid; `rgba` NULL or `floats` writable floats.
#[no_mangle]
pub unsafe extern "C" fn brume_render(r: *mut BrumeRenderer, rgba: *mut f32, floats: usize) -> i32 {
    guard(|| {
        let f = "brume_render";
        let r = renderer_mut(r, f)?;
        check_buffer(r, rgba, floats, f)?;
        let ticket = submit(r, Mode::Standalone, None, f)?;
        read(r, ticket, rgba, floats, f)
    })
}

/// Compositor: writes surface × transmittance(eye, surface) + airlight into `rgba`.
///
/// # Safety
/// As `brume_submit_composite`; `rgba` NULL or `floats` writable floats.
#[no_mangle]
pub unsafe extern "C" fn brume_composite(
    r: *mut BrumeRenderer,
    surface_rgba: *const f32,
    distance_m: *const f32,
    rgba: *mut f32,
    floats: usize,
) -> i32 {
    guard(|| {
        let f = "brume_composite";
        let r = renderer_mut(r, f)?;
        check_buffer(r, rgba, floats, f)?;
        let host = HostFrame { surface: host_surface(r, surface_rgba, f)?, distance: host_floats(r, distance_m, f, "distance_m")? };
        let ticket = submit(r, Mode::Compositor, Some(&host), f)?;
        read(r, ticket, rgba, floats, f)
    })
}

/// As `brume_composite`, with the host's depth buffer and its projection.
///
/// # Safety
/// As `brume_submit_composite_depth`; `rgba` NULL or `floats` writable floats.
#[no_mangle]
pub unsafe extern "C" fn brume_composite_depth(
    r: *mut BrumeRenderer,
    surface_rgba: *const f32,
    depth: *const f32,
    projection: *const BrumeDepthProjection,
    rgba: *mut f32,
    floats: usize,
) -> i32 {
    guard(|| {
        let f = "brume_composite_depth";
        let r = renderer_mut(r, f)?;
        check_buffer(r, rgba, floats, f)?;
        let distance = distances_of_depth(r, depth, projection, f)?;
        let host = HostFrame { surface: host_surface(r, surface_rgba, f)?, distance: &distance };
        let ticket = submit(r, Mode::Compositor, Some(&host), f)?;
        read(r, ticket, rgba, floats, f)
    })
}

/// Imports the host's memory (three allocations of its own Vulkan device, exported with
/// `VK_KHR_external_memory_fd`) for zero-copy compositor frames; `*id` names it. brume owns the
/// three descriptors from this call on, whatever its result.
///
/// # Safety
/// `r` valid; `memory` NULL or a `BrumeHostMemory` of `struct_size` bytes; `id` NULL or writable.
#[no_mangle]
pub unsafe extern "C" fn brume_import_host_memory(r: *mut BrumeRenderer, memory: *const BrumeHostMemory, id: *mut u32) -> i32 {
    guard(|| {
        let f = "brume_import_host_memory";
        let m = memory.as_ref().ok_or_else(|| invalid(format!("{f}: memory is NULL")))?;
        if (m.struct_size as usize) < std::mem::size_of::<BrumeHostMemory>() {
            return Err(invalid(format!(
                "{f}: memory->struct_size = {} is smaller than this library's BrumeHostMemory ({} bytes): set it to \
                 sizeof(BrumeHostMemory)",
                m.struct_size,
                std::mem::size_of::<BrumeHostMemory>()
            )));
        }
        let fd = |s: &BrumeSharedMemory| MemoryFd { fd: s.fd, size: s.size, memory_type_index: s.memory_type_index };
        let host = HostMemory {
            device_uuid: m.device_uuid,
            driver_uuid: m.driver_uuid,
            surface: fd(&m.surface),
            distance: fd(&m.distance),
            output: fd(&m.output),
        };
        // Whatever fails below, the descriptors are brume's: closed if not imported.
        let compositor = || {
            let r = r.as_mut().ok_or_else(|| invalid(format!("{f}: the renderer is NULL")))?;
            if id.is_null() {
                return Err(invalid(format!("{f}: id is NULL")));
            }
            r.renderer(Mode::Compositor)
        };
        let renderer = compositor().inspect_err(|_| host.close())?;
        let shared = renderer.import_host_memory(&host).map_err(failed(f))?;
        *id = shared.0 as u32;
        Ok(())
    })
}

/// Submits a compositor frame of the current state on imported host memory `id` and returns
/// at once. The host has finished writing its surface and distances and leaves the three
/// allocations alone until `brume_wait` returns; then the output holds the frame (RGBA32F: R, G,
/// B as `brume_read` gives them, A the distance used). The host's values are not checked.
///
/// # Safety
/// `r` valid; `ticket` NULL or writable.
#[no_mangle]
pub unsafe extern "C" fn brume_submit_composite_shared(r: *mut BrumeRenderer, id: u32, ticket: *mut u64) -> i32 {
    guard(|| {
        let f = "brume_submit_composite_shared";
        let r = renderer_mut(r, f)?;
        if ticket.is_null() {
            return Err(invalid(format!("{f}: ticket is NULL")));
        }
        let state = r.state.clone();
        let t = r.renderer(Mode::Compositor)?.submit_composite_shared(&state, SharedId(id as usize)).map_err(failed(f))?;
        *ticket = ticket_of(Mode::Compositor, t);
        Ok(())
    })
}

/// Waits for a submitted frame without copying it anywhere (a frame on shared memory: its
/// output is in the host's memory).
///
/// # Safety
/// `r` valid.
#[no_mangle]
pub unsafe extern "C" fn brume_wait(r: *mut BrumeRenderer, ticket: u64) -> i32 {
    guard(|| {
        let f = "brume_wait";
        let (renderer, t) = renderer_of_ticket(renderer_mut(r, f)?, ticket, f)?;
        renderer.wait(t).map_err(failed(f))?;
        check_validation(renderer, f)
    })
}

/// Waits for the pixel records being built in the background (`BrumeOpenOptions::pixel_records`)
/// of both pipelines, so that the next frame reads their lamps from them. A frame never waits
/// for them itself: until a record is done its lamp is read from the slice tables.
///
/// # Safety
/// `r` valid.
#[no_mangle]
pub unsafe extern "C" fn brume_wait_pixel_records(r: *mut BrumeRenderer) -> i32 {
    guard(|| {
        let r = renderer_mut(r, "brume_wait_pixel_records")?;
        for renderer in [&mut r.standalone, &mut r.compositor].into_iter().flatten() {
            renderer.wait_for_pixel_records();
        }
        Ok(())
    })
}
