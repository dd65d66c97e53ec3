//! 2-D images with their memory and one view, freed on drop.

use crate::context::Context;
use crate::device::{create, Device};
use crate::error::Result;
use ash::vk;
use gpu_allocator::vulkan::{Allocation, AllocationCreateDesc, AllocationScheme};
use gpu_allocator::MemoryLocation;
use std::sync::Arc;

pub struct Image {
    device: Arc<Device>,
    image: vk::Image,
    view: vk::ImageView,
    pub format: vk::Format,
    pub extent: vk::Extent2D,
    pub aspect: vk::ImageAspectFlags,
    /// Array layers (1 for a plain 2-D image).
    pub layers: u32,
    allocation: Option<Allocation>,
}

impl Image {
    pub fn new_2d(ctx: &Context, name: &str, extent: vk::Extent2D, format: vk::Format, usage: vk::ImageUsageFlags) -> Result<Image> {
        Image::create(ctx, name, extent, None, format, usage)
    }

    /// A 2-D array image with `layers` layers and a 2-D array view.
    pub fn new_2d_array(
        ctx: &Context,
        name: &str,
        extent: vk::Extent2D,
        layers: u32,
        format: vk::Format,
        usage: vk::ImageUsageFlags,
    ) -> Result<Image> {
        Image::create(ctx, name, extent, Some(layers), format, usage)
    }

    fn create(
        ctx: &Context,
        name: &str,
        extent: vk::Extent2D,
        array: Option<u32>,
        format: vk::Format,
        usage: vk::ImageUsageFlags,
    ) -> Result<Image> {
        let layers = array.unwrap_or(1);
        let aspect = match format {
            vk::Format::D32_SFLOAT | vk::Format::D16_UNORM => vk::ImageAspectFlags::DEPTH,
            _ => vk::ImageAspectFlags::COLOR,
        };
        let info = vk::ImageCreateInfo::default()
            .image_type(vk::ImageType::TYPE_2D)
            .format(format)
            .extent(vk::Extent3D { width: extent.width, height: extent.height, depth: 1 })
            .mip_levels(1)
            .array_layers(layers)
            .samples(vk::SampleCountFlags::TYPE_1)
            .tiling(vk::ImageTiling::OPTIMAL)
            .usage(usage)
            .initial_layout(vk::ImageLayout::UNDEFINED);
        let device = ctx.shared();
        let image = create(device, name, |d| unsafe { d.create_image(&info, None) })?;
        // From here the image frees itself if anything below fails.
        let mut out =
            Image { device: device.clone(), image, view: vk::ImageView::null(), format, extent, aspect, layers, allocation: None };
        let requirements = unsafe { device.raw().get_image_memory_requirements(image) };
        device.may_create(name)?;
        let allocation = device.allocator().allocate(&AllocationCreateDesc {
            name,
            requirements,
            location: MemoryLocation::GpuOnly,
            linear: false,
            allocation_scheme: AllocationScheme::GpuAllocatorManaged,
        })?;
        let bound = unsafe { device.raw().bind_image_memory(image, allocation.memory(), allocation.offset()) };
        out.allocation = Some(allocation);
        bound?;
        let view_info = vk::ImageViewCreateInfo::default()
            .image(image)
            .view_type(if array.is_some() { vk::ImageViewType::TYPE_2D_ARRAY } else { vk::ImageViewType::TYPE_2D })
            .format(format)
            .subresource_range(subresource_range(aspect, layers));
        out.view = create(device, name, |d| unsafe { d.create_image_view(&view_info, None) })?;
        Ok(out)
    }

    pub fn raw(&self) -> vk::Image {
        self.image
    }

    pub fn view(&self) -> vk::ImageView {
        self.view
    }

    pub fn range(&self) -> vk::ImageSubresourceRange {
        subresource_range(self.aspect, self.layers)
    }

    fn all_layers(&self) -> vk::ImageSubresourceLayers {
        vk::ImageSubresourceLayers { aspect_mask: self.aspect, mip_level: 0, base_array_layer: 0, layer_count: self.layers }
    }

