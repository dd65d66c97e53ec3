//! Buffers with their memory.

use crate::context::Context;
use crate::error::{Error, Result};
use ash::vk;
use gpu_allocator::vulkan::{Allocation, AllocationCreateDesc, AllocationScheme};
use gpu_allocator::MemoryLocation;

pub struct Buffer {
    pub buffer: vk::Buffer,
    pub size: u64,
    allocation: Option<Allocation>,
}

impl Buffer {
    pub fn new(ctx: &Context, name: &str, size: u64, usage: vk::BufferUsageFlags, location: MemoryLocation) -> Result<Buffer> {
        let info = vk::BufferCreateInfo::default().size(size.max(4)).usage(usage);
        let buffer = unsafe { ctx.device.create_buffer(&info, None) }?;
        let requirements = unsafe { ctx.device.get_buffer_memory_requirements(buffer) };
        let allocation = ctx.allocator.lock().expect("allocator lock").allocate(&AllocationCreateDesc {
            name,
            requirements,
            location,
            linear: true,
            allocation_scheme: AllocationScheme::GpuAllocatorManaged,
        });
        let allocation = match allocation {
            Ok(a) => a,
            Err(e) => {
                unsafe { ctx.device.destroy_buffer(buffer, None) };
                return Err(e.into());
            }
        };
        unsafe { ctx.device.bind_buffer_memory(buffer, allocation.memory(), allocation.offset()) }?;
        Ok(Buffer { buffer, size, allocation: Some(allocation) })
    }

    /// Copies `data` to the start of a host-visible buffer.
    pub fn write<T: Copy>(&mut self, data: &[T]) -> Result<()> {
        let bytes = unsafe { std::slice::from_raw_parts(data.as_ptr() as *const u8, std::mem::size_of_val(data)) };
        let slice =
            self.allocation.as_mut().and_then(|a| a.mapped_slice_mut()).ok_or_else(|| Error::Other("buffer is not host-visible".into()))?;
        if bytes.len() > slice.len() {
            return Err(Error::Other(format!("write of {} bytes into a {}-byte buffer", bytes.len(), slice.len())));
        }
        slice[..bytes.len()].copy_from_slice(bytes);
        Ok(())
    }

    /// Reads `count` values of `T` from the start of a host-visible buffer.
    pub fn read<T: Copy + Default>(&self, count: usize) -> Result<Vec<T>> {
        let slice =
            self.allocation.as_ref().and_then(|a| a.mapped_slice()).ok_or_else(|| Error::Other("buffer is not host-visible".into()))?;
        let bytes = count * std::mem::size_of::<T>();
        if bytes > slice.len() {
            return Err(Error::Other(format!("read of {bytes} bytes from a {}-byte buffer", slice.len())));
        }
        let mut out = vec![T::default(); count];
        unsafe { std::ptr::copy_nonoverlapping(slice.as_ptr(), out.as_mut_ptr() as *mut u8, bytes) };
        Ok(out)
    }

    pub fn destroy(&mut self, ctx: &Context) {
        if let Some(a) = self.allocation.take() {
            let _ = ctx.allocator.lock().map(|mut al| al.free(a));
            unsafe { ctx.device.destroy_buffer(self.buffer, None) };
        }
    }
}

/// Records a barrier that makes writes of `src_stage` (`src_access`) visible to host reads of
/// mapped memory.
pub fn barrier_to_host(device: &ash::Device, cb: vk::CommandBuffer, src_stage: vk::PipelineStageFlags, src_access: vk::AccessFlags) {
    let to_host = vk::MemoryBarrier::default().src_access_mask(src_access).dst_access_mask(vk::AccessFlags::HOST_READ);
    unsafe { device.cmd_pipeline_barrier(cb, src_stage, vk::PipelineStageFlags::HOST, vk::DependencyFlags::empty(), &[to_host], &[], &[]) };
}
