//! The probe: the airlight of arbitrary single rays, on the GPU with the renderer's shader code
//! (`shaders/probe.comp` calls `point_airlight` of `airlight.glsl`), and from the f64 integrator.
//! Rays are grouped by phase function; each group gets its shader variant and table.

use brume_render::error::{Error, Result};
use brume_render::gpu::interface::{Interface, Slot};
use brume_render::gpu::layout::ProbeRayGpu;
use brume_render::gpu::program::{self, Program, PROBE_GROUP_SIZE};
use brume_render::methods::{Method, MethodInputs};
use brume_render::scene::LightKind;
use brume_render::tables;
use brume_render::variant::{Layers, Variant};
use brume_tables::reference::point_airlight;
use brume_tables::vec3::{unit, Vec3};
use brume_tables::{Phase, RayLight};
use brume_vk::buffer::barrier_to_host;
use brume_vk::pipeline::{DescriptorSet, Pipeline, Sampler};
use brume_vk::shader::Stage;
use brume_vk::{vk, Buffer, Context, ContextOptions, MemoryLocation};
use serde_json::Value;
use std::path::Path;

/// One ray and one point light in a homogeneous medium.
#[derive(Clone, Debug, PartialEq)]
pub struct ProbeRay {
    pub origin: Vec3,
    /// Need not be unit length.
    pub direction: Vec3,
    /// `f64::INFINITY` for the sky.
    pub distance: f64,
    pub extinction: f64,
    pub albedo: f64,
    pub phase: Phase,
    pub light_position: Vec3,
    pub intensity: f64,
}

impl ProbeRay {
    pub fn geometry(&self) -> RayLight {
        RayLight::new(self.origin, self.direction, self.distance, self.light_position)
    }

    /// The f64 integrator's airlight.
    pub fn reference(&self) -> f64 {
        point_airlight(&self.geometry(), self.extinction, self.extinction * self.albedo, self.intensity, &self.phase).value
    }
}

fn ray_error(index: usize, message: String) -> Error {
    Error::Other(format!("ray {index}: {message}"))
}

fn vec3_of(v: &Value, index: usize, key: &str) -> Result<Vec3> {
    let a = v.as_array().filter(|a| a.len() == 3).ok_or_else(|| ray_error(index, format!("{key} must be an array of three numbers")))?;
    let mut out = [0.0; 3];
    for (i, x) in a.iter().enumerate() {
        out[i] = x.as_f64().filter(|x| x.is_finite()).ok_or_else(|| ray_error(index, format!("{key}[{i}] must be a finite number")))?;
    }
    Ok(out)
}

fn number_of(v: &Value, index: usize, key: &str) -> Result<f64> {
    v.as_f64().filter(|x| x.is_finite()).ok_or_else(|| ray_error(index, format!("{key} must be a finite number")))
}

pub fn parse_phase(v: &Value, index: usize) -> Result<Phase> {
    let model = v.get("model").and_then(Value::as_str).ok_or_else(|| ray_error(index, "phase.model is missing".into()))?;
    Phase::from_model(model, v.get("g").and_then(Value::as_f64)).map_err(|message| ray_error(index, format!("phase: {message}")))
}

/// Parses the probe's JSON (`{"rays": [...]}`, keys as in the README); errors name the ray.
pub fn parse_rays(text: &str) -> Result<Vec<ProbeRay>> {
    let doc: Value = serde_json::from_str(text).map_err(|e| Error::Other(format!("not valid JSON: {e}")))?;
    let rays = doc.get("rays").and_then(Value::as_array).ok_or_else(|| Error::Other("the file needs a \"rays\" array".into()))?;
    rays.iter().enumerate().map(|(i, r)| parse_ray(r, i)).collect()
}

/// Keys a ray may have besides its inputs: a label and the known answer, which the probe ignores
/// (as in `tests/data/reference-rays.json`).
const RAY_ANNOTATIONS: [&str; 3] = ["name", "airlight", "relative_uncertainty"];

/// An error naming the first key of `v` (an object) that is not in `allowed`; a misspelt key
/// must not fall back to a default silently.
fn check_keys(v: &Value, i: usize, what: &str, allowed: &[&str]) -> Result<()> {
    let Some(map) = v.as_object() else { return Err(ray_error(i, format!("{what} must be an object {{...}}"))) };
    if let Some(k) = map.keys().find(|k| !allowed.contains(&k.as_str())) {
        let prefix = if what == "the ray" { String::new() } else { format!("{what}.") };
        return Err(ray_error(i, format!("unknown key {prefix}{k:?} in {what}; the keys are {}", allowed.join(", "))));
    }
    Ok(())
}

