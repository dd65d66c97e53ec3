//! The GLSL sources of `shaders/`, embedded in the binary so that brume runs from anywhere
//! (the list is written by `build.rs`: every file of the folder).

use brume_vk::shader::ShaderSources;

pub static SOURCES: ShaderSources = ShaderSources { files: include!(concat!(env!("OUT_DIR"), "/shader_sources.rs")) };
