//! The compute scatter pass (and the trivial floor pass that `brume bench` compares it with).
//! Shader variants are selected by macro definitions derived from the scene: the phase
//! function and the table's grid.

use crate::error::Result;
use crate::shaders::SOURCES;
use crate::variant::Variant;
use brume_tables::great_circle::CircleLayout;
use brume_tables::tail::TailLayout;
use brume_vk::pipeline::{Binding, DescriptorSet, Pipeline};
use brume_vk::shader::{self, Stage};
use brume_vk::{vk, Context};

pub const GROUP_SIZE: u32 = 8;

/// Binding of the method's table (tail or paper coefficients), when it has one.
pub const TABLE_BINDING: u32 = 3;

/// Binding of the profile webs, and of their great-circle tables (`dn` method).
pub const PROFILE_BINDING: u32 = 6;
pub const CIRCLE_BINDING: u32 = 7;

/// Bindings of `scatter.comp`; `floor.comp` uses 0, 1 and 5 of the same set. Methods without a
/// table (march, quad) have no binding 3; scenes without profile lights no 6 or 7.
pub fn bindings(uses_table: bool, profiles: bool, circles: bool) -> Vec<Binding> {
    let c = vk::ShaderStageFlags::COMPUTE;
    let b = |binding, ty| Binding { binding, ty, stages: c };
    let mut v = vec![
        b(0, vk::DescriptorType::STORAGE_BUFFER),
        b(1, vk::DescriptorType::COMBINED_IMAGE_SAMPLER),
        b(2, vk::DescriptorType::COMBINED_IMAGE_SAMPLER),
        b(4, vk::DescriptorType::STORAGE_IMAGE),
        b(5, vk::DescriptorType::STORAGE_IMAGE),
    ];
    if uses_table {
        v.push(b(TABLE_BINDING, vk::DescriptorType::COMBINED_IMAGE_SAMPLER));
    }
    if profiles {
        v.push(b(PROFILE_BINDING, vk::DescriptorType::STORAGE_BUFFER));
    }
    if circles {
        v.push(b(CIRCLE_BINDING, vk::DescriptorType::STORAGE_BUFFER));
    }
    v
}

/// Macro definitions for the scatter shader of a variant: its method, its phase function (or
/// all of them, chosen at run time), the tail table's grid (table method), and the grey path.
pub fn defines(variant: &Variant, layout: Option<&TailLayout>) -> Vec<(String, String)> {
    let (model, g, layer) = if variant.prune {
        let p = variant.phases[0];
        (p.shader_id().to_string(), p.g(), "0".to_string())
    } else {
        ("5".to_string(), 0.0, "int(frame.phase.z)".to_string())
    };
    let mut defines = vec![("PHASE_MODEL".into(), model), ("PHASE_G".into(), format!("{g:.9}")), ("TAIL_LAYER".into(), layer)];
    defines.extend(variant.method.defines());
    defines.extend(light_defines(variant));
    if variant.uses_circle_tables() {
        let l = CircleLayout::DEFAULT;
        defines.extend([("DN_NN".into(), l.n_normal.to_string()), ("DN_NPSI".into(), l.n_psi.to_string())]);
    }
    let Some(layout) = layout else {
        if variant.grey {
            defines.push(("GREY_MEDIUM".into(), "1".into()));
        }
        return defines;
    };
    defines.extend([
        ("TAIL_NT".into(), layout.n_t.to_string()),
        ("TAIL_NA".into(), layout.n_a.to_string()),
        ("TAIL_LN_T_MIN".into(), format!("{:.9}", layout.ln_t_min)),
        ("TAIL_LN_T_LO".into(), format!("{:.9}", layout.ln_t_inner_lo)),
        ("TAIL_LN_T_HI".into(), format!("{:.9}", layout.ln_t_inner_hi)),
        ("TAIL_RHO_IN".into(), format!("{:.9}", layout.rho_inner)),
        ("TAIL_RHO_OUT".into(), format!("{:.9}", layout.rho_outer)),
        ("TAIL_LN_A_MIN".into(), format!("{:.9}", layout.ln_a_min)),
        ("TAIL_LN_A_MAX".into(), format!("{:.9}", layout.ln_a_max)),
    ]);
    if variant.grey {
        defines.push(("GREY_MEDIUM".into(), "1".into()));
    }
    defines
}

/// POINT_LIGHTS and PROFILE_LIGHTS for the light kinds a variant compiles.
pub fn light_defines(variant: &Variant) -> Vec<(String, String)> {
    [("point", "POINT_LIGHTS"), ("profile", "PROFILE_LIGHTS")]
        .into_iter()
        .filter(|(kind, _)| variant.has_kind(kind))
        .map(|(_, name)| (name.to_string(), "1".to_string()))
        .collect()
}

pub struct ScatterPass {
    pub set: DescriptorSet,
    pub scatter: Pipeline,
    pub floor: Pipeline,
}

/// SPIR-V of the scatter and floor passes.
pub struct ScatterShaders {
    pub scatter: Vec<u32>,
    pub floor: Vec<u32>,
}

impl ScatterShaders {
    pub fn compile(variant: &Variant, layout: Option<&TailLayout>) -> Result<ScatterShaders> {
        Ok(ScatterShaders {
            scatter: shader::compile(&SOURCES, "scatter.comp", Stage::Compute, &defines(variant, layout))?,
            floor: shader::compile(&SOURCES, "floor.comp", Stage::Compute, &[])?,
        })
    }
}

impl ScatterPass {
    pub fn new(ctx: &Context, shaders: &ScatterShaders, variant: &Variant, uses_table: bool) -> Result<ScatterPass> {
        let set = DescriptorSet::new(ctx, &bindings(uses_table, variant.has_kind("profile"), variant.uses_circle_tables()))?;
        let scatter = Pipeline::compute(ctx, &shaders.scatter, set.layout, 0)?;
        let floor = Pipeline::compute(ctx, &shaders.floor, set.layout, 0)?;
        Ok(ScatterPass { set, scatter, floor })
    }

    pub fn dispatch(&self, device: &ash::Device, cb: vk::CommandBuffer, pipeline: &Pipeline, extent: vk::Extent2D) {
        pipeline.bind(device, cb, self.set.set);
        unsafe { device.cmd_dispatch(cb, extent.width.div_ceil(GROUP_SIZE), extent.height.div_ceil(GROUP_SIZE), 1) };
    }

    pub fn destroy(&self, ctx: &Context) {
        self.scatter.destroy(ctx);
        self.floor.destroy(ctx);
        self.set.destroy(ctx);
    }
}
