//! Buffers whose memory is shared with another Vulkan device or instance of the same physical
//! device, as an opaque POSIX file descriptor (`VK_KHR_external_memory_fd`): imported from a
//! host's memory, or exported for one (the tests play the host). Their memory is outside
//! gpu-allocator (which cannot import); each buffer owns its `VkDeviceMemory` and frees it on
//! drop.

use crate::context::Context;
use crate::device::{create, Device};
use crate::error::{Error, Result};
use ash::vk;
use std::sync::Arc;

const HANDLE: vk::ExternalMemoryHandleTypeFlags = vk::ExternalMemoryHandleTypeFlags::OPAQUE_FD;

/// Shared memory as it travels between devices: the descriptor, the allocation's size and the
/// memory type it was allocated from (the same index on both sides of one driver).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct MemoryFd {
    pub fd: i32,
    pub size: u64,
    pub memory_type_index: u32,
}

pub struct ExternalBuffer {
    device: Arc<Device>,
    buffer: vk::Buffer,
    memory: vk::DeviceMemory,
    size: u64,
    host_visible: bool,
}

fn require_fd(ctx: &Context) -> Result<()> {
    if ctx.external_memory_fd() {
        Ok(())
    } else {
        Err(Error::Other(format!("device {:?} cannot share memory as file descriptors (VK_KHR_external_memory_fd)", ctx.info().name)))
    }
}

fn shareable_buffer(ctx: &Context, name: &str, size: u64, usage: vk::BufferUsageFlags) -> Result<vk::Buffer> {
    let mut external = vk::ExternalMemoryBufferCreateInfo::default().handle_types(HANDLE);
    let info = vk::BufferCreateInfo::default().size(size).usage(usage).push_next(&mut external);
    create(ctx.shared(), name, |d| unsafe { d.create_buffer(&info, None) })
}

impl ExternalBuffer {
    /// Imports `memory` as a buffer of `size` bytes at its start. On success the descriptor
    /// belongs to Vulkan (it is closed with the memory); on failure it is still the caller's.
    pub fn import(ctx: &Context, name: &str, memory: MemoryFd, size: u64, usage: vk::BufferUsageFlags) -> Result<ExternalBuffer> {
        require_fd(ctx)?;
        if memory.fd < 0 {
            return Err(Error::Other(format!("{name}: the file descriptor {} is not valid", memory.fd)));
        }
        if memory.size < size {
            return Err(Error::Other(format!("{name}: the shared memory has {} bytes; {size} are needed", memory.size)));
        }
        let device = ctx.shared();
        let buffer = shareable_buffer(ctx, name, size, usage)?;
        let destroy = |e: Error| {
            unsafe { device.raw().destroy_buffer(buffer, None) };
            e
        };
        let requirements = unsafe { device.raw().get_buffer_memory_requirements(buffer) };
        let types = unsafe { ctx.instance().get_physical_device_memory_properties(ctx.physical_device()) };
        if memory.memory_type_index >= types.memory_type_count || requirements.memory_type_bits & (1 << memory.memory_type_index) == 0 {
            return Err(destroy(Error::Other(format!(
                "{name}: memory type {} cannot hold this buffer (allowed types: bits {:#b})",
                memory.memory_type_index, requirements.memory_type_bits
            ))));
        }
        if requirements.size > memory.size {
            return Err(destroy(Error::Other(format!(
                "{name}: the buffer needs {} bytes of memory; the shared memory has {}",
                requirements.size, memory.size
            ))));
        }
        let flags = types.memory_types[memory.memory_type_index as usize].property_flags;
        let mut import = vk::ImportMemoryFdInfoKHR::default().handle_type(HANDLE).fd(memory.fd);
        let info = vk::MemoryAllocateInfo::default()
            .allocation_size(memory.size)
            .memory_type_index(memory.memory_type_index)
            .push_next(&mut import);
        let device_memory = match create(device, name, |d| unsafe { d.allocate_memory(&info, None) }) {
            Ok(m) => m,
            Err(e) => return Err(destroy(e)),
        };
        let out = ExternalBuffer {
            device: device.clone(),
            buffer,
            memory: device_memory,
            size,
            host_visible: flags.contains(vk::MemoryPropertyFlags::HOST_VISIBLE | vk::MemoryPropertyFlags::HOST_COHERENT),
        };
        unsafe { device.raw().bind_buffer_memory(buffer, device_memory, 0) }?;
        Ok(out)
    }

