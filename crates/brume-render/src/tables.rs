//! Baked tables: found in memory (a renderer built twice in one process), else in the disk
//! cache (`table_cache`), else baked and stored there; and their upload to the GPU.

use crate::error::Result;
use crate::table_cache::{self, Rejected};
use brume_tables::tail::{TailLayout, TailTable};
use brume_tables::Phase;
use brume_vk::{vk, Buffer, Context, Image, MemoryLocation};
use std::sync::{Arc, Mutex};

static IN_MEMORY: Mutex<Vec<Arc<TailTable>>> = Mutex::new(Vec::new());

/// Where a table came from.
#[derive(Clone, Debug, PartialEq)]
pub enum TableSource {
    Memory,
    DiskCache,
    /// Baked now, in `seconds`, because `why`.
    Baked {
        seconds: f64,
        why: String,
    },
}

impl std::fmt::Display for TableSource {
    fn fmt(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
        match self {
            TableSource::Memory => write!(f, "already in memory"),
            TableSource::DiskCache => write!(f, "read from the disk cache"),
            TableSource::Baked { seconds, why } => write!(f, "baked in {seconds:.2} s ({why})"),
        }
    }
}

/// Bakes a tail table; a progress bar appears on stderr once the bake has taken a second.
fn bake_showing_progress(phase: Phase, layout: TailLayout) -> TailTable {
    let start = std::time::Instant::now();
    let bar = indicatif::ProgressBar::hidden();
    bar.set_length(layout.n_a as u64);
    bar.set_message(format!("baking the {} tail table (once; then cached)", phase.model_name()));
    bar.set_style(indicatif::ProgressStyle::with_template("{msg} {bar:30} {pos}/{len} rows [{elapsed}, eta {eta}]").expect("template"));
    let shown = std::sync::Once::new();
    let table = TailTable::bake_with_progress(phase, layout, &|| {
        if start.elapsed().as_secs_f64() > 1.0 {
            shown.call_once(|| bar.set_draw_target(indicatif::ProgressDrawTarget::stderr()));
        }
        bar.inc(1);
    });
    bar.finish_and_clear();
    table
}

/// The tail table for `phase` on `layout`.
pub fn tail_table(phase: Phase, layout: TailLayout) -> (Arc<TailTable>, TableSource) {
    let mut memory = IN_MEMORY.lock().expect("table lock");
    if let Some(t) = memory.iter().find(|t| t.phase == phase && t.layout == layout) {
        return (t.clone(), TableSource::Memory);
    }
    let file = table_cache::cache_dir().map(|dir| table_cache::file_for(&dir, &phase, &layout));
    let why = match &file {
        None => "the disk cache is off".to_string(),
        Some(path) => match table_cache::load(path, &phase, &layout) {
            Ok(table) => {
                let table = Arc::new(table);
                memory.push(table.clone());
                return (table, TableSource::DiskCache);
            }
            Err(Rejected::Missing) => "not in the disk cache".to_string(),
            Err(Rejected::Corrupt(reason)) => format!("the cache file {} was rejected: {reason}", path.display()),
        },
    };
    let start = std::time::Instant::now();
    let table = Arc::new(bake_showing_progress(phase, layout));
    let seconds = start.elapsed().as_secs_f64();
    if let Some(path) = &file {
        table_cache::store(path, &table);
    }
    tracing::info!("baked the {} tail table ({}x{}) in {seconds:.2} s: {why}", phase.model_name(), layout.n_t, layout.n_a);
    memory.push(table.clone());
    (table, TableSource::Baked { seconds, why })
}

/// The format of a texel of `texel_floats` f32s: 4 is RGBA32F, 1 R32F.
fn float_texel_format(texel_floats: u32) -> vk::Format {
    if texel_floats == 4 {
        vk::Format::R32G32B32A32_SFLOAT
    } else {
        vk::Format::R32_SFLOAT
    }
}

