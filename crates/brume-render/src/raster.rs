//! The raster subpass: fogged surface colour into an RGBA32F attachment and distance-encoding
//! depth into D32 (infinite reversed-z, cleared to 0 = sky, GREATER passes).

use crate::error::Result;
use crate::mesh::Triangle;
use crate::scatter;
use crate::shaders::SOURCES;
use crate::variant::Variant;
use brume_vk::pipeline::{Binding, DescriptorSet, GraphicsDesc, Pipeline};
use brume_vk::shader::{self, Stage};
use brume_vk::{vk, Buffer, Context, Image, MemoryLocation};

pub const COLOUR_FORMAT: vk::Format = vk::Format::R32G32B32A32_SFLOAT;
pub const DEPTH_FORMAT: vk::Format = vk::Format::D32_SFLOAT;
/// Where the pass leaves depth for the scatter pass to sample.
pub const DEPTH_READ_LAYOUT: vk::ImageLayout = vk::ImageLayout::DEPTH_STENCIL_READ_ONLY_OPTIMAL;

/// Vertex: position, face normal, reflectance (9 f32).
const VERTEX_FLOATS: usize = 9;

pub struct RasterPass {
    pub render_pass: vk::RenderPass,
    pub framebuffer: vk::Framebuffer,
    pub set: DescriptorSet,
    pub pipeline: Pipeline,
    pub vertices: Buffer,
    pub vertex_count: u32,
}

fn create_render_pass(ctx: &Context) -> Result<vk::RenderPass> {
    let attachments = [
        vk::AttachmentDescription::default()
            .format(COLOUR_FORMAT)
            .samples(vk::SampleCountFlags::TYPE_1)
            .load_op(vk::AttachmentLoadOp::CLEAR)
            .store_op(vk::AttachmentStoreOp::STORE)
            .initial_layout(vk::ImageLayout::UNDEFINED)
            .final_layout(vk::ImageLayout::SHADER_READ_ONLY_OPTIMAL),
        vk::AttachmentDescription::default()
            .format(DEPTH_FORMAT)
            .samples(vk::SampleCountFlags::TYPE_1)
            .load_op(vk::AttachmentLoadOp::CLEAR)
            .store_op(vk::AttachmentStoreOp::STORE)
            .stencil_load_op(vk::AttachmentLoadOp::DONT_CARE)
            .stencil_store_op(vk::AttachmentStoreOp::DONT_CARE)
            .initial_layout(vk::ImageLayout::UNDEFINED)
            .final_layout(DEPTH_READ_LAYOUT),
    ];
    let colour_ref = [vk::AttachmentReference { attachment: 0, layout: vk::ImageLayout::COLOR_ATTACHMENT_OPTIMAL }];
    let depth_ref = vk::AttachmentReference { attachment: 1, layout: vk::ImageLayout::DEPTH_STENCIL_ATTACHMENT_OPTIMAL };
    let subpass = [vk::SubpassDescription::default()
        .pipeline_bind_point(vk::PipelineBindPoint::GRAPHICS)
        .color_attachments(&colour_ref)
        .depth_stencil_attachment(&depth_ref)];
    let attachment_stages = vk::PipelineStageFlags::COLOR_ATTACHMENT_OUTPUT
        | vk::PipelineStageFlags::EARLY_FRAGMENT_TESTS
        | vk::PipelineStageFlags::LATE_FRAGMENT_TESTS;
    let attachment_writes = vk::AccessFlags::COLOR_ATTACHMENT_WRITE | vk::AccessFlags::DEPTH_STENCIL_ATTACHMENT_WRITE;
    let dependencies = [
        // The previous frame's scatter and copy read these attachments: wait for them.
        vk::SubpassDependency::default()
            .src_subpass(vk::SUBPASS_EXTERNAL)
            .dst_subpass(0)
            .src_stage_mask(vk::PipelineStageFlags::COMPUTE_SHADER | vk::PipelineStageFlags::TRANSFER)
            .dst_stage_mask(attachment_stages)
            .src_access_mask(vk::AccessFlags::empty())
            .dst_access_mask(attachment_writes | vk::AccessFlags::DEPTH_STENCIL_ATTACHMENT_READ),
        // The scatter pass samples colour and depth.
        vk::SubpassDependency::default()
            .src_subpass(0)
            .dst_subpass(vk::SUBPASS_EXTERNAL)
            .src_stage_mask(attachment_stages)
            .dst_stage_mask(vk::PipelineStageFlags::COMPUTE_SHADER)
            .src_access_mask(attachment_writes)
            .dst_access_mask(vk::AccessFlags::SHADER_READ),
    ];
    let info = vk::RenderPassCreateInfo::default().attachments(&attachments).subpasses(&subpass).dependencies(&dependencies);
    Ok(unsafe { ctx.device.create_render_pass(&info, None) }?)
}

/// SPIR-V of the raster pass's two stages.
pub struct RasterShaders {
    pub vertex: Vec<u32>,
    pub fragment: Vec<u32>,
}

