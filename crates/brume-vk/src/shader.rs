//! GLSL to SPIR-V with shaderc. Sources come from a caller-given table of named files (brume
//! embeds `shaders/` in the binary) and from files the caller generates (declarations written
//! from host types), so `#include "x.glsl"` resolves without touching the disk.

use crate::context::Context;
use crate::device::{create, Device};
use crate::error::{Error, Result};
use ash::vk;
use std::sync::Arc;

#[derive(Clone, Copy, Debug)]
pub enum Stage {
    Vertex,
    Fragment,
    Compute,
}

/// A set of named GLSL sources, e.g. built from `include_str!`.
pub struct ShaderSources {
    pub files: &'static [(&'static str, &'static str)],
}

impl ShaderSources {
    pub fn get(&self, name: &str) -> Option<&'static str> {
        self.files.iter().find(|(n, _)| *n == name).map(|(_, s)| *s)
    }
}

/// Compiles `name` from `sources` with the given `#define`s; `generated` are further files,
/// found before `sources` by `#include`.
pub fn compile(
    sources: &ShaderSources,
    name: &str,
    stage: Stage,
    defines: &[(String, String)],
    generated: &[(String, String)],
) -> Result<Vec<u32>> {
    // Compiled once per process for the same inputs (renderers built again, tests).
    static COMPILED: std::sync::Mutex<Vec<(u64, Vec<u32>)>> = std::sync::Mutex::new(Vec::new());
    let key = {
        use std::hash::{Hash, Hasher};
        let mut h = std::collections::hash_map::DefaultHasher::new();
        (name, stage as u32, defines, generated).hash(&mut h);
        sources.files.hash(&mut h);
        h.finish()
    };
    if let Some((_, spirv)) = COMPILED.lock().unwrap_or_else(|p| p.into_inner()).iter().find(|(k, _)| *k == key) {
        return Ok(spirv.clone());
    }
    let err = |message: String| Error::Shader { name: name.to_string(), message };
    let find = |file: &str| -> Option<String> {
        generated.iter().find(|(n, _)| n == file).map(|(_, s)| s.clone()).or_else(|| sources.get(file).map(str::to_string))
    };
    let source = find(name).ok_or_else(|| err("no such shader source".into()))?;
    let compiler = shaderc::Compiler::new().ok_or_else(|| err("shaderc failed to initialise".into()))?;
    let mut options = shaderc::CompileOptions::new().ok_or_else(|| err("shaderc options failed".into()))?;
    options.set_target_env(shaderc::TargetEnv::Vulkan, shaderc::EnvVersion::Vulkan1_2 as u32);
    options.set_optimization_level(shaderc::OptimizationLevel::Performance);
    for (k, v) in defines {
        options.add_macro_definition(k, Some(v));
    }
    options.set_include_callback(|requested, _kind, _from, _depth| {
        find(requested)
            .map(|content| shaderc::ResolvedInclude { resolved_name: requested.to_string(), content })
            .ok_or_else(|| format!("cannot find include {requested:?}"))
    });
    let kind = match stage {
        Stage::Vertex => shaderc::ShaderKind::Vertex,
        Stage::Fragment => shaderc::ShaderKind::Fragment,
        Stage::Compute => shaderc::ShaderKind::Compute,
    };
    let artifact = compiler.compile_into_spirv(&source, kind, name, "main", Some(&options)).map_err(|e| err(e.to_string()))?;
    let spirv = artifact.as_binary().to_vec();
    COMPILED.lock().unwrap_or_else(|p| p.into_inner()).push((key, spirv.clone()));
    Ok(spirv)
}

/// A shader module, destroyed on drop (pipelines do not need it once they are made).
pub struct Module {
    device: Arc<Device>,
    module: vk::ShaderModule,
}

impl Module {
    pub fn new(ctx: &Context, spirv: &[u32]) -> Result<Module> {
        let info = vk::ShaderModuleCreateInfo::default().code(spirv);
        let module = create(ctx.shared(), "shader module", |d| unsafe { d.create_shader_module(&info, None) })?;
        Ok(Module { device: ctx.shared().clone(), module })
    }

    pub fn raw(&self) -> vk::ShaderModule {
        self.module
    }
}

impl Drop for Module {
    fn drop(&mut self) {
        unsafe { self.device.raw().destroy_shader_module(self.module, None) };
    }
}
