//! Command pools and command buffers that free themselves.

use crate::device::{create, Device};
use crate::error::Result;
use ash::vk;
use std::sync::Arc;

struct PoolInner {
    device: Arc<Device>,
    pool: vk::CommandPool,
}

impl Drop for PoolInner {
    fn drop(&mut self) {
        unsafe { self.device.raw().destroy_command_pool(self.pool, None) };
    }
}

/// A pool whose buffers may be reset one by one. Buffers keep it alive.
#[derive(Clone)]
pub struct CommandPool {
    inner: Arc<PoolInner>,
}

impl CommandPool {
    pub fn new(device: &Arc<Device>, queue_family: u32) -> Result<CommandPool> {
        let info =
            vk::CommandPoolCreateInfo::default().queue_family_index(queue_family).flags(vk::CommandPoolCreateFlags::RESET_COMMAND_BUFFER);
        let pool = create(device, "command pool", |d| unsafe { d.create_command_pool(&info, None) })?;
        Ok(CommandPool { inner: Arc::new(PoolInner { device: device.clone(), pool }) })
    }

    pub fn allocate(&self) -> Result<CommandBuffer> {
        let info = vk::CommandBufferAllocateInfo::default()
            .command_pool(self.inner.pool)
            .level(vk::CommandBufferLevel::PRIMARY)
            .command_buffer_count(1);
        let cb = create(&self.inner.device, "command buffer", |d| unsafe { d.allocate_command_buffers(&info) })?[0];
        Ok(CommandBuffer { pool: self.inner.clone(), cb })
    }
}

pub struct CommandBuffer {
    pool: Arc<PoolInner>,
    cb: vk::CommandBuffer,
}

impl CommandBuffer {
    pub fn raw(&self) -> vk::CommandBuffer {
        self.cb
    }
}

impl Drop for CommandBuffer {
    fn drop(&mut self) {
        unsafe { self.pool.device.raw().free_command_buffers(self.pool.pool, &[self.cb]) };
    }
}
