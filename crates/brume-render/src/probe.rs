//! The probe: the airlight of arbitrary single rays, on the GPU with the renderer's shader code
//! (`shaders/probe.comp` calls `point_airlight` of `airlight.glsl`), and from the f64 integrator.
//! Rays are grouped by phase function; each group gets its shader variant and table.

use crate::error::{Error, Result};
use crate::method::Method;
use crate::scatter;
use crate::shaders::SOURCES;
use crate::tables;
use brume_tables::reference::point_airlight;
use brume_tables::vec3::{norm, Vec3};
use brume_tables::{Phase, RayLight};
use brume_vk::buffer::barrier_to_host;
use brume_vk::pipeline::{Binding, DescriptorSet, Pipeline};
use brume_vk::shader::{self, Stage};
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

fn parse_ray(r: &Value, i: usize) -> Result<ProbeRay> {
    let get = |k: &str| r.get(k).ok_or_else(|| ray_error(i, format!("{k} is missing")));
    let origin = vec3_of(get("origin")?, i, "origin")?;
    let direction = vec3_of(get("direction")?, i, "direction")?;
    if norm(direction) == 0.0 || !norm(direction).is_finite() {
        return Err(ray_error(i, "direction is zero; give a non-zero vector".into()));
    }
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
    Ok(ProbeRay { origin, direction, distance, extinction, albedo, phase, light_position, intensity })
}

pub fn load_rays(path: &Path) -> Result<Vec<ProbeRay>> {
    let text = std::fs::read_to_string(path).map_err(|source| Error::Read { path: path.to_path_buf(), source })?;
    parse_rays(&text).map_err(|e| Error::Other(format!("{}: {e}", path.display())))
}

/// Floats per ray in the GPU buffer (three vec4).
const RAY_FLOATS: usize = 12;

/// A device and the probe shader's descriptor layout; pipelines are made per phase function.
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
        let method_tables = tables::for_method(method, &[phase]);
        let variant = crate::variant::Variant {
            prune: true,
            scatter: true,
            phases: vec![phase],
            phase_layer: 0,
            grey: true,
            light_kinds: vec!["point"],
            profiles: 0,
            layers: crate::variant::Layers::ALL,
            no_scatter_reason: None,
            method: *method,
        };
        let layout = method_tables.as_ref().and_then(|t| t.layout);
        let spirv = shader::compile(&SOURCES, "probe.comp", Stage::Compute, &scatter::defines(&variant, layout.as_ref()))?;
        let mut data = Vec::with_capacity(rays.len() * RAY_FLOATS);
        for r in rays {
            let g = r.geometry();
            data.extend([g.tp as f32, g.h as f32, g.r0 as f32, g.d as f32]);
            let s = if g.d.is_finite() { g.d - g.tp } else { f64::INFINITY };
            data.extend([s as f32, g.r1 as f32, 0.0, 0.0]);
            data.extend([r.intensity as f32, r.extinction as f32, (r.extinction * r.albedo) as f32, 0.0]);
        }
        let c = vk::ShaderStageFlags::COMPUTE;
        let storage = |binding| Binding { binding, ty: vk::DescriptorType::STORAGE_BUFFER, stages: c };
        let mut bindings = vec![storage(0), storage(1)];
        if method_tables.is_some() {
            bindings.push(Binding { binding: 2, ty: vk::DescriptorType::COMBINED_IMAGE_SAMPLER, stages: c });
        }
        let set = DescriptorSet::new(ctx, &bindings)?;
        let pipeline = Pipeline::compute(ctx, &spirv, set.layout, 4)?;
        let mut input =
            Buffer::new(ctx, "probe rays", (data.len() * 4) as u64, vk::BufferUsageFlags::STORAGE_BUFFER, MemoryLocation::CpuToGpu)?;
        let output =
            Buffer::new(ctx, "probe results", (rays.len() * 4) as u64, vk::BufferUsageFlags::STORAGE_BUFFER, MemoryLocation::GpuToCpu)?;
        let mut image = match &method_tables {
            Some(t) => Some(t.upload(ctx)?),
            None => None,
        };
        let sampler = unsafe { ctx.device.create_sampler(&vk::SamplerCreateInfo::default(), None) }?;
        let result = (|| {
            input.write(&data)?;
            set.write_buffer(ctx, 0, input.buffer);
            set.write_buffer(ctx, 1, output.buffer);
            if let Some(image) = &image {
                set.write_image(ctx, 2, image.view, vk::ImageLayout::SHADER_READ_ONLY_OPTIMAL, sampler);
            }
            let count = rays.len() as u32;
            ctx.one_shot(|d, cb| unsafe {
                pipeline.bind(d, cb, set.set);
                d.cmd_push_constants(cb, pipeline.layout, c, 0, &count.to_le_bytes());
                d.cmd_dispatch(cb, count.div_ceil(64), 1, 1);
                barrier_to_host(d, cb, vk::PipelineStageFlags::COMPUTE_SHADER, vk::AccessFlags::SHADER_WRITE);
            })?;
            output.read::<f32>(rays.len()).map_err(Error::from)
        })();
        unsafe { ctx.device.destroy_sampler(sampler, None) };
        if let Some(image) = &mut image {
            image.destroy(ctx);
        }
        input.destroy(ctx);
        let mut output = output;
        output.destroy(ctx);
        pipeline.destroy(ctx);
        set.destroy(ctx);
        result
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
