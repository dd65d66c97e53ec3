//! `exr2png IN.exr OUT.png [--exposure E]`: the final radiance (R, G, B) of a brume EXR,
//! tone-mapped with `1 - e^{-E L}` (E in m²/cd) and sRGB-encoded into an 8-bit PNG.
//! Written here because the README picture needs one fixed, documented curve.

use anyhow::{bail, Context, Result};
use clap::Parser;
use exr::prelude::*;
use std::path::PathBuf;

#[derive(Parser)]
struct Args {
    input: PathBuf,
    output: PathBuf,
    /// Exposure in m²/cd: a radiance of 1/E maps to 63 % white.
    #[arg(long, default_value_t = 0.25)]
    exposure: f32,
}

fn srgb(linear: f32) -> u8 {
    let c = linear.clamp(0.0, 1.0);
    let s = if c <= 0.0031308 { 12.92 * c } else { 1.055 * c.powf(1.0 / 2.4) - 0.055 };
    (s * 255.0 + 0.5) as u8
}

fn main() -> Result<()> {
    let args = Args::parse();
    let image = read_all_flat_layers_from_file(&args.input).with_context(|| format!("{}: not a readable EXR", args.input.display()))?;
    let layer = &image.layer_data[0];
    let (w, h) = (layer.size.width(), layer.size.height());
    let channel = |name: &str| -> Result<Vec<f32>> {
        let c = layer.channel_data.list.iter().find(|c| c.name.to_string() == name).with_context(|| format!("no channel {name}"))?;
        match &c.sample_data {
            FlatSamples::F32(v) => Ok(v.clone()),
            FlatSamples::F16(v) => Ok(v.iter().map(|x| x.to_f32()).collect()),
            FlatSamples::U32(_) => bail!("channel {name} is not floating point"),
        }
    };
    let (r, g, b) = (channel("R")?, channel("G")?, channel("B")?);
    let mut pixels = Vec::with_capacity(w * h * 3);
    for i in 0..w * h {
        for v in [r[i], g[i], b[i]] {
            pixels.push(srgb(1.0 - (-args.exposure * v).exp()));
        }
    }
    let file = std::fs::File::create(&args.output).with_context(|| format!("{}: cannot create", args.output.display()))?;
    let mut encoder = png::Encoder::new(std::io::BufWriter::new(file), w as u32, h as u32);
    encoder.set_color(png::ColorType::Rgb);
    encoder.set_depth(png::BitDepth::Eight);
    encoder.write_header()?.write_image_data(&pixels)?;
    Ok(())
}
