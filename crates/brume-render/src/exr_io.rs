//! OpenEXR output and input. Channels: `R`, `G`, `B` (final radiance), `surface.R/G/B`,
//! `airlight.R/G/B`, `depth.Z`, and for CPU reference images `reference.ambiguous`; all f32. A file is written under a temporary name in the same
//! folder and renamed into place, so it appears whole or not at all.

use crate::error::{Error, Result};
use crate::frame::FrameImages;
pub use exr::meta::attribute::AttributeValue;
pub use exr::prelude::Compression;
use exr::prelude::*;
use std::path::Path;

fn image_error(path: &Path, message: String) -> Error {
    Error::Image { path: path.to_path_buf(), message }
}

/// How an EXR is written besides its layers: compression and extra header attributes.
#[derive(Clone, Debug, Default)]
pub struct WriteOptions {
    /// `None`: brume's default for `render` (fast lossless RLE).
    pub compression: Option<Compression>,
    /// Attributes of the header, by name (`worldToCamera`, `brume.frame`, …).
    pub attributes: Vec<(String, AttributeValue)>,
}

pub fn write(path: &Path, frame: &FrameImages) -> Result<()> {
    write_with(path, frame, &WriteOptions::default())
}

/// [`write`] with a compression and header attributes.
pub fn write_with(path: &Path, frame: &FrameImages, options: &WriteOptions) -> Result<()> {
    let mut channels: Vec<AnyChannel<FlatSamples>> = Vec::new();
    let mut rgb = |prefix: &str, data: &[[f32; 3]]| {
        if data.is_empty() {
            return; // a layer the scene did not ask for
        }
        for (c, name) in ["R", "G", "B"].iter().enumerate() {
            let samples = data.iter().map(|p| p[c]).collect();
            channels.push(AnyChannel::new(format!("{prefix}{name}").as_str(), FlatSamples::F32(samples)));
        }
    };
    rgb("", &frame.radiance);
    rgb("surface.", &frame.surface);
    rgb("airlight.", &frame.airlight);
    if !frame.depth.is_empty() {
        channels.push(AnyChannel::new("depth.Z", FlatSamples::F32(frame.depth.clone())));
    }
    if let Some(mask) = &frame.ambiguous {
        let samples = mask.iter().map(|&e| if e { 1.0 } else { 0.0 }).collect();
        channels.push(AnyChannel::new("reference.ambiguous", FlatSamples::F32(samples)));
    }
    let encoding = match options.compression {
        None => Encoding::FAST_LOSSLESS,
        Some(c) => Encoding { compression: c, ..Encoding::FAST_LOSSLESS },
    };
    let mut attributes = LayerAttributes::named("");
    for (name, value) in &options.attributes {
        // The standard attributes have their own fields in the exr crate.
        match (name.as_str(), value) {
            ("worldToCamera", AttributeValue::Matrix4x4(m)) => attributes.world_to_camera = Some(*m),
            ("worldToNDC", AttributeValue::Matrix4x4(m)) => attributes.world_to_normalized_device = Some(*m),
            ("framesPerSecond", AttributeValue::Rational(r)) => attributes.frames_per_second = Some(*r),
            _ => {
                attributes.other.insert(Text::from(name.as_str()), value.clone());
            }
        }
    }
    let layer = Layer::new((frame.width as usize, frame.height as usize), attributes, encoding, AnyChannels::sort(channels.into()));
    let image = Image::from_layer(layer);
    let tmp = crate::output::TemporaryFile::create(path)?;
    image.write().to_file(tmp.path()).map_err(|e| image_error(path, format!("cannot write EXR: {e}")))?;
    tmp.persist()
}

/// Reads the layers brume writes; a layer absent from the file is left empty.
pub fn read(path: &Path) -> Result<FrameImages> {
    if !path.is_file() {
        return Err(image_error(path, "no such file".into()));
    }
    let image = read_all_flat_layers_from_file(path).map_err(|e| image_error(path, format!("not a readable OpenEXR file: {e}")))?;
    let layer = image.layer_data.first().ok_or_else(|| image_error(path, "the file has no layers".into()))?;
    let (w, h) = (layer.size.width(), layer.size.height());
    let channel = |name: &str| -> Option<Vec<f32>> {
        layer.channel_data.list.iter().find(|c| c.name.to_string() == name).map(|c| match &c.sample_data {
            FlatSamples::F32(v) => v.clone(),
            FlatSamples::F16(v) => v.iter().map(|x| x.to_f32()).collect(),
            FlatSamples::U32(v) => v.iter().map(|&x| x as f32).collect(),
        })
    };
    let rgb = |prefix: &str| -> Vec<[f32; 3]> {
        match (channel(&format!("{prefix}R")), channel(&format!("{prefix}G")), channel(&format!("{prefix}B"))) {
            (Some(r), Some(g), Some(b)) => (0..w * h).map(|i| [r[i], g[i], b[i]]).collect(),
            _ => Vec::new(),
        }
    };
    let radiance = rgb("");
    if radiance.is_empty() {
        return Err(image_error(path, "the file has no R, G, B channels".into()));
    }
    Ok(FrameImages {
        width: w as u32,
        height: h as u32,
        radiance,
        surface: rgb("surface."),
        airlight: rgb("airlight."),
        depth: channel("depth.Z").unwrap_or_default(),
        ambiguous: channel("reference.ambiguous").map(|v| v.iter().map(|&e| e > 0.5).collect()),
        lights_evaluated: Vec::new(),
        surface_lights_evaluated: Vec::new(),
    })
}
