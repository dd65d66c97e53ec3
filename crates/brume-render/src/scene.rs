//! Scene files (TOML): parsing, checking every value, and resolving meshes.
//!
//! Keys are those of the README's "Scene format"; unknown keys are errors. Every error names
//! the file, the line and the key, and says what would be accepted.

use crate::error::{Error, Result};
use crate::mesh::{self, Triangle};
use crate::variant::Layers;
use brume_photometry::{LightFrame, Profile};
use brume_tables::vec3::{cross, norm, sub, unit};
use brume_tables::Phase;
use serde::de::{self, Deserializer, SeqAccess, Visitor};
use serde::Deserialize;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use toml::Spanned;

/// The largest accepted image side, in pixels.
pub const MAX_RESOLUTION: u32 = 16384;
/// The largest accepted coordinate (camera, look-at, lights, mesh vertices), metres. The GPU
/// works in f32: beyond this a squared distance could overflow, and a metre is lost in rounding
/// long before.
pub const MAX_COORDINATE: f64 = 1e7;
/// The largest accepted candela value of a point light, or of a profile's peak × scale.
pub const MAX_CANDELA: f64 = brume_photometry::MAX_CANDELA;
/// The largest accepted extinction σt, 1/m (a meteorological optical range of 3 m, fog far
/// denser than any road sees). Measured against the integrator: the cell walk is 6e-4 off at
/// σt = 1 and 1.2e-3 at 3; at 1e3 the slice tables gave non-finite values (issue 15).
pub const MAX_EXTINCTION: f64 = 1.0;
/// A light closer than this to the camera is refused: every view ray would pass through it.
pub const MIN_LIGHT_DISTANCE: f64 = 1e-3;

/// Whether a light at `light` is within `MIN_LIGHT_DISTANCE` of the eye (every view ray would
/// pass through it: its airlight would be infinite).
pub fn too_close_to_eye(light: [f64; 3], eye: [f64; 3]) -> bool {
    norm(sub(light, eye)) < MIN_LIGHT_DISTANCE
}

/// Why a camera cannot look: the scene loader, `brume capture`'s drives and the C library all
/// check cameras with [`view_problem`].
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ViewProblem {
    /// `look_at` equals `position`.
    NoDirection,
    /// `up` (unit) is parallel to the view direction.
    UpParallel,
}

/// What is wrong with a camera at `position` looking at `look_at` with the unit `up`, if anything.
pub fn view_problem(position: [f64; 3], look_at: [f64; 3], up: [f64; 3]) -> Option<ViewProblem> {
    let forward = sub(look_at, position);
    let fl = norm(forward);
    if fl == 0.0 {
        Some(ViewProblem::NoDirection)
    } else if norm(cross(forward, up)) < 1e-6 * fl {
        Some(ViewProblem::UpParallel)
    } else {
        None
    }
}

/// The extinction σt of a meteorological optical range, or `None` for a visibility below
/// [`MIN_VISIBILITY_M`] (or not a number).
pub fn extinction_of_visibility(visibility_m: f64) -> Option<f64> {
    (visibility_m.is_finite() && visibility_m >= MIN_VISIBILITY_M).then(|| MOR_CONTRAST_LN / visibility_m)
}

/// The smallest accepted visibility: that of [`MAX_EXTINCTION`].
pub const MIN_VISIBILITY_M: f64 = MOR_CONTRAST_LN / MAX_EXTINCTION;
/// `σt = -ln(0.05) / V` for a meteorological optical range `V` (WMO/CIE, 5 % contrast).
pub const MOR_CONTRAST_LN: f64 = 2.995_732_273_553_991;

/// A number or `[r, g, b]`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Rgb(pub [f64; 3]);

