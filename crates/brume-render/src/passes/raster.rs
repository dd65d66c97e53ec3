//! The raster subpass: fogged surface colour into an RGBA32F attachment and distance-encoding
//! depth into D32 (infinite reversed-z, cleared to 0 = sky, GREATER passes). The pipeline is
//! built once ([`RasterPass`]); each frame slot has its own attachments, framebuffer and set.

use crate::error::Result;
use crate::gpu::interface::{Interface, Slot};
use crate::gpu::program::Program;
use crate::mesh::Triangle;
use brume_vk::pipeline::{DescriptorLayout, DescriptorSet, Framebuffer, GraphicsDesc, Pipeline, RenderPass};
use brume_vk::shader::Stage;
use brume_vk::{vk, Buffer, Context, Image, MemoryLocation};
use std::sync::Arc;

pub const COLOUR_FORMAT: vk::Format = vk::Format::R32G32B32A32_SFLOAT;
pub const DEPTH_FORMAT: vk::Format = vk::Format::D32_SFLOAT;
/// Where the pass leaves depth for the scatter pass to sample.
pub const DEPTH_READ_LAYOUT: vk::ImageLayout = vk::ImageLayout::DEPTH_STENCIL_READ_ONLY_OPTIMAL;

/// Vertex: position, face normal, reflectance (9 f32).
const VERTEX_FLOATS: usize = 9;

pub struct RasterPass {
    interface: Interface,
    set_layout: Arc<DescriptorLayout>,
    render_pass: RenderPass,
    pipeline: Pipeline,
    vertices: Buffer,
    vertex_count: u32,
}

fn create_render_pass(ctx: &Context) -> Result<RenderPass> {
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
    Ok(RenderPass::new(ctx, &info)?)
}

/// SPIR-V of the raster pass's two stages.
pub struct RasterShaders {
    pub vertex: Vec<u32>,
    pub fragment: Vec<u32>,
}

impl RasterShaders {
    /// Compiled for the light kinds of the program's variant (profile sampling only with
    /// profile lights).
    pub fn compile(program: &Program) -> Result<RasterShaders> {
        Ok(RasterShaders {
            vertex: program.compile("raster.vert", Stage::Vertex)?,
            fragment: program.compile("raster.frag", Stage::Fragment)?,
        })
    }
}

impl RasterPass {
    /// What the raster shaders read: the frame data, with profile lights the webs, and when
    /// culled the tile lists (`cull::TILE_LISTS`, the slot's buffer that the scatter pass reads).
    /// `profiles`: the scene's profiles (0 without profile lights).
    pub fn interface(profiles: usize, light_capacity: usize, culled: bool) -> Interface {
        let mut i = Interface::new();
        i.add(
            "frame",
            Slot::FrameData { lights: light_capacity.max(1) as u32 },
            vk::ShaderStageFlags::VERTEX | vk::ShaderStageFlags::FRAGMENT,
        );
        if profiles > 0 {
            let fs = vk::ShaderStageFlags::FRAGMENT;
            i.add("profile_dir", Slot::UniformArray { element: "ProfileEntry", count: profiles as u32 }, fs).add(
                "profile_data",
                Slot::TexelBuffer { sampler: "samplerBuffer" },
                fs,
            );
        }
        if culled {
            let lists = crate::cull::TILE_LISTS;
            i.add(lists.name, Slot::TexelBuffer { sampler: lists.element.sampler() }, vk::ShaderStageFlags::FRAGMENT);
        }
        i
    }

    /// The binding of `name`, if the pass reads it.
    pub fn binding_of(&self, name: &str) -> Option<u32> {
        self.interface.binding_of(name)
    }

    pub fn new(
        ctx: &Context,
        interface: Interface,
        shaders: &RasterShaders,
        triangles: &[Triangle],
        extent: vk::Extent2D,
    ) -> Result<RasterPass> {
        let render_pass = create_render_pass(ctx)?;
        let set_layout = interface.layout(ctx)?;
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
                set_layout: &set_layout,
                push_bytes: 0,
                render_pass: &render_pass,
                extent,
                depth_compare: vk::CompareOp::GREATER,
            },
        )?;
        let mut data: Vec<f32> = Vec::with_capacity(triangles.len() * 3 * VERTEX_FLOATS);
        for t in triangles {
            for v in &t.vertices {
                data.extend(v.iter().chain(&t.normal).chain(&t.reflectance).map(|&x| x as f32));
            }
        }
        let mut vertices =
            Buffer::new(ctx, "vertices", (data.len() * 4) as u64, vk::BufferUsageFlags::VERTEX_BUFFER, MemoryLocation::CpuToGpu)?;
        vertices.write(&data)?;
        Ok(RasterPass { interface, set_layout, render_pass, pipeline, vertices, vertex_count: (triangles.len() * 3) as u32 })
    }

    /// The framebuffer of one slot's attachments.
    pub fn framebuffer(&self, ctx: &Context, colour: &Image, depth: &Image) -> Result<Framebuffer> {
        Ok(Framebuffer::new(ctx, &self.render_pass, &[colour.view(), depth.view()], colour.extent)?)
    }

    /// One slot's descriptor set: its frame data, and the profile webs (shared) if any.
    pub fn set(&self, ctx: &Context, frame_data: &Buffer, profiles: Option<(&Buffer, &Buffer)>) -> Result<DescriptorSet> {
        let set = DescriptorSet::new(ctx, &self.set_layout)?;
        set.write_buffer(self.interface.binding("frame"), frame_data.raw());
        if let Some((dir, data)) = profiles {
            set.write_buffer(self.interface.binding("profile_dir"), dir.raw());
            set.write_texel_buffer(self.interface.binding("profile_data"), data.view());
        }
        Ok(set)
    }

    pub fn record(
        &self,
        device: &ash::Device,
        cb: vk::CommandBuffer,
        framebuffer: &Framebuffer,
        set: &DescriptorSet,
        extent: vk::Extent2D,
    ) {
        let clear = [
            vk::ClearValue { color: vk::ClearColorValue { float32: [0.0; 4] } },
            vk::ClearValue { depth_stencil: vk::ClearDepthStencilValue { depth: 0.0, stencil: 0 } },
        ];
        let begin = vk::RenderPassBeginInfo::default()
            .render_pass(self.render_pass.raw())
            .framebuffer(framebuffer.raw())
            .render_area(vk::Rect2D { offset: vk::Offset2D { x: 0, y: 0 }, extent })
            .clear_values(&clear);
        unsafe {
            device.cmd_begin_render_pass(cb, &begin, vk::SubpassContents::INLINE);
            if self.vertex_count > 0 {
                self.pipeline.bind(device, cb, set.raw());
                device.cmd_bind_vertex_buffers(cb, 0, &[self.vertices.raw()], &[0]);
                device.cmd_draw(cb, self.vertex_count, 1, 0, 0);
            }
            device.cmd_end_render_pass(cb);
        }
    }
}