    /// Records a layout transition with the given access and stage masks.
    #[allow(clippy::too_many_arguments)]
    pub fn barrier(
        &self,
        device: &ash::Device,
        cb: vk::CommandBuffer,
        from: vk::ImageLayout,
        to: vk::ImageLayout,
        src_access: vk::AccessFlags,
        dst_access: vk::AccessFlags,
        src_stage: vk::PipelineStageFlags,
        dst_stage: vk::PipelineStageFlags,
    ) {
        let barrier = vk::ImageMemoryBarrier::default()
            .image(self.image)
            .old_layout(from)
            .new_layout(to)
            .src_access_mask(src_access)
            .dst_access_mask(dst_access)
            .src_queue_family_index(vk::QUEUE_FAMILY_IGNORED)
            .dst_queue_family_index(vk::QUEUE_FAMILY_IGNORED)
            .subresource_range(self.range());
        unsafe { device.cmd_pipeline_barrier(cb, src_stage, dst_stage, vk::DependencyFlags::empty(), &[], &[], &[barrier]) };
    }

    /// Records that a compute shader's writes to this image (GENERAL) come after the writes of
    /// the dispatch before.
    pub fn between_compute_writes(&self, device: &ash::Device, cb: vk::CommandBuffer) {
        let compute = vk::PipelineStageFlags::COMPUTE_SHADER;
        let write = vk::AccessFlags::SHADER_WRITE;
        self.barrier(device, cb, vk::ImageLayout::GENERAL, vk::ImageLayout::GENERAL, write, write, compute, compute);
    }

    /// Records that a compute shader's writes to this image (GENERAL) come before transfer reads
    /// of it (TRANSFER_SRC_OPTIMAL): the read-back after the scatter pass, and the floor pass's
    /// end, which is timed as the scatter pass is.
    pub fn compute_writes_to_transfer_reads(&self, device: &ash::Device, cb: vk::CommandBuffer) {
        self.barrier(
            device,
            cb,
            vk::ImageLayout::GENERAL,
            vk::ImageLayout::TRANSFER_SRC_OPTIMAL,
            vk::AccessFlags::SHADER_WRITE,
            vk::AccessFlags::TRANSFER_READ,
            vk::PipelineStageFlags::COMPUTE_SHADER,
            vk::PipelineStageFlags::TRANSFER,
        );
    }

    /// Records the transition of an image whose contents are not needed (UNDEFINED) to GENERAL
    /// for compute-shader writes, after earlier transfers from it.
    pub fn discard_for_compute_writes(&self, device: &ash::Device, cb: vk::CommandBuffer) {
        self.barrier(
            device,
            cb,
            vk::ImageLayout::UNDEFINED,
            vk::ImageLayout::GENERAL,
            vk::AccessFlags::empty(),
            vk::AccessFlags::SHADER_WRITE,
            vk::PipelineStageFlags::TRANSFER,
            vk::PipelineStageFlags::COMPUTE_SHADER,
        );
    }

    /// Records a copy of the whole image (in `layout`) into a tightly packed buffer.
    pub fn copy_to_buffer(&self, device: &ash::Device, cb: vk::CommandBuffer, layout: vk::ImageLayout, buffer: vk::Buffer) {
        let region = vk::BufferImageCopy::default().image_subresource(self.all_layers()).image_extent(vk::Extent3D {
            width: self.extent.width,
            height: self.extent.height,
            depth: 1,
        });
        unsafe { device.cmd_copy_image_to_buffer(cb, self.image, layout, buffer, &[region]) };
    }

    /// Records a copy from a tightly packed buffer into the whole image (in `layout`), layer
    /// after layer.
    pub fn copy_from_buffer(&self, device: &ash::Device, cb: vk::CommandBuffer, layout: vk::ImageLayout, buffer: vk::Buffer) {
        let region = vk::BufferImageCopy::default().image_subresource(self.all_layers()).image_extent(vk::Extent3D {
            width: self.extent.width,
            height: self.extent.height,
            depth: 1,
        });
        unsafe { device.cmd_copy_buffer_to_image(cb, buffer, self.image, layout, &[region]) };
    }
}

impl Drop for Image {
    fn drop(&mut self) {
        unsafe {
            if self.view != vk::ImageView::null() {
                self.device.raw().destroy_image_view(self.view, None);
            }
        }
        if let Some(a) = self.allocation.take() {
            let _ = self.device.allocator().free(a);
        }
        unsafe { self.device.raw().destroy_image(self.image, None) };
    }
}

fn subresource_range(aspect: vk::ImageAspectFlags, layers: u32) -> vk::ImageSubresourceRange {
    vk::ImageSubresourceRange { aspect_mask: aspect, base_mip_level: 0, level_count: 1, base_array_layer: 0, layer_count: layers }
}
