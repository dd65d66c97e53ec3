//! Per-pixel relative error between two frames (the second is the reference).
//!
//! For each layer, over the samples whose reference value is above 1e-6 of the layer's
//! maximum: max, p99 and mean of |a - b| / |b|. Pixels where the two depth layers disagree by
//! more than 1e-3 relative (or one sees sky and the other a surface) hit different surfaces at
//! a silhouette; so are pixels that the CPU reference marks as ambiguous
//! (`reference.ambiguous`: the centre ray passes within 1/128 pixel of a triangle edge, where
//! which face covers the pixel is a tie that the rasteriser's sub-pixel snap may break the
//! other way). Both are counted and left out of every layer, never
//! silently.

use brume_render::error::{Error, Result};
use brume_render::frame::FrameImages;

/// Samples below this fraction of the layer maximum are not compared.
pub const SIGNIFICANT_FRACTION: f64 = 1e-6;
/// Relative depth difference above which a pixel is a silhouette mismatch.
pub const EDGE_DEPTH_TOLERANCE: f64 = 1e-3;

#[derive(Clone, Debug)]
pub struct LayerError {
    pub layer: &'static str,
    pub max: f64,
    pub p99: f64,
    pub mean: f64,
    /// Samples compared.
    pub samples: usize,
    /// Pixel index of the worst sample.
    pub worst_pixel: usize,
}

#[derive(Clone, Debug)]
pub struct Comparison {
    pub layers: Vec<LayerError>,
    pub pixels: usize,
    /// Pixels whose depths disagree.
    pub silhouette_pixels: usize,
    /// Pixels the reference marks as ambiguous (and not already silhouettes).
    pub ambiguous_pixels: usize,
}

impl Comparison {
    pub fn layer(&self, name: &str) -> Option<&LayerError> {
        self.layers.iter().find(|l| l.layer == name)
    }
}

fn depth_mismatch(a: f32, b: f32) -> bool {
    match (a.is_finite(), b.is_finite()) {
        (true, true) => ((a - b).abs() as f64) > EDGE_DEPTH_TOLERANCE * b.abs() as f64,
        (false, false) => a != b,
        _ => true,
    }
}

fn layer_error(layer: &'static str, a: &[f32], b: &[f32], channels: usize, skip: &[bool]) -> LayerError {
    let max_ref = b.iter().filter(|x| x.is_finite()).fold(0.0f64, |m, &x| m.max(x.abs() as f64));
    let threshold = SIGNIFICANT_FRACTION * max_ref;
    let mut errors = Vec::new();
    let mut worst = (0.0f64, 0usize);
    for (k, (&x, &y)) in a.iter().zip(b).enumerate() {
        let pixel = k / channels;
        if skip[pixel] || !(y.abs() as f64 > threshold) {
            continue;
        }
        let e = if x == y { 0.0 } else { ((x as f64 - y as f64) / y as f64).abs() };
        let e = if e.is_nan() { f64::INFINITY } else { e };
        if e > worst.0 || errors.is_empty() {
            worst = (e, pixel);
        }
        errors.push(e);
    }
    errors.sort_by(f64::total_cmp);
    let n = errors.len();
    LayerError {
        layer,
        max: errors.last().copied().unwrap_or(0.0),
        p99: if n == 0 { 0.0 } else { errors[((n - 1) as f64 * 0.99) as usize] },
        mean: if n == 0 { 0.0 } else { errors.iter().sum::<f64>() / n as f64 },
        samples: n,
        worst_pixel: worst.1,
    }
}

pub fn compare(a: &FrameImages, b: &FrameImages) -> Result<Comparison> {
    if (a.width, a.height) != (b.width, b.height) {
        return Err(Error::Other(format!("the images differ in size: {}x{} and {}x{}", a.width, a.height, b.width, b.height)));
    }
    let pixels = (a.width * a.height) as usize;
    let silhouette: Vec<bool> = if a.depth.len() == pixels && b.depth.len() == pixels {
        a.depth.iter().zip(&b.depth).map(|(&x, &y)| depth_mismatch(x, y)).collect()
    } else {
        vec![false; pixels]
    };
    let is_ambiguous = |k: usize| [&a.ambiguous, &b.ambiguous].iter().any(|e| e.as_ref().map(|e| e.get(k) == Some(&true)).unwrap_or(false));
    let ambiguous_pixels = (0..pixels).filter(|&k| !silhouette[k] && is_ambiguous(k)).count();
    let skip: Vec<bool> = (0..pixels).map(|k| silhouette[k] || is_ambiguous(k)).collect();
    let flat = |v: &[[f32; 3]]| v.iter().flatten().copied().collect::<Vec<f32>>();
    let mut layers = vec![layer_error("RGB", &flat(&a.radiance), &flat(&b.radiance), 3, &skip)];
    for (name, x, y) in [("surface", &a.surface, &b.surface), ("airlight", &a.airlight, &b.airlight)] {
        if x.len() == pixels && y.len() == pixels {
            layers.push(layer_error(name, &flat(x), &flat(y), 3, &skip));
        }
    }
    if a.depth.len() == pixels && b.depth.len() == pixels {
        let finite = |v: &[f32]| v.iter().map(|&d| if d.is_finite() { d } else { 0.0 }).collect::<Vec<f32>>();
        layers.push(layer_error("depth", &finite(&a.depth), &finite(&b.depth), 1, &skip));
    }
    Ok(Comparison { layers, pixels, silhouette_pixels: silhouette.iter().filter(|&&s| s).count(), ambiguous_pixels })
}
