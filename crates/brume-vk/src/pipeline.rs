//! Descriptor set layouts and sets, pipeline layouts, compute and graphics pipelines, render
//! passes, framebuffers and samplers; each destroys itself on drop.

use crate::context::Context;
use crate::device::{create, Device};
use crate::error::Result;
use crate::shader;
use ash::vk;
use std::sync::Arc;

/// One descriptor binding: its number, its type and the stages that see it.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Binding {
    pub binding: u32,
    pub ty: vk::DescriptorType,
    pub stages: vk::ShaderStageFlags,
    /// Descriptors in the binding (an array in GLSL when above 1).
    pub count: u32,
}

/// A descriptor set layout; sets and pipeline layouts keep it alive.
pub struct DescriptorLayout {
    device: Arc<Device>,
    layout: vk::DescriptorSetLayout,
    bindings: Vec<Binding>,
}

impl DescriptorLayout {
    pub fn new(ctx: &Context, bindings: &[Binding]) -> Result<Arc<DescriptorLayout>> {
        let layout_bindings: Vec<_> = bindings
            .iter()
            .map(|b| {
                vk::DescriptorSetLayoutBinding::default()
                    .binding(b.binding)
                    .descriptor_type(b.ty)
                    .descriptor_count(b.count)
                    .stage_flags(b.stages)
            })
            .collect();
        let info = vk::DescriptorSetLayoutCreateInfo::default().bindings(&layout_bindings);
        let layout = create(ctx.shared(), "descriptor set layout", |d| unsafe { d.create_descriptor_set_layout(&info, None) })?;
        Ok(Arc::new(DescriptorLayout { device: ctx.shared().clone(), layout, bindings: bindings.to_vec() }))
    }

    pub fn raw(&self) -> vk::DescriptorSetLayout {
        self.layout
    }

    pub fn bindings(&self) -> &[Binding] {
        &self.bindings
    }
}

impl Drop for DescriptorLayout {
    fn drop(&mut self) {
        unsafe { self.device.raw().destroy_descriptor_set_layout(self.layout, None) };
    }
}

/// One descriptor set of a layout, allocated from its own pool.
pub struct DescriptorSet {
    layout: Arc<DescriptorLayout>,
    pool: vk::DescriptorPool,
    set: vk::DescriptorSet,
}

impl DescriptorSet {
    pub fn new(ctx: &Context, layout: &Arc<DescriptorLayout>) -> Result<DescriptorSet> {
        let sizes: Vec<_> = layout.bindings.iter().map(|b| vk::DescriptorPoolSize { ty: b.ty, descriptor_count: b.count }).collect();
        let pool_info = vk::DescriptorPoolCreateInfo::default().max_sets(1).pool_sizes(&sizes);
        let pool = create(ctx.shared(), "descriptor pool", |d| unsafe { d.create_descriptor_pool(&pool_info, None) })?;
        let mut out = DescriptorSet { layout: layout.clone(), pool, set: vk::DescriptorSet::null() };
        let layouts = [layout.layout];
        let alloc = vk::DescriptorSetAllocateInfo::default().descriptor_pool(pool).set_layouts(&layouts);
        out.set = create(ctx.shared(), "descriptor set", |d| unsafe { d.allocate_descriptor_sets(&alloc) })?[0];
        Ok(out)
    }

    pub fn raw(&self) -> vk::DescriptorSet {
        self.set
    }

    pub fn layout(&self) -> &Arc<DescriptorLayout> {
        &self.layout
    }

    fn ty(&self, binding: u32) -> vk::DescriptorType {
        self.layout.bindings.iter().find(|b| b.binding == binding).map(|b| b.ty).expect("binding in the layout")
    }

    pub fn write_buffer(&self, binding: u32, buffer: vk::Buffer) {
        self.write_buffer_at(binding, 0, buffer)
    }

    /// Element `index` of an array binding.
    pub fn write_buffer_at(&self, binding: u32, index: u32, buffer: vk::Buffer) {
        let info = [vk::DescriptorBufferInfo { buffer, offset: 0, range: vk::WHOLE_SIZE }];
        let write = vk::WriteDescriptorSet::default()
            .dst_set(self.set)
            .dst_binding(binding)
            .dst_array_element(index)
            .descriptor_type(self.ty(binding))
            .buffer_info(&info);
        unsafe { self.layout.device.raw().update_descriptor_sets(&[write], &[]) };
    }

