//! Baked tables, shared within a process (a renderer built twice for the same phase function
//! bakes once), and their upload to the GPU.

use crate::error::Result;
use brume_tables::tail::{TailLayout, TailTable};
use brume_tables::Phase;
use brume_vk::{vk, Buffer, Context, Image, MemoryLocation};
use std::sync::{Arc, Mutex};

static BAKED: Mutex<Vec<Arc<TailTable>>> = Mutex::new(Vec::new());

/// The tail table for `phase` on `layout`, baked on first use.
pub fn tail_table(phase: Phase, layout: TailLayout) -> Arc<TailTable> {
    let mut baked = BAKED.lock().expect("table cache lock");
    if let Some(t) = baked.iter().find(|t| t.phase == phase && t.layout == layout) {
        return t.clone();
    }
    let start = std::time::Instant::now();
    let table = Arc::new(TailTable::bake(phase, layout));
    tracing::info!(
        "baked the {} tail table, {}x{} texels, in {:.2} s",
        phase.model_name(),
        layout.n_t,
        layout.n_a,
        start.elapsed().as_secs_f64()
    );
    baked.push(table.clone());
    table
}

/// Uploads a table as an R32_SFLOAT image in SHADER_READ_ONLY_OPTIMAL layout.
pub fn upload(ctx: &Context, table: &TailTable) -> Result<Image> {
    let extent = vk::Extent2D { width: table.layout.n_t as u32, height: table.layout.n_a as u32 };
    let image =
        Image::new_2d(ctx, "tail table", extent, vk::Format::R32_SFLOAT, vk::ImageUsageFlags::SAMPLED | vk::ImageUsageFlags::TRANSFER_DST)?;
    let mut staging =
        Buffer::new(ctx, "tail table staging", table.bytes() as u64, vk::BufferUsageFlags::TRANSFER_SRC, MemoryLocation::CpuToGpu)?;
    let result = staging.write(&table.values).and_then(|_| {
        ctx.one_shot(|device, cb| {
            image.barrier(
                device,
                cb,
                vk::ImageLayout::UNDEFINED,
                vk::ImageLayout::TRANSFER_DST_OPTIMAL,
                vk::AccessFlags::empty(),
                vk::AccessFlags::TRANSFER_WRITE,
                vk::PipelineStageFlags::TOP_OF_PIPE,
                vk::PipelineStageFlags::TRANSFER,
            );
            image.copy_from_buffer(device, cb, vk::ImageLayout::TRANSFER_DST_OPTIMAL, staging.buffer);
            image.barrier(
                device,
                cb,
                vk::ImageLayout::TRANSFER_DST_OPTIMAL,
                vk::ImageLayout::SHADER_READ_ONLY_OPTIMAL,
                vk::AccessFlags::TRANSFER_WRITE,
                vk::AccessFlags::SHADER_READ,
                vk::PipelineStageFlags::TRANSFER,
                vk::PipelineStageFlags::COMPUTE_SHADER,
            );
        })
    });
    staging.destroy(ctx);
    result?;
    Ok(image)
}
