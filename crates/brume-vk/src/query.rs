//! Timestamp queries: GPU time of each pass, in nanoseconds.

use crate::context::Context;
use crate::error::Result;
use ash::vk;

pub struct TimestampPool {
    pub pool: vk::QueryPool,
    pub count: u32,
    period_ns: f64,
}

impl TimestampPool {
    pub fn new(ctx: &Context, count: u32) -> Result<TimestampPool> {
        let info = vk::QueryPoolCreateInfo::default().query_type(vk::QueryType::TIMESTAMP).query_count(count);
        let pool = unsafe { ctx.device.create_query_pool(&info, None) }?;
        Ok(TimestampPool { pool, count, period_ns: ctx.info.timestamp_period_ns as f64 })
    }

    /// Records the reset of every query; must be outside a render pass.
    pub fn reset(&self, device: &ash::Device, cb: vk::CommandBuffer) {
        unsafe { device.cmd_reset_query_pool(cb, self.pool, 0, self.count) };
    }

    pub fn write(&self, device: &ash::Device, cb: vk::CommandBuffer, stage: vk::PipelineStageFlags, index: u32) {
        unsafe { device.cmd_write_timestamp(cb, stage, self.pool, index) };
    }

    /// Waits for every query and returns them in nanoseconds.
    pub fn read_ns(&self, ctx: &Context) -> Result<Vec<f64>> {
        let mut raw = vec![0u64; self.count as usize];
        unsafe { ctx.device.get_query_pool_results(self.pool, 0, &mut raw, vk::QueryResultFlags::TYPE_64 | vk::QueryResultFlags::WAIT) }?;
        Ok(raw.into_iter().map(|t| t as f64 * self.period_ns).collect())
    }

    pub fn destroy(&self, ctx: &Context) {
        unsafe { ctx.device.destroy_query_pool(self.pool, None) };
    }
}