fn parse_ray(r: &Value, i: usize) -> Result<ProbeRay> {
    let inputs = ["origin", "direction", "distance", "extinction", "albedo", "phase", "light"];
    check_keys(r, i, "the ray", &[&inputs[..], &RAY_ANNOTATIONS[..]].concat())?;
    if let Some(p) = r.get("phase") {
        check_keys(p, i, "phase", &["model", "g"])?;
    }
    if let Some(l) = r.get("light") {
        check_keys(l, i, "light", &["kind", "position", "intensity_cd"])?;
    }
    let get = |k: &str| r.get(k).ok_or_else(|| ray_error(i, format!("{k} is missing")));
    let origin = vec3_of(get("origin")?, i, "origin")?;
    // Any finite magnitude: normalised in f64 (scaled first, so 1e300 works).
    let direction = unit(vec3_of(get("direction")?, i, "direction")?)
        .ok_or_else(|| ray_error(i, "direction is zero; give a non-zero vector".into()))?;
    let distance = match get("distance")? {
        Value::String(s) if s == "inf" => f64::INFINITY,
        v => number_of(v, i, "distance (a number or \"inf\")")?,
    };
    if distance < 0.0 {
        return Err(ray_error(i, format!("distance = {distance} is negative")));
    }
    let extinction = number_of(get("extinction")?, i, "extinction")?;
    if extinction < 0.0 {
        return Err(ray_error(i, format!("extinction = {extinction} is negative")));
    }
    let albedo = match r.get("albedo") {
        Some(v) => number_of(v, i, "albedo")?,
        None => 1.0,
    };
    if !(0.0..=1.0).contains(&albedo) {
        return Err(ray_error(i, format!("albedo = {albedo} must be in [0, 1]")));
    }
    let phase = match r.get("phase") {
        Some(p) => parse_phase(p, i)?,
        None => Phase::Isotropic,
    };
    let light = get("light")?;
    let kind = light.get("kind").and_then(Value::as_str).unwrap_or("point");
    if kind != "point" {
        return Err(ray_error(i, format!("light.kind {kind:?} is not supported by the probe; use \"point\"")));
    }
    let light_position =
        vec3_of(light.get("position").ok_or_else(|| ray_error(i, "light.position is missing".into()))?, i, "light.position")?;
    let intensity =
        number_of(light.get("intensity_cd").ok_or_else(|| ray_error(i, "light.intensity_cd is missing".into()))?, i, "light.intensity_cd")?;
    if intensity < 0.0 {
        return Err(ray_error(i, format!("light.intensity_cd = {intensity} is negative")));
    }
    // The scene's limits: the GPU works in f32.
    use brume_render::scene::{MAX_CANDELA, MAX_COORDINATE, MAX_EXTINCTION};
    for (key, p) in [("origin", origin), ("light.position", light_position)] {
        if p.iter().any(|c| c.abs() > MAX_COORDINATE) {
            return Err(ray_error(i, format!("{key} = {p:?} is out of range; coordinates must be within ±{MAX_COORDINATE:e} m")));
        }
    }
    if distance.is_finite() && distance > 2.0 * MAX_COORDINATE {
        return Err(ray_error(i, format!("distance = {distance} is out of range; give at most {:e} m, or \"inf\"", 2.0 * MAX_COORDINATE)));
    }
    if extinction > MAX_EXTINCTION {
        return Err(ray_error(i, format!("extinction = {extinction} is above brume's limit of {MAX_EXTINCTION:e} per metre")));
    }
    if intensity > MAX_CANDELA {
        return Err(ray_error(i, format!("light.intensity_cd = {intensity} is above brume's limit of {MAX_CANDELA:e} cd")));
    }
    Ok(ProbeRay { origin, direction, distance, extinction, albedo, phase, light_position, intensity })
}

pub fn load_rays(path: &Path) -> Result<Vec<ProbeRay>> {
    let text = std::fs::read_to_string(path).map_err(|cause| Error::Read { path: path.to_path_buf(), cause })?;
    parse_rays(&text).map_err(|e| Error::Other(format!("{}: {e}", path.display())))
}

/// A device; pipelines are made per phase function (each its own shader variant and table).
pub struct Probe {
    ctx: Context,
}

impl Probe {
    pub fn new(options: &ContextOptions) -> Result<Probe> {
        Ok(Probe { ctx: Context::new(options)? })
    }

    pub fn context(&self) -> &Context {
        &self.ctx
    }

    /// The airlight of every ray, in input order, from the GPU, by the default method.
    pub fn evaluate(&self, rays: &[ProbeRay]) -> Result<Vec<f32>> {
        self.evaluate_with(rays, &Method::default())
    }