    /// A texel buffer's view (`Buffer::texels`).
    pub fn write_texel_buffer(&self, binding: u32, view: vk::BufferView) {
        let views = [view];
        let write = vk::WriteDescriptorSet::default()
            .dst_set(self.set)
            .dst_binding(binding)
            .descriptor_type(self.ty(binding))
            .texel_buffer_view(&views);
        unsafe { self.layout.device.raw().update_descriptor_sets(&[write], &[]) };
    }

    pub fn write_image(&self, binding: u32, view: vk::ImageView, layout: vk::ImageLayout, sampler: vk::Sampler) {
        let info = [vk::DescriptorImageInfo { sampler, image_view: view, image_layout: layout }];
        let write =
            vk::WriteDescriptorSet::default().dst_set(self.set).dst_binding(binding).descriptor_type(self.ty(binding)).image_info(&info);
        unsafe { self.layout.device.raw().update_descriptor_sets(&[write], &[]) };
    }
}

impl Drop for DescriptorSet {
    fn drop(&mut self) {
        unsafe { self.layout.device.raw().destroy_descriptor_pool(self.pool, None) };
    }
}

/// A sampler; nearest, clamped: brume reads its tables and images with `texelFetch`.
pub struct Sampler {
    device: Arc<Device>,
    sampler: vk::Sampler,
}

impl Sampler {
    pub fn nearest_clamped(ctx: &Context) -> Result<Sampler> {
        let info = vk::SamplerCreateInfo::default()
            .mag_filter(vk::Filter::NEAREST)
            .min_filter(vk::Filter::NEAREST)
            .address_mode_u(vk::SamplerAddressMode::CLAMP_TO_EDGE)
            .address_mode_v(vk::SamplerAddressMode::CLAMP_TO_EDGE);
        let sampler = create(ctx.shared(), "sampler", |d| unsafe { d.create_sampler(&info, None) })?;
        Ok(Sampler { device: ctx.shared().clone(), sampler })
    }

    pub fn raw(&self) -> vk::Sampler {
        self.sampler
    }
}

impl Drop for Sampler {
    fn drop(&mut self) {
        unsafe { self.device.raw().destroy_sampler(self.sampler, None) };
    }
}

/// A render pass.
pub struct RenderPass {
    device: Arc<Device>,
    pass: vk::RenderPass,
}

impl RenderPass {
    pub fn new(ctx: &Context, info: &vk::RenderPassCreateInfo) -> Result<RenderPass> {
        let pass = create(ctx.shared(), "render pass", |d| unsafe { d.create_render_pass(info, None) })?;
        Ok(RenderPass { device: ctx.shared().clone(), pass })
    }

    pub fn raw(&self) -> vk::RenderPass {
        self.pass
    }
}

impl Drop for RenderPass {
    fn drop(&mut self) {
        unsafe { self.device.raw().destroy_render_pass(self.pass, None) };
    }
}

/// A framebuffer of a render pass over some image views.
pub struct Framebuffer {
    device: Arc<Device>,
    framebuffer: vk::Framebuffer,
}

impl Framebuffer {
    pub fn new(ctx: &Context, pass: &RenderPass, views: &[vk::ImageView], extent: vk::Extent2D) -> Result<Framebuffer> {
        let info = vk::FramebufferCreateInfo::default()
            .render_pass(pass.raw())
            .attachments(views)
            .width(extent.width)
            .height(extent.height)
            .layers(1);
        let framebuffer = create(ctx.shared(), "framebuffer", |d| unsafe { d.create_framebuffer(&info, None) })?;
        Ok(Framebuffer { device: ctx.shared().clone(), framebuffer })
    }

    pub fn raw(&self) -> vk::Framebuffer {
        self.framebuffer
    }
}

impl Drop for Framebuffer {
    fn drop(&mut self) {
        unsafe { self.device.raw().destroy_framebuffer(self.framebuffer, None) };
    }
}

pub struct Pipeline {
    device: Arc<Device>,
    pipeline: vk::Pipeline,
    layout: vk::PipelineLayout,
    /// The set layout the pipeline layout was made with (kept alive with it).
    _set_layout: Arc<DescriptorLayout>,
    pub bind_point: vk::PipelineBindPoint,
    /// Size of the SPIR-V it was built from, in bytes (what the shaders cost to carry).
    pub spirv_bytes: usize,
}

