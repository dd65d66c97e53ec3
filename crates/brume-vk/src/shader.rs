//! GLSL to SPIR-V with shaderc. Sources come from a caller-given table of named files (brume
//! embeds `shaders/` in the binary), so `#include "x.glsl"` resolves without touching the disk.

use crate::context::Context;
use crate::error::{Error, Result};
use ash::vk;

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

/// Compiles `name` from `sources` with the given `#define`s.
pub fn compile(sources: &ShaderSources, name: &str, stage: Stage, defines: &[(String, String)]) -> Result<Vec<u32>> {
    let err = |message: String| Error::Shader { name: name.to_string(), message };
    let source = sources.get(name).ok_or_else(|| err("no such shader source".into()))?;
    let compiler = shaderc::Compiler::new().ok_or_else(|| err("shaderc failed to initialise".into()))?;
    let mut options = shaderc::CompileOptions::new().ok_or_else(|| err("shaderc options failed".into()))?;
    options.set_target_env(shaderc::TargetEnv::Vulkan, shaderc::EnvVersion::Vulkan1_2 as u32);
    options.set_optimization_level(shaderc::OptimizationLevel::Performance);
    for (k, v) in defines {
        options.add_macro_definition(k, Some(v));
    }
    options.set_include_callback(|requested, _kind, _from, _depth| {
        sources
            .get(requested)
            .map(|content| shaderc::ResolvedInclude { resolved_name: requested.to_string(), content: content.to_string() })
            .ok_or_else(|| format!("cannot find include {requested:?}"))
    });
    let kind = match stage {
        Stage::Vertex => shaderc::ShaderKind::Vertex,
        Stage::Fragment => shaderc::ShaderKind::Fragment,
        Stage::Compute => shaderc::ShaderKind::Compute,
    };
    let artifact = compiler.compile_into_spirv(source, kind, name, "main", Some(&options)).map_err(|e| err(e.to_string()))?;
    Ok(artifact.as_binary().to_vec())
}

pub fn create_module(ctx: &Context, spirv: &[u32]) -> Result<vk::ShaderModule> {
    let info = vk::ShaderModuleCreateInfo::default().code(spirv);
    Ok(unsafe { ctx.device.create_shader_module(&info, None) }?)
}