impl RasterShaders {
    /// Compiled for the light kinds of `variant` (profile sampling only with profile lights).
    pub fn compile(variant: &Variant) -> Result<RasterShaders> {
        Ok(RasterShaders {
            vertex: shader::compile(&SOURCES, "raster.vert", Stage::Vertex, &[])?,
            fragment: shader::compile(&SOURCES, "raster.frag", Stage::Fragment, &scatter::light_defines(variant))?,
        })
    }
}

/// Binding of the profile webs in the raster pass's set (profile lights only).
pub const PROFILE_BINDING: u32 = 1;

impl RasterPass {
    pub fn new(
        ctx: &Context,
        shaders: &RasterShaders,
        triangles: &[Triangle],
        colour: &Image,
        depth: &Image,
        frame_data: &Buffer,
        profile_webs: Option<&Buffer>,
    ) -> Result<RasterPass> {
        let render_pass = create_render_pass(ctx)?;
        let views = [colour.view, depth.view];
        let fb_info = vk::FramebufferCreateInfo::default()
            .render_pass(render_pass)
            .attachments(&views)
            .width(colour.extent.width)
            .height(colour.extent.height)
            .layers(1);
        let framebuffer = unsafe { ctx.device.create_framebuffer(&fb_info, None) }?;
        let mut bindings = vec![Binding {
            binding: 0,
            ty: vk::DescriptorType::STORAGE_BUFFER,
            stages: vk::ShaderStageFlags::VERTEX | vk::ShaderStageFlags::FRAGMENT,
        }];
        if profile_webs.is_some() {
            bindings.push(Binding {
                binding: PROFILE_BINDING,
                ty: vk::DescriptorType::STORAGE_BUFFER,
                stages: vk::ShaderStageFlags::FRAGMENT,
            });
        }
        let set = DescriptorSet::new(ctx, &bindings)?;
        set.write_buffer(ctx, 0, frame_data.buffer);
        if let Some(webs) = profile_webs {
            set.write_buffer(ctx, PROFILE_BINDING, webs.buffer);
        }
        let attributes: Vec<_> = (0..3)
            .map(|i| vk::VertexInputAttributeDescription { location: i, binding: 0, format: vk::Format::R32G32B32_SFLOAT, offset: i * 12 })
            .collect();
        let pipeline = Pipeline::graphics(
            ctx,
            &GraphicsDesc {
                vertex_spirv: &shaders.vertex,
                fragment_spirv: &shaders.fragment,
                vertex_stride: (VERTEX_FLOATS * 4) as u32,
                vertex_attributes: &attributes,
                set_layout: set.layout,
                push_bytes: 0,
                render_pass,
                extent: colour.extent,
                depth_compare: vk::CompareOp::GREATER,
            },
        )?;
        let mut data = Vec::with_capacity(triangles.len() * 3 * VERTEX_FLOATS);
        for t in triangles {
            for v in &t.vertices {
                data.extend(v.iter().chain(&t.normal).chain(&t.reflectance).map(|&x| x as f32));
            }
        }
        let mut vertices =
            Buffer::new(ctx, "vertices", (data.len() * 4) as u64, vk::BufferUsageFlags::VERTEX_BUFFER, MemoryLocation::CpuToGpu)?;
        vertices.write(&data)?;
        Ok(RasterPass { render_pass, framebuffer, set, pipeline, vertices, vertex_count: (triangles.len() * 3) as u32 })
    }

    pub fn record(&self, device: &ash::Device, cb: vk::CommandBuffer, extent: vk::Extent2D) {
        let clear = [
            vk::ClearValue { color: vk::ClearColorValue { float32: [0.0; 4] } },
            vk::ClearValue { depth_stencil: vk::ClearDepthStencilValue { depth: 0.0, stencil: 0 } },
        ];
        let begin = vk::RenderPassBeginInfo::default()
            .render_pass(self.render_pass)
            .framebuffer(self.framebuffer)
            .render_area(vk::Rect2D { offset: vk::Offset2D { x: 0, y: 0 }, extent })
            .clear_values(&clear);
        unsafe {
            device.cmd_begin_render_pass(cb, &begin, vk::SubpassContents::INLINE);
            if self.vertex_count > 0 {
                self.pipeline.bind(device, cb, self.set.set);
                device.cmd_bind_vertex_buffers(cb, 0, &[self.vertices.buffer], &[0]);
                device.cmd_draw(cb, self.vertex_count, 1, 0, 0);
            }
            device.cmd_end_render_pass(cb);
        }
    }

    pub fn destroy(&mut self, ctx: &Context) {
        self.pipeline.destroy(ctx);
        self.set.destroy(ctx);
        self.vertices.destroy(ctx);
        unsafe {
            ctx.device.destroy_framebuffer(self.framebuffer, None);
            ctx.device.destroy_render_pass(self.render_pass, None);
        }
    }
}
