//! Timestamp queries: GPU time of each pass, in nanoseconds.

use crate::context::Context;
use crate::device::{create, Device};
use crate::error::{Error, Result};
use ash::vk;
use std::sync::Arc;

pub struct TimestampPool {
    device: Arc<Device>,
    pool: vk::QueryPool,
    count: u32,
    period_ns: f64,
}

impl TimestampPool {
    pub fn new(ctx: &Context, count: u32) -> Result<TimestampPool> {
        let info = vk::QueryPoolCreateInfo::default().query_type(vk::QueryType::TIMESTAMP).query_count(count);
        let pool = create(ctx.shared(), "timestamp query pool", |d| unsafe { d.create_query_pool(&info, None) })?;
        Ok(TimestampPool { device: ctx.shared().clone(), pool, count, period_ns: ctx.info().timestamp_period_ns as f64 })
    }

    /// Records the reset of every query; must be outside a render pass.
    pub fn reset(&self, device: &ash::Device, cb: vk::CommandBuffer) {
        unsafe { device.cmd_reset_query_pool(cb, self.pool, 0, self.count) };
    }

    pub fn write(&self, device: &ash::Device, cb: vk::CommandBuffer, stage: vk::PipelineStageFlags, index: u32) {
        unsafe { device.cmd_write_timestamp(cb, stage, self.pool, index) };
    }

    /// Every query in nanoseconds, for a submission known to have finished (the caller waited
    /// on its timeline value): nothing here blocks, and a query not yet available is an error.
    pub fn read_ns(&self) -> Result<Vec<f64>> {
        // Value and availability word per query.
        let mut raw = vec![[0u64; 2]; self.count as usize];
        unsafe {
            self.device.raw().get_query_pool_results(
                self.pool,
                0,
                &mut raw,
                vk::QueryResultFlags::TYPE_64 | vk::QueryResultFlags::WITH_AVAILABILITY,
            )
        }?;
        if raw.iter().any(|r| r[1] == 0) {
            return Err(Error::Other("timestamps read before their submission finished".into()));
        }
        Ok(raw.into_iter().map(|r| r[0] as f64 * self.period_ns).collect())
    }
}

impl Drop for TimestampPool {
    fn drop(&mut self) {
        unsafe { self.device.raw().destroy_query_pool(self.pool, None) };
    }
}
