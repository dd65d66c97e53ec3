//! The GLSL sources of `shaders/`, embedded in the binary so that brume runs from anywhere.

use brume_vk::shader::ShaderSources;

pub static SOURCES: ShaderSources = ShaderSources {
    files: &[
        ("constants.glsl", include_str!("../../../shaders/constants.glsl")),
        ("probe.comp", include_str!("../../../shaders/probe.comp")),
        ("frame.glsl", include_str!("../../../shaders/frame.glsl")),
        ("phase.glsl", include_str!("../../../shaders/phase.glsl")),
        ("airlight.glsl", include_str!("../../../shaders/airlight.glsl")),
        ("point_table.glsl", include_str!("../../../shaders/point_table.glsl")),
        ("method_march.glsl", include_str!("../../../shaders/method_march.glsl")),
        ("method_quad.glsl", include_str!("../../../shaders/method_quad.glsl")),
        ("profile_circles.glsl", include_str!("../../../shaders/profile_circles.glsl")),
        ("profile_cells.glsl", include_str!("../../../shaders/profile_cells.glsl")),
        ("profile.glsl", include_str!("../../../shaders/profile.glsl")),
        ("method_paper.glsl", include_str!("../../../shaders/method_paper.glsl")),
        ("raster.vert", include_str!("../../../shaders/raster.vert")),
        ("raster.frag", include_str!("../../../shaders/raster.frag")),
        ("scatter.comp", include_str!("../../../shaders/scatter.comp")),
        ("floor.comp", include_str!("../../../shaders/floor.comp")),
    ],
};
