//! Descriptor set layouts, pipeline layouts, and compute and graphics pipelines.

use crate::context::Context;
use crate::error::Result;
use crate::shader;
use ash::vk;

/// One descriptor binding: its number, its type and the stages that see it.
#[derive(Clone, Copy)]
pub struct Binding {
    pub binding: u32,
    pub ty: vk::DescriptorType,
    pub stages: vk::ShaderStageFlags,
}

/// A descriptor set layout and one set of it, allocated from its own pool.
pub struct DescriptorSet {
    pub layout: vk::DescriptorSetLayout,
    pub pool: vk::DescriptorPool,
    pub set: vk::DescriptorSet,
    pub bindings: Vec<Binding>,
}

impl DescriptorSet {
    pub fn new(ctx: &Context, bindings: &[Binding]) -> Result<DescriptorSet> {
        let layout_bindings: Vec<_> = bindings
            .iter()
            .map(|b| {
                vk::DescriptorSetLayoutBinding::default().binding(b.binding).descriptor_type(b.ty).descriptor_count(1).stage_flags(b.stages)
            })
            .collect();
        let info = vk::DescriptorSetLayoutCreateInfo::default().bindings(&layout_bindings);
        let layout = unsafe { ctx.device.create_descriptor_set_layout(&info, None) }?;
        let sizes: Vec<_> = bindings.iter().map(|b| vk::DescriptorPoolSize { ty: b.ty, descriptor_count: 1 }).collect();
        let pool_info = vk::DescriptorPoolCreateInfo::default().max_sets(1).pool_sizes(&sizes);
        let pool = unsafe { ctx.device.create_descriptor_pool(&pool_info, None) }?;
        let layouts = [layout];
        let alloc = vk::DescriptorSetAllocateInfo::default().descriptor_pool(pool).set_layouts(&layouts);
        let set = unsafe { ctx.device.allocate_descriptor_sets(&alloc) }?[0];
        Ok(DescriptorSet { layout, pool, set, bindings: bindings.to_vec() })
    }

    fn ty(&self, binding: u32) -> vk::DescriptorType {
        self.bindings.iter().find(|b| b.binding == binding).map(|b| b.ty).expect("binding in the layout")
    }

    pub fn write_buffer(&self, ctx: &Context, binding: u32, buffer: vk::Buffer) {
        let info = [vk::DescriptorBufferInfo { buffer, offset: 0, range: vk::WHOLE_SIZE }];
        let write =
            vk::WriteDescriptorSet::default().dst_set(self.set).dst_binding(binding).descriptor_type(self.ty(binding)).buffer_info(&info);
        unsafe { ctx.device.update_descriptor_sets(&[write], &[]) };
    }

    pub fn write_image(&self, ctx: &Context, binding: u32, view: vk::ImageView, layout: vk::ImageLayout, sampler: vk::Sampler) {
        let info = [vk::DescriptorImageInfo { sampler, image_view: view, image_layout: layout }];
        let write =
            vk::WriteDescriptorSet::default().dst_set(self.set).dst_binding(binding).descriptor_type(self.ty(binding)).image_info(&info);
        unsafe { ctx.device.update_descriptor_sets(&[write], &[]) };
    }

    pub fn destroy(&self, ctx: &Context) {
        unsafe {
            ctx.device.destroy_descriptor_pool(self.pool, None);
            ctx.device.destroy_descriptor_set_layout(self.layout, None);
        }
    }
}

pub struct Pipeline {
    pub pipeline: vk::Pipeline,
    pub layout: vk::PipelineLayout,
    pub bind_point: vk::PipelineBindPoint,
    /// Size of the SPIR-V it was built from, in bytes (what the shaders cost to carry).
    pub spirv_bytes: usize,
}

impl Pipeline {
    pub fn compute(ctx: &Context, spirv: &[u32], set_layout: vk::DescriptorSetLayout, push_bytes: u32) -> Result<Pipeline> {
        let layout = pipeline_layout(ctx, set_layout, push_bytes, vk::ShaderStageFlags::COMPUTE)?;
        let module = shader::create_module(ctx, spirv)?;
        let stage = vk::PipelineShaderStageCreateInfo::default().stage(vk::ShaderStageFlags::COMPUTE).module(module).name(c"main");
        let info = [vk::ComputePipelineCreateInfo::default().stage(stage).layout(layout)];
        let result = unsafe { ctx.device.create_compute_pipelines(vk::PipelineCache::null(), &info, None) };
        unsafe { ctx.device.destroy_shader_module(module, None) };
        let pipeline = result.map_err(|(_, e)| e)?[0];
        Ok(Pipeline { pipeline, layout, bind_point: vk::PipelineBindPoint::COMPUTE, spirv_bytes: spirv.len() * 4 })
    }

