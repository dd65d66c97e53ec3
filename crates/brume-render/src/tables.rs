//! Baked tables: found in memory (a renderer built twice in one process), else in the disk
//! cache (`table_cache`), else baked and stored there; and their upload to the GPU.

use crate::error::Result;
use crate::method::Method;
use crate::table_cache::{self, Rejected};
use brume_tables::paper::PaperTable;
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
    let table = Arc::new(TailTable::bake(phase, layout));
    let seconds = start.elapsed().as_secs_f64();
    if let Some(path) = &file {
        table_cache::store(path, &table);
    }
    tracing::info!("baked the {} tail table ({}x{}) in {seconds:.2} s: {why}", phase.model_name(), layout.n_t, layout.n_a);
    memory.push(table.clone());
    (table, TableSource::Baked { seconds, why })
}

/// Uploads equally sized `width` × `height` f32 tables as the layers of an array image.
pub fn upload_layers(ctx: &Context, width: u32, height: u32, layers: &[&[f32]]) -> Result<Image> {
    let extent = vk::Extent2D { width, height };
    let image = Image::new_2d_array(
        ctx,
        "tables",
        extent,
        layers.len() as u32,
        vk::Format::R32_SFLOAT,
        vk::ImageUsageFlags::SAMPLED | vk::ImageUsageFlags::TRANSFER_DST,
    )?;
    let values: Vec<f32> = layers.iter().flat_map(|t| t.iter().copied()).collect();
    let mut staging =
        Buffer::new(ctx, "tail table staging", (values.len() * 4) as u64, vk::BufferUsageFlags::TRANSFER_SRC, MemoryLocation::CpuToGpu)?;
    let result = staging.write(&values).and_then(|_| {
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
    let mut image = image;
    if let Err(e) = result {
        image.destroy(ctx);
        return Err(e.into());
    }
    Ok(image)
}

/// The tables a method needs for some phase functions, ready to upload: one layer each.
pub struct MethodTables {
    /// The tail-table grid (table method only).
    pub layout: Option<TailLayout>,
    pub width: u32,
    pub height: u32,
    pub layers: Vec<Vec<f32>>,
    pub sources: Vec<(Phase, TableSource)>,
}

impl MethodTables {
    pub fn bytes(&self) -> usize {
        self.layers.iter().map(|l| l.len() * 4).sum()
    }
}

/// The tail tables of `phases` on `layout`.
fn tail_tables(phases: &[Phase], layout: TailLayout) -> MethodTables {
    let tails: Vec<_> = phases.iter().map(|&p| (p, tail_table(p, layout))).collect();
    MethodTables {
        layout: Some(layout),
        width: layout.n_t as u32,
        height: layout.n_a as u32,
        layers: tails.iter().map(|(_, (t, _))| t.values.clone()).collect(),
        sources: tails.into_iter().map(|(p, (_, s))| (p, s)).collect(),
    }
}

/// Bakes (or finds) the tables of `method` for `phases`; `None` for methods without tables.
pub fn for_method(method: &Method, phases: &[Phase]) -> Option<MethodTables> {
    if let Some(layout) = method.tail_layout(phases) {
        return Some(tail_tables(phases, layout));
    }
    let Method::Paper { expansion, degree } = *method else { return None };
    let mut layers = Vec::new();
    let mut sources = Vec::new();
    for &p in phases {
        let start = std::time::Instant::now();
        let t = PaperTable::bake(p, expansion, degree);
        sources.push((
            p,
            TableSource::Baked {
                seconds: start.elapsed().as_secs_f64(),
                why: "coefficient tables are not cached (they bake in milliseconds)".into(),
            },
        ));
        layers.push(t.values);
    }
    Some(MethodTables { layout: None, width: degree as u32 + 1, height: brume_tables::paper::PAPER_NA as u32, layers, sources })
}

impl MethodTables {
    pub fn upload(&self, ctx: &Context) -> Result<Image> {
        let layers: Vec<&[f32]> = self.layers.iter().map(|l| l.as_slice()).collect();
        upload_layers(ctx, self.width, self.height, &layers)
    }
}