/// Uploads equally sized `width` × `height` tables of texels of `texel_floats` f32s (1 or 4) as
/// the layers of an array image.
pub fn upload_layers(ctx: &Context, width: u32, height: u32, texel_floats: u32, layers: &[&[f32]]) -> Result<Image> {
    let extent = vk::Extent2D { width, height };
    let image = Image::new_2d_array(
        ctx,
        "tables",
        extent,
        layers.len() as u32,
        float_texel_format(texel_floats),
        vk::ImageUsageFlags::SAMPLED | vk::ImageUsageFlags::TRANSFER_DST,
    )?;
    let values: Vec<f32> = layers.iter().flat_map(|t| t.iter().copied()).collect();
    let mut staging =
        Buffer::new(ctx, "table staging", (values.len() * 4) as u64, vk::BufferUsageFlags::TRANSFER_SRC, MemoryLocation::CpuToGpu)?;
    staging.write(&values)?;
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
        image.copy_from_buffer(device, cb, vk::ImageLayout::TRANSFER_DST_OPTIMAL, staging.raw());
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
    })?;
    Ok(image)
}

/// A method's table on the GPU.
pub enum Uploaded {
    Image(Image),
    Texels(Buffer),
}

impl Uploaded {
    /// Writes the table into `binding` of `set` (`sampler` for an image).
    pub fn bind(&self, set: &brume_vk::pipeline::DescriptorSet, binding: u32, sampler: vk::Sampler) {
        match self {
            Uploaded::Image(image) => set.write_image(binding, image.view(), vk::ImageLayout::SHADER_READ_ONLY_OPTIMAL, sampler),
            Uploaded::Texels(buffer) => set.write_texel_buffer(binding, buffer.view()),
        }
    }
}

/// What is wrong where `what` needs `bytes` of one texel buffer and the device allows `limit`
/// bytes (maxTexelBufferElements texels of the buffer's size), ending with `fix`, what to change;
/// None where it fits. The profile webs, a method's tables and a frame's tables are each checked
/// with it.
pub fn texel_buffer_excess(what: &str, bytes: u64, limit: u64, fix: &str) -> Option<String> {
    let mib = |b: u64| b as f64 / (1u64 << 20) as f64;
    (bytes > limit).then(|| {
        format!(
            "{what} needs {:.1} MiB, above this device's texel buffer limit of {:.0} MiB (maxTexelBufferElements); {fix}",
            mib(bytes),
            mib(limit)
        )
    })
}

/// A method's table must fit one texel buffer of the device. The great-circle tables of
/// `--method dn` take 2.1 M texels per profile file, so 63 files on lavapipe's limit of 2^27.
fn check_method_table(ctx: &Context, name: &str, texels: u64, texel_bytes: u64) -> Result<()> {
    let limit = ctx.limits().max_texel_buffer_elements * texel_bytes;
    match texel_buffer_excess(
        &format!("the {name} table"),
        texels * texel_bytes,
        limit,
        "render with fewer profile files or another --method",
    ) {
        Some(message) => Err(crate::error::Error::Other(message)),
        None => Ok(()),
    }
}

/// Uploads one of a method's tables.
pub fn upload(ctx: &Context, resource: &crate::methods::MethodResource) -> Result<Uploaded> {
    Ok(match &resource.data {
        crate::methods::ResourceData::Layers { width, height, texel_floats, layers } => {
            let slices: Vec<&[f32]> = layers.iter().map(|l| l.as_slice()).collect();
            Uploaded::Image(upload_layers(ctx, *width, *height, *texel_floats, &slices)?)
        }
        crate::methods::ResourceData::Texels { texel_floats, values } => {
            check_method_table(ctx, resource.name, (values.len() / *texel_floats as usize) as u64, 4 * *texel_floats as u64)?;
            let format = float_texel_format(*texel_floats);
            let mut buffer = Buffer::texels(ctx, resource.name, (values.len() * 4) as u64, format, 4 * *texel_floats as u64)?;
            buffer.write(values)?;
            Uploaded::Texels(buffer)
        }
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_table_past_the_texel_limit_is_an_error_naming_it() {
        let limit = (1u64 << 27) * 16;
        assert!(texel_buffer_excess("the circle_data table", limit, limit, "render with another --method").is_none());
        let message = texel_buffer_excess("the circle_data table", limit + 16, limit, "render with another --method").unwrap();
        assert!(message.contains("circle_data") && message.contains("maxTexelBufferElements") && message.contains("2048 MiB"), "{message}");
        assert!(message.ends_with("render with another --method"), "{message}");
    }
}