    pub fn graphics(ctx: &Context, desc: &GraphicsDesc) -> Result<Pipeline> {
        let layout = pipeline_layout(ctx, desc.set_layout, desc.push_bytes, vk::ShaderStageFlags::VERTEX | vk::ShaderStageFlags::FRAGMENT)?;
        let vs = shader::create_module(ctx, desc.vertex_spirv)?;
        let fs = shader::create_module(ctx, desc.fragment_spirv)?;
        let stages = [
            vk::PipelineShaderStageCreateInfo::default().stage(vk::ShaderStageFlags::VERTEX).module(vs).name(c"main"),
            vk::PipelineShaderStageCreateInfo::default().stage(vk::ShaderStageFlags::FRAGMENT).module(fs).name(c"main"),
        ];
        let vertex_bindings =
            [vk::VertexInputBindingDescription { binding: 0, stride: desc.vertex_stride, input_rate: vk::VertexInputRate::VERTEX }];
        let vertex_input = vk::PipelineVertexInputStateCreateInfo::default()
            .vertex_binding_descriptions(&vertex_bindings)
            .vertex_attribute_descriptions(desc.vertex_attributes);
        let assembly = vk::PipelineInputAssemblyStateCreateInfo::default().topology(vk::PrimitiveTopology::TRIANGLE_LIST);
        let viewport = [vk::Viewport {
            x: 0.0,
            y: 0.0,
            width: desc.extent.width as f32,
            height: desc.extent.height as f32,
            min_depth: 0.0,
            max_depth: 1.0,
        }];
        let scissor = [vk::Rect2D { offset: vk::Offset2D { x: 0, y: 0 }, extent: desc.extent }];
        let viewport_state = vk::PipelineViewportStateCreateInfo::default().viewports(&viewport).scissors(&scissor);
        let raster = vk::PipelineRasterizationStateCreateInfo::default()
            .polygon_mode(vk::PolygonMode::FILL)
            .cull_mode(vk::CullModeFlags::NONE)
            .front_face(vk::FrontFace::COUNTER_CLOCKWISE)
            .line_width(1.0);
        let multisample = vk::PipelineMultisampleStateCreateInfo::default().rasterization_samples(vk::SampleCountFlags::TYPE_1);
        let depth = vk::PipelineDepthStencilStateCreateInfo::default()
            .depth_test_enable(true)
            .depth_write_enable(true)
            .depth_compare_op(desc.depth_compare);
        let blend_attachment = [vk::PipelineColorBlendAttachmentState::default().color_write_mask(vk::ColorComponentFlags::RGBA)];
        let blend = vk::PipelineColorBlendStateCreateInfo::default().attachments(&blend_attachment);
        let info = [vk::GraphicsPipelineCreateInfo::default()
            .stages(&stages)
            .vertex_input_state(&vertex_input)
            .input_assembly_state(&assembly)
            .viewport_state(&viewport_state)
            .rasterization_state(&raster)
            .multisample_state(&multisample)
            .depth_stencil_state(&depth)
            .color_blend_state(&blend)
            .layout(layout)
            .render_pass(desc.render_pass)
            .subpass(0)];
        let result = unsafe { ctx.device.create_graphics_pipelines(vk::PipelineCache::null(), &info, None) };
        unsafe {
            ctx.device.destroy_shader_module(vs, None);
            ctx.device.destroy_shader_module(fs, None);
        }
        let pipeline = result.map_err(|(_, e)| e)?[0];
        Ok(Pipeline {
            pipeline,
            layout,
            bind_point: vk::PipelineBindPoint::GRAPHICS,
            spirv_bytes: (desc.vertex_spirv.len() + desc.fragment_spirv.len()) * 4,
        })
    }

    pub fn bind(&self, device: &ash::Device, cb: vk::CommandBuffer, set: vk::DescriptorSet) {
        unsafe {
            device.cmd_bind_pipeline(cb, self.bind_point, self.pipeline);
            device.cmd_bind_descriptor_sets(cb, self.bind_point, self.layout, 0, &[set], &[]);
        }
    }

    pub fn destroy(&self, ctx: &Context) {
        unsafe {
            ctx.device.destroy_pipeline(self.pipeline, None);
            ctx.device.destroy_pipeline_layout(self.layout, None);
        }
    }
}

/// What a single-subpass graphics pipeline is made of.
pub struct GraphicsDesc<'a> {
    pub vertex_spirv: &'a [u32],
    pub fragment_spirv: &'a [u32],
    pub vertex_stride: u32,
    pub vertex_attributes: &'a [vk::VertexInputAttributeDescription],
    pub set_layout: vk::DescriptorSetLayout,
    pub push_bytes: u32,
    pub render_pass: vk::RenderPass,
    pub extent: vk::Extent2D,
    pub depth_compare: vk::CompareOp,
}

fn pipeline_layout(
    ctx: &Context,
    set_layout: vk::DescriptorSetLayout,
    push_bytes: u32,
    stages: vk::ShaderStageFlags,
) -> Result<vk::PipelineLayout> {
    let set_layouts = [set_layout];
    let ranges = [vk::PushConstantRange { stage_flags: stages, offset: 0, size: push_bytes }];
    let mut info = vk::PipelineLayoutCreateInfo::default().set_layouts(&set_layouts);
    if push_bytes > 0 {
        info = info.push_constant_ranges(&ranges);
    }
    Ok(unsafe { ctx.device.create_pipeline_layout(&info, None) }?)
}
