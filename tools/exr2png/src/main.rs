//! `exr2png IN.exr... OUT.png [--exposure E] [--columns N]`: the final radiance (R, G, B) of
//! brume EXRs, tone-mapped with `1 - e^{-E L}` (E in m²/cd) and sRGB-encoded into an 8-bit PNG.
//! Several inputs (of one size) make a contact sheet, N to a row, in the order given.
//! Written here because the README pictures need one fixed, documented curve.

use anyhow::{bail, Context, Result};
use clap::Parser;
use exr::prelude::*;
use std::path::{Path, PathBuf};

#[derive(Parser)]
struct Args {
    /// The EXRs, then the PNG to write.
    #[arg(required = true, num_args = 2..)]
    files: Vec<PathBuf>,
    /// Exposure in m²/cd: a radiance of 1/E maps to 63 % white.
    #[arg(long, default_value_t = 0.25)]
    exposure: f32,
    /// Images per row of a contact sheet.
    #[arg(long, default_value_t = 3)]
    columns: usize,
}

fn srgb(linear: f32) -> u8 {
    let c = linear.clamp(0.0, 1.0);
    let s = if c <= 0.0031308 { 12.92 * c } else { 1.055 * c.powf(1.0 / 2.4) - 0.055 };
    (s * 255.0 + 0.5) as u8
}

/// One EXR tone-mapped: (width, height, RGB8 pixels).
fn tone_mapped(path: &Path, exposure: f32) -> Result<(usize, usize, Vec<u8>)> {
    let image = read_all_flat_layers_from_file(path).with_context(|| format!("{}: not a readable EXR", path.display()))?;
    let layer = &image.layer_data[0];
    let (w, h) = (layer.size.width(), layer.size.height());
    let channel = |name: &str| -> Result<Vec<f32>> {
        let c = layer
            .channel_data
            .list
            .iter()
            .find(|c| c.name.to_string() == name)
            .with_context(|| format!("{}: no channel {name}", path.display()))?;
        match &c.sample_data {
            FlatSamples::F32(v) => Ok(v.clone()),
            FlatSamples::F16(v) => Ok(v.iter().map(|x| x.to_f32()).collect()),
            FlatSamples::U32(_) => bail!("{}: channel {name} is not floating point", path.display()),
        }
    };
    let (r, g, b) = (channel("R")?, channel("G")?, channel("B")?);
    let mut pixels = Vec::with_capacity(w * h * 3);
    for i in 0..w * h {
        for v in [r[i], g[i], b[i]] {
            pixels.push(srgb(1.0 - (-exposure * v).exp()));
        }
    }
    Ok((w, h, pixels))
}

fn main() -> Result<()> {
    let args = Args::parse();
    let (output, inputs) = args.files.split_last().expect("at least two files");
    let images: Vec<_> = inputs.iter().map(|p| tone_mapped(p, args.exposure)).collect::<Result<_>>()?;
    let (w, h) = (images[0].0, images[0].1);
    if let Some(i) = images.iter().position(|im| (im.0, im.1) != (w, h)) {
        bail!(
            "{}: {}×{}, but {} is {w}×{h}; a contact sheet needs one size",
            inputs[i].display(),
            images[i].0,
            images[i].1,
            inputs[0].display()
        );
    }
    let columns = args.columns.clamp(1, images.len());
    let rows = images.len().div_ceil(columns);
    let (sw, sh) = (w * columns, h * rows);
    let mut sheet = vec![0u8; sw * sh * 3];
    for (k, (_, _, pixels)) in images.iter().enumerate() {
        let (x0, y0) = ((k % columns) * w, (k / columns) * h);
        for y in 0..h {
            let dst = ((y0 + y) * sw + x0) * 3;
            sheet[dst..dst + w * 3].copy_from_slice(&pixels[y * w * 3..(y + 1) * w * 3]);
        }
    }
    let file = std::fs::File::create(output).with_context(|| format!("{}: cannot create", output.display()))?;
    let mut encoder = png::Encoder::new(std::io::BufWriter::new(file), sw as u32, sh as u32);
    encoder.set_color(png::ColorType::Rgb);
    encoder.set_depth(png::BitDepth::Eight);
    encoder.write_header()?.write_image_data(&sheet)?;
    Ok(())
}
