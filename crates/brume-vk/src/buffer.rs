//! Buffers with their memory, freed on drop. Host access is typed by `bytemuck::Pod`: only
//! types without padding or invalid bit patterns can be copied in and out as bytes.

use crate::context::Context;
use crate::device::{create, Device};
use crate::error::{Error, Result};
use ash::vk;
use bytemuck::Pod;
use gpu_allocator::vulkan::{Allocation, AllocationCreateDesc, AllocationScheme};
use gpu_allocator::MemoryLocation;
use std::sync::Arc;

pub struct Buffer {
    device: Arc<Device>,
    buffer: vk::Buffer,
    size: u64,
    allocation: Option<Allocation>,
    /// A view of it as texels (`Buffer::texels`), else null.
    view: vk::BufferView,
}

impl Buffer {
    pub fn new(ctx: &Context, name: &str, size: u64, usage: vk::BufferUsageFlags, location: MemoryLocation) -> Result<Buffer> {
        let device = ctx.shared();
        let info = vk::BufferCreateInfo::default().size(size.max(4)).usage(usage);
        let buffer = create(device, name, |d| unsafe { d.create_buffer(&info, None) })?;
        // From here the buffer frees itself if anything below fails.
        let mut out = Buffer { device: device.clone(), buffer, size, allocation: None, view: vk::BufferView::null() };
        let requirements = unsafe { device.raw().get_buffer_memory_requirements(buffer) };
        device.may_create(name)?;
        let allocation = device.allocator().allocate(&AllocationCreateDesc {
            name,
            requirements,
            location,
            linear: true,
            allocation_scheme: AllocationScheme::GpuAllocatorManaged,
        })?;
        let bound = unsafe { device.raw().bind_buffer_memory(buffer, allocation.memory(), allocation.offset()) };
        out.allocation = Some(allocation);
        bound?;
        Ok(out)
    }

    /// A host-visible uniform texel buffer of at least `size` bytes (whole texels of
    /// `texel_bytes`), with a view of all of it as `format` texels: read by `texelFetch` from a
    /// `samplerBuffer`. (On lavapipe a texel fetch is one vector gather, where a storage
    /// buffer's load is a loop over the invocations of a group, component by component.)
    pub fn texels(ctx: &Context, name: &str, size: u64, format: vk::Format, texel_bytes: u64) -> Result<Buffer> {
        let size = size.max(texel_bytes).div_ceil(texel_bytes) * texel_bytes;
        let mut out = Buffer::new(ctx, name, size, vk::BufferUsageFlags::UNIFORM_TEXEL_BUFFER, MemoryLocation::CpuToGpu)?;
        let info = vk::BufferViewCreateInfo::default().buffer(out.buffer).format(format).offset(0).range(size);
        out.view = create(&out.device, name, |d| unsafe { d.create_buffer_view(&info, None) })?;
        Ok(out)
    }

    /// The texel view of a buffer made by `texels` (null for any other).
    pub fn view(&self) -> vk::BufferView {
        self.view
    }

    /// A host-visible storage buffer holding `values`.
    pub fn storage_with<T: Pod>(ctx: &Context, name: &str, values: &[T]) -> Result<Buffer> {
        let mut b =
            Buffer::new(ctx, name, std::mem::size_of_val(values) as u64, vk::BufferUsageFlags::STORAGE_BUFFER, MemoryLocation::CpuToGpu)?;
        b.write(values)?;
        Ok(b)
    }

    pub fn raw(&self) -> vk::Buffer {
        self.buffer
    }

    pub fn size(&self) -> u64 {
        self.size
    }

    /// Copies `data` to the start of a host-visible buffer.
    pub fn write<T: Pod>(&mut self, data: &[T]) -> Result<()> {
        self.write_at(0, data)
    }

    /// Copies `data` to byte `offset` of a host-visible buffer.
    pub fn write_at<T: Pod>(&mut self, offset: usize, data: &[T]) -> Result<()> {
        let bytes: &[u8] = bytemuck::cast_slice(data);
        let slice =
            self.allocation.as_mut().and_then(|a| a.mapped_slice_mut()).ok_or_else(|| Error::Other("buffer is not host-visible".into()))?;
        if offset + bytes.len() > slice.len() {
            return Err(Error::Other(format!("write of {} bytes at {offset} into a {}-byte buffer", bytes.len(), slice.len())));
        }
        slice[offset..offset + bytes.len()].copy_from_slice(bytes);
        Ok(())
    }

    /// The bytes of a host-visible buffer, as mapped (no copy).
    pub fn mapped_bytes(&self) -> Result<&[u8]> {
        self.allocation.as_ref().and_then(|a| a.mapped_slice()).ok_or_else(|| Error::Other("buffer is not host-visible".into()))
    }

    /// Reads `count` values of `T` from the start of a host-visible buffer.
    pub fn read<T: Pod>(&self, count: usize) -> Result<Vec<T>> {
        let slice =
            self.allocation.as_ref().and_then(|a| a.mapped_slice()).ok_or_else(|| Error::Other("buffer is not host-visible".into()))?;
        let bytes = count * std::mem::size_of::<T>();
        if bytes > slice.len() {
            return Err(Error::Other(format!("read of {bytes} bytes from a {}-byte buffer", slice.len())));
        }
        // The mapping need not be aligned for T: copy through bytes.
        let mut out = vec![T::zeroed(); count];
        bytemuck::cast_slice_mut::<T, u8>(&mut out).copy_from_slice(&slice[..bytes]);
        Ok(out)
    }
}

impl Drop for Buffer {
    fn drop(&mut self) {
        if self.view != vk::BufferView::null() {
            unsafe { self.device.raw().destroy_buffer_view(self.view, None) };
        }
        if let Some(a) = self.allocation.take() {
            let _ = self.device.allocator().free(a);
        }
        unsafe { self.device.raw().destroy_buffer(self.buffer, None) };
    }
}

/// Records a global memory barrier: the accesses `src_access` of `src_stage` before it are made
/// visible to the accesses `dst_access` of `dst_stage` after it.
pub fn memory_barrier(
    device: &ash::Device,
    cb: vk::CommandBuffer,
    (src_stage, src_access): (vk::PipelineStageFlags, vk::AccessFlags),
    (dst_stage, dst_access): (vk::PipelineStageFlags, vk::AccessFlags),
) {
    let b = vk::MemoryBarrier::default().src_access_mask(src_access).dst_access_mask(dst_access);
    unsafe { device.cmd_pipeline_barrier(cb, src_stage, dst_stage, vk::DependencyFlags::empty(), &[b], &[], &[]) };
}

/// Records a barrier that makes writes of `src_stage` (`src_access`) visible to host reads of
/// mapped memory.
pub fn barrier_to_host(device: &ash::Device, cb: vk::CommandBuffer, src_stage: vk::PipelineStageFlags, src_access: vk::AccessFlags) {
    memory_barrier(device, cb, (src_stage, src_access), (vk::PipelineStageFlags::HOST, vk::AccessFlags::HOST_READ));
}
