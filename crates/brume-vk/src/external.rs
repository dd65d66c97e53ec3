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

/// A shareable buffer not yet bound to memory, with what choosing its memory needs; destroyed
/// on drop unless bound.
struct Unbound {
    device: Arc<Device>,
    buffer: vk::Buffer,
    requirements: vk::MemoryRequirements,
    types: vk::PhysicalDeviceMemoryProperties,
}

impl Unbound {
    fn new(ctx: &Context, name: &str, size: u64, usage: vk::BufferUsageFlags) -> Result<Unbound> {
        require_fd(ctx)?;
        let mut external = vk::ExternalMemoryBufferCreateInfo::default().handle_types(HANDLE);
        let info = vk::BufferCreateInfo::default().size(size).usage(usage).push_next(&mut external);
        let device = ctx.shared();
        let buffer = create(device, name, |d| unsafe { d.create_buffer(&info, None) })?;
        let requirements = unsafe { device.raw().get_buffer_memory_requirements(buffer) };
        let types = unsafe { ctx.instance().get_physical_device_memory_properties(ctx.physical_device()) };
        Ok(Unbound { device: device.clone(), buffer, requirements, types })
    }

    fn flags(&self, index: u32) -> vk::MemoryPropertyFlags {
        self.types.memory_types[index as usize].property_flags
    }

    /// Allocates the memory `info` describes and binds the buffer to it.
    fn bind(mut self, name: &str, info: &vk::MemoryAllocateInfo, size: u64) -> Result<ExternalBuffer> {
        let coherent = vk::MemoryPropertyFlags::HOST_VISIBLE | vk::MemoryPropertyFlags::HOST_COHERENT;
        let host_visible = self.flags(info.memory_type_index).contains(coherent);
        let memory = create(&self.device, name, |d| unsafe { d.allocate_memory(info, None) })?;
        // From here the buffer and its memory free themselves (destroying a null buffer is a
        // no-op).
        let buffer = std::mem::replace(&mut self.buffer, vk::Buffer::null());
        let out = ExternalBuffer { device: self.device.clone(), buffer, memory, size, host_visible };
        unsafe { out.device.raw().bind_buffer_memory(buffer, memory, 0) }?;
        Ok(out)
    }
}

impl Drop for Unbound {
    fn drop(&mut self) {
        unsafe { self.device.raw().destroy_buffer(self.buffer, None) };
    }
}

impl ExternalBuffer {
    /// Imports `memory` as a buffer of `size` bytes at its start. On success the descriptor
    /// belongs to Vulkan (it is closed with the memory); on failure it is still the caller's.
    pub fn import(ctx: &Context, name: &str, memory: MemoryFd, size: u64, usage: vk::BufferUsageFlags) -> Result<ExternalBuffer> {
        if memory.fd < 0 {
            return Err(Error::Other(format!("{name}: the file descriptor {} is not valid", memory.fd)));
        }
        if memory.size < size {
            return Err(Error::Other(format!("{name}: the shared memory has {} bytes; {size} are needed", memory.size)));
        }
        let unbound = Unbound::new(ctx, name, size, usage)?;
        let (r, index) = (unbound.requirements, memory.memory_type_index);
        if index >= unbound.types.memory_type_count || r.memory_type_bits & (1 << index) == 0 {
            return Err(Error::Other(format!(
                "{name}: memory type {index} cannot hold this buffer (allowed types: bits {:#b})",
                r.memory_type_bits
            )));
        }
        if r.size > memory.size {
            return Err(Error::Other(format!(
                "{name}: the buffer needs {} bytes of memory; the shared memory has {}",
                r.size, memory.size
            )));
        }
        let mut import = vk::ImportMemoryFdInfoKHR::default().handle_type(HANDLE).fd(memory.fd);
        let info = vk::MemoryAllocateInfo::default().allocation_size(memory.size).memory_type_index(index).push_next(&mut import);
        unbound.bind(name, &info, size)
    }

    /// A buffer of `size` bytes in exportable memory, host-visible and coherent, and a new
    /// descriptor of that memory for another device to import (the caller owns it).
    pub fn export_host_visible(ctx: &Context, name: &str, size: u64, usage: vk::BufferUsageFlags) -> Result<(ExternalBuffer, MemoryFd)> {
        let unbound = Unbound::new(ctx, name, size, usage)?;
        let r = unbound.requirements;
        let wanted = vk::MemoryPropertyFlags::HOST_VISIBLE | vk::MemoryPropertyFlags::HOST_COHERENT;
        let Some(index) =
            (0..unbound.types.memory_type_count).find(|&i| r.memory_type_bits & (1 << i) != 0 && unbound.flags(i).contains(wanted))
        else {
            return Err(Error::Other(format!("{name}: no host-visible memory type can be exported")));
        };
        let mut export = vk::ExportMemoryAllocateInfo::default().handle_types(HANDLE);
        let info = vk::MemoryAllocateInfo::default().allocation_size(r.size).memory_type_index(index).push_next(&mut export);
        let out = unbound.bind(name, &info, size)?;
        let loader = ash::khr::external_memory_fd::Device::new(ctx.instance(), ctx.device());
        let fd = unsafe { loader.get_memory_fd(&vk::MemoryGetFdInfoKHR::default().memory(out.memory).handle_type(HANDLE)) }?;
        Ok((out, MemoryFd { fd, size: r.size, memory_type_index: index }))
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