impl Pipeline {
    pub fn compute(ctx: &Context, spirv: &[u32], set_layout: &Arc<DescriptorLayout>, push_bytes: u32) -> Result<Pipeline> {
        let layout = pipeline_layout(ctx, set_layout.raw(), push_bytes, vk::ShaderStageFlags::COMPUTE)?;
        let mut out = Pipeline {
            device: ctx.shared().clone(),
            pipeline: vk::Pipeline::null(),
            layout,
            _set_layout: set_layout.clone(),
            bind_point: vk::PipelineBindPoint::COMPUTE,
            spirv_bytes: spirv.len() * 4,
        };
        let module = shader::Module::new(ctx, spirv)?;
        let stage = vk::PipelineShaderStageCreateInfo::default().stage(vk::ShaderStageFlags::COMPUTE).module(module.raw()).name(c"main");
        let info = [vk::ComputePipelineCreateInfo::default().stage(stage).layout(layout)];
        out.pipeline = create(ctx.shared(), "compute pipeline", |d| unsafe {
            d.create_compute_pipelines(vk::PipelineCache::null(), &info, None).map_err(|(_, e)| e)
        })?[0];
        Ok(out)
    }

    pub fn raw(&self) -> vk::Pipeline {
        self.pipeline
    }

    pub fn layout(&self) -> vk::PipelineLayout {
        self.layout
    }

    pub fn graphics(ctx: &Context, desc: &GraphicsDesc) -> Result<Pipeline> {
        let layout =
            pipeline_layout(ctx, desc.set_layout.raw(), desc.push_bytes, vk::ShaderStageFlags::VERTEX | vk::ShaderStageFlags::FRAGMENT)?;
        let mut out = Pipeline {
            device: ctx.shared().clone(),
            pipeline: vk::Pipeline::null(),
            layout,
            _set_layout: desc.set_layout.clone(),
            bind_point: vk::PipelineBindPoint::GRAPHICS,
            spirv_bytes: (desc.vertex_spirv.len() + desc.fragment_spirv.len()) * 4,
        };
        let vs = shader::Module::new(ctx, desc.vertex_spirv)?;
        let fs = shader::Module::new(ctx, desc.fragment_spirv)?;
        let stages = [
            vk::PipelineShaderStageCreateInfo::default().stage(vk::ShaderStageFlags::VERTEX).module(vs.raw()).name(c"main"),
            vk::PipelineShaderStageCreateInfo::default().stage(vk::ShaderStageFlags::FRAGMENT).module(fs.raw()).name(c"main"),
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
            .render_pass(desc.render_pass.raw())
            .subpass(0)];
        out.pipeline = create(ctx.shared(), "graphics pipeline", |d| unsafe {
            d.create_graphics_pipelines(vk::PipelineCache::null(), &info, None).map_err(|(_, e)| e)
        })?[0];
        Ok(out)
    }

    pub fn bind(&self, device: &ash::Device, cb: vk::CommandBuffer, set: vk::DescriptorSet) {
        unsafe {
            device.cmd_bind_pipeline(cb, self.bind_point, self.pipeline);
            device.cmd_bind_descriptor_sets(cb, self.bind_point, self.layout, 0, &[set], &[]);
        }
    }

    /// Records `vkCmdDispatch` after binding the pipeline and `set`.
    pub fn dispatch(&self, device: &ash::Device, cb: vk::CommandBuffer, set: vk::DescriptorSet, groups: [u32; 3]) {
        self.bind(device, cb, set);
        unsafe { device.cmd_dispatch(cb, groups[0], groups[1], groups[2]) };
    }
}

impl Drop for Pipeline {
    fn drop(&mut self) {
        unsafe {
            if self.pipeline != vk::Pipeline::null() {
                self.device.raw().destroy_pipeline(self.pipeline, None);
            }
            self.device.raw().destroy_pipeline_layout(self.layout, None);
        }
    }
}

/// What a single-subpass graphics pipeline is made of.
pub struct GraphicsDesc<'a> {
    pub vertex_spirv: &'a [u32],
    pub fragment_spirv: &'a [u32],
    pub vertex_stride: u32,
    pub vertex_attributes: &'a [vk::VertexInputAttributeDescription],
    pub set_layout: &'a Arc<DescriptorLayout>,
    pub push_bytes: u32,
    pub render_pass: &'a RenderPass,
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
    create(ctx.shared(), "pipeline layout", |d| unsafe { d.create_pipeline_layout(&info, None) })
}
