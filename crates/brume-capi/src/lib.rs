//! brume's C ABI (`include/brume.h`): a renderer opened from a scene file, its camera, lights and
//! fog set per frame without a rebuild, and frames rendered into the host's buffer.
//!
//! Every entry point catches panics (nothing unwinds into C), returns an `int32_t` code (0 is
//! success, see `BRUME_*` in the header) and, on failure, sets a thread-local message that
//! `brume_last_error` returns, naming the bad argument. A failed call leaves the renderer as it
//! was. Handles are opaque; one renderer per thread, or external synchronisation.

use brume_render::scene::{extinction_of_visibility, view_problem, Emitter, Light, ViewProblem, MAX_COORDINATE, MIN_VISIBILITY_M};
use brume_render::{FrameState, Renderer, RendererOptions, Scene};
use brume_tables::vec3::unit;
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

/// An opened renderer: the scene as loaded, the frame's state, and the device's renderer.
pub struct BrumeRenderer {
    scene: Scene,
    state: FrameState,
    renderer: Renderer,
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

/// Opens `scene_toml_path`: loads the scene and builds the device, tables and pipelines.
///
/// # Safety
/// `scene_toml_path` is NULL or a NUL-terminated string; `out` is NULL or writable.
#[no_mangle]
pub unsafe extern "C" fn brume_open(scene_toml_path: *const c_char, out: *mut *mut BrumeRenderer) -> i32 {
    guard(|| {
        if out.is_null() {
            return Err(invalid("brume_open: out is NULL"));
        }
        *out = std::ptr::null_mut();
        if scene_toml_path.is_null() {
            return Err(invalid("brume_open: scene_toml_path is NULL"));
        }
        let path = CStr::from_ptr(scene_toml_path).to_str().map_err(|_| invalid("brume_open: scene_toml_path is not UTF-8"))?;
        let scene = Scene::load(std::path::Path::new(path)).map_err(|e| Fail(BRUME_FAILED, e.to_string()))?;
        let renderer = Renderer::new(&scene, &RendererOptions::default()).map_err(|e| Fail(BRUME_FAILED, e.to_string()))?;
        let state = FrameState::of_scene(&scene);
        *out = Box::into_raw(Box::new(BrumeRenderer { scene, state, renderer }));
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

/// Moves light `index`, re-aims it (profile lights; `aim` NULL keeps it) and scales the scene's
/// intensity (0 is off).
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
        let n = r.scene.lights.len();
        let i = index as usize;
        if i >= n {
            return Err(invalid(format!("{f}: index {index} is out of range; the scene has {n} light(s)")));
        }
        let p = position(position_m, f, "position")?;
        if !(intensity_scale.is_finite() && intensity_scale >= 0.0) {
            return Err(invalid(format!("{f}: intensity_scale = {intensity_scale} must be a finite number ≥ 0")));
        }
        let original: &Light = &r.scene.lights[i];
        let mut light = r.state.lights[i].clone();
        light.position = p;
        light.intensity = original.intensity.map(|c| c * intensity_scale as f64);
        if let (Emitter::Profile { frame, .. }, false) = (&mut light.emitter, aim.is_null()) {
            *frame = frame.reaimed(vec3(aim, f, "aim")?).ok_or_else(|| invalid(format!("{f}: aim is zero")))?;
        }
        r.state.lights[i] = light;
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
fn copy_out(image: &brume_render::FrameImages, rgba: *mut f32, f: &str) -> Result<(), Fail> {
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
        let t = r.renderer.submit(&r.state).map_err(|e| Fail(BRUME_FAILED, format!("{f}: {e}")))?;
        *ticket = t.0;
        Ok(())
    })
}

/// Waits for the submitted frame `ticket` and writes it into `rgba` as `brume_render` does.
///
/// # Safety
/// `r` valid; `rgba` NULL or `floats` writable floats.
#[no_mangle]
pub unsafe extern "C" fn brume_read(r: *mut BrumeRenderer, ticket: u64, rgba: *mut f32, floats: usize) -> i32 {
    guard(|| {
        let f = "brume_read";
        let r = renderer_mut(r, f)?;
        // Checked before the frame is taken, so that a bad buffer does not lose the frame.
        check_buffer(r, rgba, floats, f)?;
        let (image, _) = r.renderer.read(brume_render::FrameTicket(ticket)).map_err(|e| Fail(BRUME_FAILED, format!("{f}: {e}")))?;
        copy_out(&image, rgba, f)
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
        let (image, _) = r.renderer.render(&r.state).map_err(|e| Fail(BRUME_FAILED, format!("{f}: {e}")))?;
        copy_out(&image, rgba, f)
    })
}