    /// A buffer of `size` bytes in exportable memory, host-visible and coherent, and a new
    /// descriptor of that memory for another device to import (the caller owns it).
    pub fn export_host_visible(ctx: &Context, name: &str, size: u64, usage: vk::BufferUsageFlags) -> Result<(ExternalBuffer, MemoryFd)> {
        require_fd(ctx)?;
        let device = ctx.shared();
        let buffer = shareable_buffer(ctx, name, size, usage)?;
        let destroy = |e: Error| {
            unsafe { device.raw().destroy_buffer(buffer, None) };
            e
        };
        let requirements = unsafe { device.raw().get_buffer_memory_requirements(buffer) };
        let types = unsafe { ctx.instance().get_physical_device_memory_properties(ctx.physical_device()) };
        let wanted = vk::MemoryPropertyFlags::HOST_VISIBLE | vk::MemoryPropertyFlags::HOST_COHERENT;
        let Some(index) = (0..types.memory_type_count)
            .find(|&i| requirements.memory_type_bits & (1 << i) != 0 && types.memory_types[i as usize].property_flags.contains(wanted))
        else {
            return Err(destroy(Error::Other(format!("{name}: no host-visible memory type can be exported"))));
        };
        let mut export = vk::ExportMemoryAllocateInfo::default().handle_types(HANDLE);
        let info = vk::MemoryAllocateInfo::default().allocation_size(requirements.size).memory_type_index(index).push_next(&mut export);
        let memory = match create(device, name, |d| unsafe { d.allocate_memory(&info, None) }) {
            Ok(m) => m,
            Err(e) => return Err(destroy(e)),
        };
        let out = ExternalBuffer { device: device.clone(), buffer, memory, size, host_visible: true };
        unsafe { device.raw().bind_buffer_memory(buffer, memory, 0) }?;
        let loader = ash::khr::external_memory_fd::Device::new(ctx.instance(), ctx.device());
        let fd = unsafe { loader.get_memory_fd(&vk::MemoryGetFdInfoKHR::default().memory(memory).handle_type(HANDLE)) }?;
        Ok((out, MemoryFd { fd, size: requirements.size, memory_type_index: index }))
    }

    pub fn raw(&self) -> vk::Buffer {
        self.buffer
    }

    pub fn size(&self) -> u64 {
        self.size
    }

    /// Runs `f` on the buffer's bytes, mapped (host-visible memory only).
    pub fn with_mapped<R>(&self, f: impl FnOnce(&mut [u8]) -> R) -> Result<R> {
        if !self.host_visible {
            return Err(Error::Other("this shared memory is not host-visible and coherent".into()));
        }
        let d = self.device.raw();
        let p = unsafe { d.map_memory(self.memory, 0, self.size, vk::MemoryMapFlags::empty()) }?;
        let bytes = unsafe { std::slice::from_raw_parts_mut(p as *mut u8, self.size as usize) };
        let r = f(bytes);
        unsafe { d.unmap_memory(self.memory) };
        Ok(r)
    }
}

impl Drop for ExternalBuffer {
    fn drop(&mut self) {
        unsafe {
            self.device.raw().destroy_buffer(self.buffer, None);
            self.device.raw().free_memory(self.memory, None);
        }
    }
}

/// Records the acquisition of a shared buffer from another device or instance
/// (`VK_QUEUE_FAMILY_EXTERNAL`) before `dst_stage` reads it.
pub fn acquire_from_external(
    device: &ash::Device,
    cb: vk::CommandBuffer,
    buffer: vk::Buffer,
    family: u32,
    dst_stage: vk::PipelineStageFlags,
) {
    let b = vk::BufferMemoryBarrier::default()
        .src_access_mask(vk::AccessFlags::empty())
        .dst_access_mask(vk::AccessFlags::TRANSFER_READ | vk::AccessFlags::TRANSFER_WRITE)
        .src_queue_family_index(vk::QUEUE_FAMILY_EXTERNAL)
        .dst_queue_family_index(family)
        .buffer(buffer)
        .offset(0)
        .size(vk::WHOLE_SIZE);
    unsafe {
        device.cmd_pipeline_barrier(cb, vk::PipelineStageFlags::TOP_OF_PIPE, dst_stage, vk::DependencyFlags::empty(), &[], &[b], &[])
    };
}

/// Records the release of a shared buffer written by `src_stage` back to other devices.
pub fn release_to_external(
    device: &ash::Device,
    cb: vk::CommandBuffer,
    buffer: vk::Buffer,
    family: u32,
    src_stage: vk::PipelineStageFlags,
) {
    let b = vk::BufferMemoryBarrier::default()
        .src_access_mask(vk::AccessFlags::TRANSFER_WRITE)
        .dst_access_mask(vk::AccessFlags::empty())
        .src_queue_family_index(family)
        .dst_queue_family_index(vk::QUEUE_FAMILY_EXTERNAL)
        .buffer(buffer)
        .offset(0)
        .size(vk::WHOLE_SIZE);
    unsafe {
        device.cmd_pipeline_barrier(cb, src_stage, vk::PipelineStageFlags::BOTTOM_OF_PIPE, vk::DependencyFlags::empty(), &[], &[b], &[])
    };
}
