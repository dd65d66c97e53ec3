//! The GLSL sources of `shaders/`, embedded in the binary so that brume runs from anywhere.

use brume_vk::shader::ShaderSources;

pub static SOURCES: ShaderSources = ShaderSources {
    files: &[
        ("constants.glsl", include_str!("../../../shaders/constants.glsl")),
        ("probe.comp", include_str!("../../../shaders/probe.comp")),
        ("frame.glsl", include_str!("../../../shaders/frame.glsl")),
        ("phase.glsl", include_str!("../../../shaders/phase.glsl")),
        ("tail.glsl", include_str!("../../../shaders/tail.glsl")),
        ("raster.vert", include_str!("../../../shaders/raster.vert")),
        ("raster.frag", include_str!("../../../shaders/raster.frag")),
        ("scatter.comp", include_str!("../../../shaders/scatter.comp")),
        ("floor.comp", include_str!("../../../shaders/floor.comp")),
    ],
};
