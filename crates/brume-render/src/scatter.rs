//! The compute scatter pass (and the trivial floor pass that `brume bench` compares it with).
//! Shader variants are selected by macro definitions derived from the scene: the phase
//! function and the table's grid.

use crate::error::Result;
use crate::shaders::SOURCES;
use crate::variant::Variant;
use brume_tables::tail::TailLayout;
use brume_vk::pipeline::{Binding, DescriptorSet, Pipeline};
use brume_vk::shader::{self, Stage};
use brume_vk::{vk, Context};

pub const GROUP_SIZE: u32 = 8;

/// Bindings of `scatter.comp`; `floor.comp` uses 0, 1 and 5 of the same set.
pub fn bindings() -> Vec<Binding> {
    let c = vk::ShaderStageFlags::COMPUTE;
    let sampled = Binding { ty: vk::DescriptorType::COMBINED_IMAGE_SAMPLER, stages: c };
    let storage = Binding { ty: vk::DescriptorType::STORAGE_IMAGE, stages: c };
    vec![Binding { ty: vk::DescriptorType::STORAGE_BUFFER, stages: c }, sampled, sampled, sampled, storage, storage]
}

/// Macro definitions for the scatter shader of a variant: its phase function (or all of them,
/// chosen at run time), the table's grid, and the grey-medium path.
pub fn defines(variant: &Variant, layout: &TailLayout) -> Vec<(String, String)> {
    let (model, g, layer) = if variant.prune {
        let p = variant.phases[0];
        (p.shader_id().to_string(), p.g(), "0".to_string())
    } else {
        ("5".to_string(), 0.0, "int(frame.phase.z)".to_string())
    };
    let mut defines = vec![
        ("PHASE_MODEL".into(), model),
        ("PHASE_G".into(), format!("{g:.9}")),
        ("TAIL_LAYER".into(), layer),
        ("TAIL_NT".into(), layout.n_t.to_string()),
        ("TAIL_NA".into(), layout.n_a.to_string()),
        ("TAIL_LN_T_MIN".into(), format!("{:.9}", layout.ln_t_min)),
        ("TAIL_LN_T_LO".into(), format!("{:.9}", layout.ln_t_inner_lo)),
        ("TAIL_LN_T_HI".into(), format!("{:.9}", layout.ln_t_inner_hi)),
        ("TAIL_RHO_IN".into(), format!("{:.9}", layout.rho_inner)),
        ("TAIL_RHO_OUT".into(), format!("{:.9}", layout.rho_outer)),
        ("TAIL_STEP_W".into(), format!("{:.9}", layout.step_width)),
        ("TAIL_X0".into(), format!("{:.9}", layout.column_offset())),
        ("TAIL_LN_A_MIN".into(), format!("{:.9}", layout.ln_a_min)),
        ("TAIL_LN_A_MAX".into(), format!("{:.9}", layout.ln_a_max)),
    ];
    if variant.grey {
        defines.push(("GREY_MEDIUM".into(), "1".into()));
    }
    defines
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
    pub fn compile(variant: &Variant, layout: &TailLayout) -> Result<ScatterShaders> {
        Ok(ScatterShaders {
            scatter: shader::compile(&SOURCES, "scatter.comp", Stage::Compute, &defines(variant, layout))?,
            floor: shader::compile(&SOURCES, "floor.comp", Stage::Compute, &[])?,
        })
    }
}

impl ScatterPass {
    pub fn new(ctx: &Context, shaders: &ScatterShaders) -> Result<ScatterPass> {
        let set = DescriptorSet::new(ctx, &bindings())?;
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
