//! Timeline semaphores: one counter that the queue advances as submissions finish, waited on
//! from the host for a given value (the frame ring's synchronisation).

use crate::context::Context;
use crate::device::{create, Device};
use crate::error::Result;
use ash::vk;
use std::sync::Arc;

pub struct TimelineSemaphore {
    device: Arc<Device>,
    semaphore: vk::Semaphore,
}

impl TimelineSemaphore {
    pub fn new(ctx: &Context) -> Result<TimelineSemaphore> {
        let mut timeline = vk::SemaphoreTypeCreateInfo::default().semaphore_type(vk::SemaphoreType::TIMELINE).initial_value(0);
        let info = vk::SemaphoreCreateInfo::default().push_next(&mut timeline);
        let semaphore = create(ctx.shared(), "timeline semaphore", |d| unsafe { d.create_semaphore(&info, None) })?;
        Ok(TimelineSemaphore { device: ctx.shared().clone(), semaphore })
    }

    pub fn raw(&self) -> vk::Semaphore {
        self.semaphore
    }

    /// The value the GPU has reached.
    pub fn value(&self) -> Result<u64> {
        Ok(unsafe { self.device.raw().get_semaphore_counter_value(self.semaphore) }?)
    }

    /// Blocks until the counter reaches `value`.
    pub fn wait(&self, value: u64) -> Result<()> {
        let semaphores = [self.semaphore];
        let values = [value];
        let info = vk::SemaphoreWaitInfo::default().semaphores(&semaphores).values(&values);
        Ok(unsafe { self.device.raw().wait_semaphores(&info, u64::MAX) }?)
    }

    /// Submits `cb` to the context's queue; the counter becomes `value` when it has finished.
    pub fn submit(&self, ctx: &Context, cb: vk::CommandBuffer, value: u64) -> Result<()> {
        let signal = [self.semaphore];
        let values = [value];
        let mut timeline = vk::TimelineSemaphoreSubmitInfo::default().signal_semaphore_values(&values);
        let cbs = [cb];
        let submit = [vk::SubmitInfo::default().command_buffers(&cbs).signal_semaphores(&signal).push_next(&mut timeline)];
        Ok(unsafe { ctx.device().queue_submit(ctx.queue(), &submit, vk::Fence::null()) }?)
    }
}

impl Drop for TimelineSemaphore {
    fn drop(&mut self) {
        unsafe { self.device.raw().destroy_semaphore(self.semaphore, None) };
    }
}