impl<'de> Deserialize<'de> for Rgb {
    fn deserialize<D: Deserializer<'de>>(d: D) -> std::result::Result<Self, D::Error> {
        struct V;
        impl<'de> Visitor<'de> for V {
            type Value = Rgb;
            fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
                f.write_str("a number or an array of three numbers [r, g, b]")
            }
            fn visit_f64<E: de::Error>(self, v: f64) -> std::result::Result<Rgb, E> {
                Ok(Rgb([v; 3]))
            }
            fn visit_i64<E: de::Error>(self, v: i64) -> std::result::Result<Rgb, E> {
                Ok(Rgb([v as f64; 3]))
            }
            fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> std::result::Result<Rgb, A::Error> {
                let mut out = [0.0; 3];
                for (i, slot) in out.iter_mut().enumerate() {
                    *slot = seq.next_element::<f64>()?.ok_or_else(|| de::Error::invalid_length(i, &self))?;
                }
                if seq.next_element::<f64>()?.is_some() {
                    return Err(de::Error::invalid_length(4, &self));
                }
                Ok(Rgb(out))
            }
        }
        d.deserialize_any(V)
    }
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawScene {
    output: RawOutput,
    camera: RawCamera,
    medium: Option<RawMedium>,
    #[serde(default)]
    light: Vec<RawLight>,
    #[serde(default)]
    mesh: Vec<RawMesh>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawOutput {
    width: Spanned<i64>,
    height: Spanned<i64>,
    layers: Option<Spanned<Vec<String>>>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawCamera {
    position: Spanned<Vec<f64>>,
    look_at: Spanned<Vec<f64>>,
    up: Option<Spanned<Vec<f64>>>,
    vfov_deg: Spanned<f64>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawMedium {
    extinction: Option<Spanned<Rgb>>,
    visibility_m: Option<Spanned<f64>>,
    albedo: Option<Spanned<Rgb>>,
    phase: Option<Spanned<RawPhase>>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawPhase {
    model: String,
    g: Option<f64>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawLight {
    kind: Spanned<String>,
    position: Spanned<Vec<f64>>,
    intensity_cd: Option<Spanned<Rgb>>,
    profile: Option<Spanned<String>>,
    aim: Option<Spanned<Vec<f64>>>,
    up: Option<Spanned<Vec<f64>>>,
    scale: Option<Spanned<Rgb>>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawMesh {
    obj: Spanned<String>,
}

#[derive(Clone, Debug, PartialEq)]
pub struct CameraDesc {
    pub position: [f64; 3],
    pub look_at: [f64; 3],
    pub up: [f64; 3],
    pub vfov_deg: f64,
}

#[derive(Clone, Debug, PartialEq)]
pub struct Medium {
    /// σt per channel, 1/m.
    pub extinction: [f64; 3],
    /// σs / σt per channel.
    pub albedo: [f64; 3],
    pub phase: Phase,
}

impl Medium {
    pub fn scattering(&self) -> [f64; 3] {
        [0, 1, 2].map(|c| self.extinction[c] * self.albedo[c])
    }
}

/// A light. For a point light `intensity` is its candela per channel; for a profile light it
/// multiplies the profile's candela per channel (the scene's `scale`).
#[derive(Clone, Debug, PartialEq)]
pub struct Light {
    pub position: [f64; 3],
    pub intensity: [f64; 3],
    pub emitter: Emitter,
}

#[derive(Clone, Debug, PartialEq)]
pub enum Emitter {
    /// The same intensity in every direction.
    Point,
    /// A measured distribution: `Scene::profiles[profile]`, oriented by `frame`.
    Profile { profile: usize, frame: LightFrame },
}

/// The kinds of light, each compiled into the shaders only when a scene has one.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum LightKind {
    Point,
    Profile,
}

impl LightKind {
    pub const ALL: [LightKind; 2] = [LightKind::Point, LightKind::Profile];

    /// The scene file's `kind`.
    pub fn name(self) -> &'static str {
        match self {
            LightKind::Point => "point",
            LightKind::Profile => "profile",
        }
    }

    /// The shader macro that compiles its code in.
    pub fn define(self) -> &'static str {
        match self {
            LightKind::Point => "POINT_LIGHTS",
            LightKind::Profile => "PROFILE_LIGHTS",
        }
    }

    /// `GpuLight::kind`.
    pub fn gpu_id(self) -> u32 {
        match self {
            LightKind::Point => crate::gpu::layout::LIGHT_POINT,
            LightKind::Profile => crate::gpu::layout::LIGHT_PROFILE,
        }
    }
}

impl std::fmt::Display for LightKind {
    fn fmt(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

impl Light {
    pub fn kind(&self) -> LightKind {
        match self.emitter {
            Emitter::Point => LightKind::Point,
            Emitter::Profile { .. } => LightKind::Profile,
        }
    }

    /// The largest candela it sends in any direction, per channel (a profile light: its web's
    /// peak times its scale).
    pub fn max_intensity(&self, profiles: &[ProfileRef]) -> [f64; 3] {
        match &self.emitter {
            Emitter::Point => self.intensity,
            Emitter::Profile { profile, .. } => {
                let peak = profiles[*profile].profile.max_candela();
                self.intensity.map(|c| c * peak)
            }
        }
    }

    /// The distances along a ray (from `eye`, unit `v`, geometry `geo`) where the light's
    /// distribution has kinks (none for a point light): break points for the reference integrator.
    pub fn kinks_along(&self, profiles: &[ProfileRef], eye: [f64; 3], v: [f64; 3], geo: &brume_tables::RayLight) -> Vec<f64> {
        let Emitter::Profile { profile, frame } = &self.emitter else { return Vec::new() };
        if !(geo.h > 0.0) {
            return Vec::new();
        }
        // ĥ: from the foot of the perpendicular towards the light, as the GPU computes it.
        let foot = cross(v, cross(sub(self.position, eye), v));
        let h_hat = foot.map(|c| c / geo.h);
        let theta0 = (-geo.tp / geo.h).atan();
        let theta1 = if geo.d.is_finite() { ((geo.d - geo.tp) / geo.h).atan() } else { std::f64::consts::FRAC_PI_2 };
        profiles[*profile]
            .profile
            .arc_crossings(frame.to_local(v), frame.to_local(h_hat), theta0, theta1)
            .into_iter()
            .map(|theta| geo.tp + geo.h * theta.tan())
            .collect()
    }

    /// The factor on `intensity` towards the world direction `towards` (from the light).
    pub fn distribution(&self, profiles: &[ProfileRef], towards: [f64; 3]) -> f64 {
        match &self.emitter {
            Emitter::Point => 1.0,
            Emitter::Profile { profile, frame } => profiles[*profile].profile.at_direction(frame.to_local(towards)),
        }
    }
}

/// A profile a scene uses, loaded once however many lights share it.
#[derive(Clone, Debug)]
pub struct ProfileRef {
    pub path: PathBuf,
    pub profile: Arc<Profile>,
}

#[derive(Clone, Debug)]
pub struct Scene {
    pub path: PathBuf,
    /// Every file the scene was read from: itself, its OBJs and MTLs, its profiles. An output
    /// must be none of them.
    pub inputs: Vec<PathBuf>,
    pub width: u32,
    pub height: u32,
    pub camera: CameraDesc,
    pub medium: Medium,
    pub lights: Vec<Light>,
    /// The intensity distributions of the profile lights, each file once.
    pub profiles: Vec<ProfileRef>,
    pub triangles: Vec<Triangle>,
    /// Layers written besides R, G, B (`[output] layers`, default all).
    pub layers: Layers,
}

struct Checker<'a> {
    path: &'a Path,
    text: &'a str,
}

impl Checker<'_> {
    fn line_of(&self, offset: usize) -> usize {
        self.text[..offset.min(self.text.len())].matches('\n').count() + 1
    }
    fn err<T>(&self, span: std::ops::Range<usize>, message: String) -> Result<T> {
        Err(Error::Scene { path: self.path.to_path_buf(), line: Some(self.line_of(span.start)), message })
    }
    /// Three finite numbers, exactly.
    fn finite3(&self, key: &str, v: &Spanned<Vec<f64>>) -> Result<[f64; 3]> {
        let x = v.get_ref();
        if x.len() != 3 {
            return self.err(v.span(), format!("{key} has {} number(s); give exactly three, [x, y, z]", x.len()));
        }
        if x.iter().any(|x| !x.is_finite()) {
            return self.err(v.span(), format!("{key} = {x:?} is not finite; give three ordinary numbers"));
        }
        Ok([x[0], x[1], x[2]])
    }
    /// A point in metres, within ±[`MAX_COORDINATE`].
    fn position3(&self, key: &str, v: &Spanned<Vec<f64>>) -> Result<[f64; 3]> {
        let x = self.finite3(key, v)?;
        if x.iter().any(|c| c.abs() > MAX_COORDINATE) {
            return self.err(
                v.span(),
                format!("{key} = {x:?} is out of range; brume takes coordinates within ±{MAX_COORDINATE:e} m (the GPU works in f32)"),
            );
        }
        Ok(x)
    }
    /// A direction: any finite, non-zero magnitude, returned as a unit vector (normalised in f64).
    fn direction3(&self, key: &str, v: &Spanned<Vec<f64>>) -> Result<[f64; 3]> {
        let x = self.finite3(key, v)?;
        match unit(x) {
            Some(u) => Ok(u),
            None => self.err(v.span(), format!("{key} = {x:?} is zero; give a direction")),
        }
    }
    /// The path of a file named relative to the scene file; an error naming `key` if it is not there.
    fn existing_file(&self, key: &str, name: &Spanned<String>) -> Result<PathBuf> {
        let file = self.path.parent().unwrap_or(Path::new(".")).join(name.get_ref());
        let problem = match std::fs::metadata(&file) {
            Ok(m) if m.is_file() => return Ok(file),
            Ok(m) if m.is_dir() => "is a folder, not a file".to_string(),
            Ok(_) => "is not a regular file (a FIFO, socket or device)".to_string(),
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => "no such file".to_string(),
            Err(e) => format!("cannot be opened: {e}"),
        };
        let problem =
            if problem == "no such file" { format!("no such file {}", file.display()) } else { format!("{} {problem}", file.display()) };
        self.err(name.span(), format!("{key}: {problem} (paths are relative to the scene file)"))
    }
    fn non_negative(&self, key: &str, v: &Spanned<Rgb>, what: &str) -> Result<[f64; 3]> {
        let x = v.get_ref().0;
        if x.iter().any(|c| !c.is_finite()) {
            return self.err(v.span(), format!("{key} = {x:?} is not finite; {what}"));
        }
        if x.iter().any(|&c| c < 0.0) {
            return self.err(v.span(), format!("{key} = {x:?} is negative; {what}"));
        }
        Ok(x)
    }
    /// A non-negative value per channel, at most `max`.
    fn bounded(&self, key: &str, v: &Spanned<Rgb>, what: &str, max: f64, unit: &str) -> Result<[f64; 3]> {
        let x = self.non_negative(key, v, what)?;
        if x.iter().any(|&c| c > max) {
            return self.err(v.span(), format!("{key} = {x:?} is above brume's limit of {max:e}{unit}"));
        }
        Ok(x)
    }
}

impl Scene {
    /// Reads, checks and resolves a scene file (meshes included).
    pub fn load(path: &Path) -> Result<Scene> {
        let text = std::fs::read_to_string(path).map_err(|cause| Error::Read { path: path.to_path_buf(), cause })?;
        Scene::parse(path, &text)
    }

    /// Parses scene text; `path` names the file in errors and anchors relative mesh paths.
    pub fn parse(path: &Path, text: &str) -> Result<Scene> {
        let raw: RawScene = toml::from_str(text).map_err(|e| {
            let line = e.span().map(|s| text[..s.start.min(text.len())].matches('\n').count() + 1);
            Error::Scene { path: path.to_path_buf(), line, message: e.message().to_string() }
        })?;
        let c = Checker { path, text };

        let mut size = [0u32; 2];
        for (i, (key, v)) in [("output.width", &raw.output.width), ("output.height", &raw.output.height)].into_iter().enumerate() {
            let n = *v.get_ref();
            if n < 1 || n > MAX_RESOLUTION as i64 {
                return c.err(v.span(), format!("{key} = {n} is out of range; give a whole number of pixels from 1 to {MAX_RESOLUTION}"));
            }
            size[i] = n as u32;
        }

        let layers = match &raw.output.layers {
            None => Layers::ALL,
            Some(list) => {
                let mut l = Layers { surface: false, airlight: false, depth: false };
                for name in list.get_ref() {
                    match name.as_str() {
                        "surface" => l.surface = true,
                        "airlight" => l.airlight = true,
                        "depth" => l.depth = true,
                        other => {
                            return c.err(
                                list.span(),
                                format!("output.layers: unknown layer {other:?}; use any of \"surface\", \"airlight\", \"depth\""),
                            );
                        }
                    }
                }
                l
            }
        };

        let cam = &raw.camera;
        let position = c.position3("camera.position", &cam.position)?;
        let look_at = c.position3("camera.look_at", &cam.look_at)?;
        let up = match &cam.up {
            Some(u) => c.direction3("camera.up", u)?,
            None => [0.0, 1.0, 0.0],
        };
        let vfov = *cam.vfov_deg.get_ref();
        if !(vfov > 0.0 && vfov < 180.0) {
            return c.err(cam.vfov_deg.span(), format!("camera.vfov_deg = {vfov} must be between 0 and 180 degrees (exclusive)"));
        }
        match view_problem(position, look_at, up) {
            Some(ViewProblem::NoDirection) => {
                return c.err(cam.look_at.span(), "camera.look_at equals camera.position; the camera needs a direction to look in".into());
            }
            Some(ViewProblem::UpParallel) => {
                let span = cam.up.as_ref().map(|u| u.span()).unwrap_or(cam.look_at.span());
                return c.err(
                    span,
                    format!(
                        "camera.up = {up:?} is parallel to the view direction (or zero); give an up vector at an angle to look_at - position"
                    ),
                );
            }
            None => {}
        }
        let camera = CameraDesc { position, look_at, up, vfov_deg: vfov };

        let medium = match &raw.medium {
            None => Medium { extinction: [0.0; 3], albedo: [1.0; 3], phase: Phase::Isotropic },
            Some(m) => {
                let extinction = match (&m.extinction, &m.visibility_m) {
                    (Some(_), Some(v)) => {
                        return c.err(v.span(), "give either medium.extinction or medium.visibility_m, not both".into());
                    }
                    (Some(e), None) => {
                        c.bounded("medium.extinction", e, "extinction σt is in 1/m and must be ≥ 0", MAX_EXTINCTION, " per metre")?
                    }
                    (None, Some(v)) => {
                        let vis = *v.get_ref();
                        let Some(sigma_t) = extinction_of_visibility(vis) else {
                            return c.err(
                                v.span(),
                                format!(
                                    "medium.visibility_m = {vis} must be a number of metres of at least {MIN_VISIBILITY_M:.1e} \
                                     (σt ≤ {MAX_EXTINCTION:e} per metre)"
                                ),
                            );
                        };
                        [sigma_t; 3]
                    }
                    (None, None) => {
                        let span = m.albedo.as_ref().map(|a| a.span()).or(m.phase.as_ref().map(|p| p.span())).unwrap_or(0..0);
                        return c.err(
                            span,
                            "[medium] sets albedo or phase but no extinction: give medium.extinction (1/m) or medium.visibility_m \
                             (extinction = 0 for clear air)"
                                .into(),
                        );
                    }
                };
                let albedo = match &m.albedo {
                    Some(a) => {
                        let x = c.non_negative("medium.albedo", a, "albedo σs/σt must be between 0 and 1")?;
                        if x.iter().any(|&v| v > 1.0) {
                            return c.err(a.span(), format!("medium.albedo = {x:?} is above 1; albedo σs/σt must be between 0 and 1"));
                        }
                        x
                    }
                    None => [1.0; 3],
                };
                let phase = match &m.phase {
                    None => Phase::Isotropic,
                    Some(p) => parse_phase(&c, p)?,
                };
                Medium { extinction, albedo, phase }
            }
        };

        let mut lights = Vec::new();
        let mut profiles: Vec<ProfileRef> = Vec::new();
        for (i, l) in raw.light.iter().enumerate() {
            let position = c.position3(&format!("light[{i}].position"), &l.position)?;
            if too_close_to_eye(position, camera.position) {
                return c.err(
                    l.position.span(),
                    format!(
                        "light[{i}].position is within {MIN_LIGHT_DISTANCE} m of camera.position: every view ray would pass through \
                         the light and its airlight would be infinite; move the light away from the eye"
                    ),
                );
            }
            lights.push(match l.kind.get_ref().as_str() {
                "point" => point_light(&c, i, l, position)?,
                "profile" => profile_light(&c, i, l, position, &mut profiles)?,
                other => {
                    return c.err(l.kind.span(), format!("light[{i}].kind = {other:?} is not supported; use \"point\" or \"profile\""))
                }
            });
        }

        let mut triangles = Vec::new();
        let mut inputs = vec![path.to_path_buf()];
        for (i, m) in raw.mesh.iter().enumerate() {
            let obj = c.existing_file(&format!("mesh[{i}].obj"), &m.obj)?;
            let loaded = mesh::load_obj(&obj)?;
            triangles.extend(loaded.triangles);
            inputs.push(obj);
            inputs.extend(loaded.mtl_files);
        }
        inputs.extend(profiles.iter().map(|p| p.path.clone()));

        Ok(Scene { path: path.to_path_buf(), inputs, width: size[0], height: size[1], camera, medium, lights, profiles, triangles, layers })
    }
}

/// An error if `present`: the key belongs to other light kinds.
fn only_for(c: &Checker, i: usize, l: &RawLight, present: bool, key: &str, kinds: &str) -> Result<()> {
    if present {
        return c.err(l.kind.span(), format!("light[{i}].{key} is only for kind = {kinds}, not {:?}", l.kind.get_ref()));
    }
    Ok(())
}

fn point_light(c: &Checker, i: usize, l: &RawLight, position: [f64; 3]) -> Result<Light> {
    for (present, key) in [(l.profile.is_some(), "profile"), (l.aim.is_some(), "aim"), (l.up.is_some(), "up"), (l.scale.is_some(), "scale")]
    {
        only_for(c, i, l, present, key, "\"profile\"")?;
    }
    let Some(cd) = &l.intensity_cd else {
        return c.err(l.kind.span(), format!("light[{i}] (kind = \"point\") needs intensity_cd = candela, a number or [r, g, b]"));
    };
    let intensity = c.bounded(&format!("light[{i}].intensity_cd"), cd, "intensity is in candela and must be ≥ 0", MAX_CANDELA, " cd")?;
    Ok(Light { position, intensity, emitter: Emitter::Point })
}

/// A profile light; its file is loaded into `profiles` unless an earlier light loaded it.
fn profile_light(c: &Checker, i: usize, l: &RawLight, position: [f64; 3], profiles: &mut Vec<ProfileRef>) -> Result<Light> {
    only_for(c, i, l, l.intensity_cd.is_some(), "intensity_cd", "\"point\" (a profile light's candela come from its file; use scale)")?;
    let Some(file) = &l.profile else {
        return c.err(
            l.kind.span(),
            format!("light[{i}] (kind = \"profile\") needs profile = \"path/to/file.ies\" (or .ldt), relative to the scene file"),
        );
    };
    let Some(aim) = &l.aim else {
        return c
            .err(l.kind.span(), format!("light[{i}] (kind = \"profile\") needs aim = [x, y, z], the direction of the photometric axis"));
    };
    let aim_v = c.direction3(&format!("light[{i}].aim"), aim)?;
    // Default up: the world's, or -z (along the road) for a light aimed straight up or down.
    let up = match &l.up {
        Some(u) => c.direction3(&format!("light[{i}].up"), u)?,
        None if LightFrame::new(aim_v, [0.0, 1.0, 0.0]).is_none() => [0.0, 0.0, -1.0],
        None => [0.0, 1.0, 0.0],
    };
    let Some(frame) = LightFrame::new(aim_v, up) else {
        let span = l.up.as_ref().map(|u| u.span()).unwrap_or(aim.span());
        return c
            .err(span, format!("light[{i}]: aim = {aim_v:?} is zero or parallel to up = {up:?}; give an up vector at an angle to aim"));
    };
    let intensity = match &l.scale {
        Some(s) => c.non_negative(&format!("light[{i}].scale"), s, "scale multiplies the profile's candela and must be ≥ 0")?,
        None => [1.0; 3],
    };
    let profile_path = c.existing_file(&format!("light[{i}].profile"), file)?;
    let index = match profiles.iter().position(|p| p.path == profile_path) {
        Some(k) => k,
        None => {
            let profile = Profile::load(&profile_path)
                .map_err(|e| Error::Profile(format!("{e} (the profile of light[{i}] in {})", c.path.display())))?;
            profiles.push(ProfileRef { path: profile_path, profile: Arc::new(profile) });
            profiles.len() - 1
        }
    };
    let peak = profiles[index].profile.cd.iter().fold(0.0f64, |m, &c| m.max(c));
    if intensity.iter().any(|&s| s * peak > MAX_CANDELA) {
        let span = l.scale.as_ref().map(|s| s.span()).unwrap_or(l.kind.span());
        return c.err(
            span,
            format!("light[{i}].scale = {intensity:?} times the profile's peak {peak:e} cd is above brume's limit of {MAX_CANDELA:e} cd"),
        );
    }
    Ok(Light { position, intensity, emitter: Emitter::Profile { profile: index, frame } })
}

fn parse_phase(c: &Checker, p: &Spanned<RawPhase>) -> Result<Phase> {
    let raw = p.get_ref();
    let phase = match Phase::from_model(&raw.model, raw.g) {
        Ok(phase) => phase,
        Err(message) => return c.err(p.span(), format!("medium.phase: {message}")),
    };
    if raw.g.is_some() && raw.model != "hg" {
        return c.err(p.span(), format!("medium.phase.g is only for model \"hg\", not {:?}", raw.model));
    }
    Ok(phase)
}