    /// The airlight of every ray, in input order, from the GPU, by `method`.
    pub fn evaluate_with(&self, rays: &[ProbeRay], method: &Method) -> Result<Vec<f32>> {
        let mut out = vec![0.0f32; rays.len()];
        let mut phases: Vec<Phase> = Vec::new();
        for r in rays {
            if !phases.contains(&r.phase) {
                phases.push(r.phase);
            }
        }
        for phase in phases {
            let indices: Vec<usize> = (0..rays.len()).filter(|&i| rays[i].phase == phase).collect();
            let group: Vec<&ProbeRay> = indices.iter().map(|&i| &rays[i]).collect();
            let values = self.evaluate_group(phase, &group, method)?;
            for (k, &i) in indices.iter().enumerate() {
                out[i] = values[k];
            }
        }
        Ok(out)
    }

    fn evaluate_group(&self, phase: Phase, rays: &[&ProbeRay], method: &Method) -> Result<Vec<f32>> {
        let ctx = &self.ctx;
        // The variant of a grey scene with point lights of this phase function.
        let variant = Variant {
            prune: true,
            scatter: true,
            phases: vec![phase],
            phase_layer: 0,
            grey: true,
            light_kinds: vec![LightKind::Point],
            profiles: 0,
            web_systems: Vec::new(),
            layers: Layers::ALL,
            no_scatter_reason: None,
            method: method.clone(),
            compositor: false,
            cull: None,
        };
        let inputs =
            MethodInputs { phases: &variant.phases, profiles: &[], kinds: &variant.light_kinds, profile_lights: 0, pixel_records: false };
        let resources = method.imp().resources(&inputs);
        let c = vk::ShaderStageFlags::COMPUTE;
        let mut interface = Interface::new();
        interface.add("rays", Slot::ReadBuffer { element: "ProbeRayGpu" }, c).add("results", Slot::WriteBuffer { element: "float" }, c);
        for r in &resources {
            interface.add(r.name, r.data.slot(), c);
        }
        let mut defines = program::variant_defines(&variant);
        defines.extend(method.imp().defines(&inputs));
        let prog = Program {
            defines,
            generated: vec![
                ("interface.glsl".into(), program::interface_glsl(&interface)),
                ("method.glsl".into(), program::method_glsl(method, &variant.light_kinds)),
            ],
        };
        let spirv = prog.compile("probe.comp", Stage::Compute)?;
        let data: Vec<ProbeRayGpu> = rays
            .iter()
            .map(|r| {
                let g = r.geometry();
                let s = if g.d.is_finite() { g.d - g.tp } else { f64::INFINITY };
                ProbeRayGpu {
                    geometry: [g.tp as f32, g.h as f32, g.r0 as f32, g.d as f32],
                    end: [s as f32, g.r1 as f32, 0.0, 0.0],
                    medium: [r.intensity as f32, r.extinction as f32, (r.extinction * r.albedo) as f32, 0.0],
                }
            })
            .collect();
        let layout = interface.layout(ctx)?;
        let set = DescriptorSet::new(ctx, &layout)?;
        let pipeline = Pipeline::compute(ctx, &spirv, &layout, 4)?;
        let input = Buffer::storage_with(ctx, "probe rays", &data)?;
        let output =
            Buffer::new(ctx, "probe results", (rays.len() * 4) as u64, vk::BufferUsageFlags::STORAGE_BUFFER, MemoryLocation::GpuToCpu)?;
        let sampler = Sampler::nearest_clamped(ctx)?;
        let mut uploaded = Vec::new();
        for r in &resources {
            uploaded.push((r.name, tables::upload(ctx, r)?));
        }
        set.write_buffer(interface.binding("rays"), input.raw());
        set.write_buffer(interface.binding("results"), output.raw());
        for (name, table) in &uploaded {
            table.bind(&set, interface.binding(name), sampler.raw());
        }
        let count = rays.len() as u32;
        ctx.one_shot(|d, cb| unsafe {
            pipeline.bind(d, cb, set.raw());
            d.cmd_push_constants(cb, pipeline.layout(), c, 0, &count.to_le_bytes());
            d.cmd_dispatch(cb, count.div_ceil(PROBE_GROUP_SIZE), 1, 1);
            barrier_to_host(d, cb, vk::PipelineStageFlags::COMPUTE_SHADER, vk::AccessFlags::SHADER_WRITE);
        })?;
        Ok(output.read::<f32>(rays.len())?)
    }
}

/// GPU value, reference and their relative error, with the rule for values below f32's reach:
/// a reference under `UNDERFLOW` cd/m² counts as exact when the GPU gives under `UNDERFLOW` too.
pub const UNDERFLOW: f64 = 1e-30;

pub fn relative_error(gpu: f32, reference: f64) -> f64 {
    let g = gpu as f64;
    if !g.is_finite() {
        return f64::INFINITY;
    }
    if reference.abs() < UNDERFLOW {
        return if g.abs() < UNDERFLOW { 0.0 } else { f64::INFINITY };
    }
    ((g - reference) / reference).abs()
}
