//! One rendered frame in host memory: the layers that go into the EXR.

/// Row-major, row 0 at the top.
#[derive(Clone, Debug, Default)]
pub struct FrameImages {
    pub width: u32,
    pub height: u32,
    /// Final radiance, cd/m² per channel.
    pub radiance: Vec<[f32; 3]>,
    /// Fogged surface colour from the raster pass.
    pub surface: Vec<[f32; 3]>,
    pub airlight: Vec<[f32; 3]>,
    /// Distance along the ray, +inf for sky.
    pub depth: Vec<f32>,
    /// CPU reference only: pixels whose centre ray passes within 1/128 pixel of a triangle
    /// edge (which face covers them is a tie that the rasteriser's sub-pixel snap may break the
    /// other way). Saved as the channel `reference.ambiguous`.
    pub ambiguous: Option<Vec<bool>>,
    /// GPU only, with the airlight layer: how many lights the scatter pass evaluated at each
    /// pixel (all of them without culling).
    pub lights_evaluated: Vec<f32>,
    /// GPU only, with the surface layer: how many lights the raster pass evaluated at each
    /// pixel's surface (0 for the sky).
    pub surface_lights_evaluated: Vec<f32>,
}

impl FrameImages {
    pub fn new(width: u32, height: u32) -> FrameImages {
        let n = (width * height) as usize;
        FrameImages {
            width,
            height,
            radiance: vec![[0.0; 3]; n],
            surface: vec![[0.0; 3]; n],
            airlight: vec![[0.0; 3]; n],
            depth: vec![0.0; n],
            ambiguous: None,
            lights_evaluated: Vec::new(),
            surface_lights_evaluated: Vec::new(),
        }
    }

    /// Empties the layers that `layers` does not ask for.
    pub fn keep_layers(&mut self, layers: &crate::variant::Layers) {
        if !layers.surface {
            self.surface.clear();
        }
        if !layers.airlight {
            self.airlight.clear();
        }
        if !layers.depth {
            self.depth.clear();
        }
    }

    /// Whether every sample of every layer is finite (depth may be +inf).
    pub fn all_finite(&self) -> bool {
        let rgb_ok = |v: &Vec<[f32; 3]>| v.iter().flatten().all(|x| x.is_finite());
        rgb_ok(&self.radiance) && rgb_ok(&self.surface) && rgb_ok(&self.airlight) && self.depth.iter().all(|d| !d.is_nan() && *d >= 0.0)
    }
}

/// GPU times of one frame's passes, nanoseconds (timestamp queries), and the host time spent
/// building the method's tables for it (profile lights' slice tables).
#[derive(Clone, Copy, Debug, Default)]
pub struct PassTimes {
    pub raster_ns: f64,
    pub scatter_ns: f64,
    pub tables_ns: f64,
    /// Host time building the frame's tile lists (light culling).
    pub cull_ns: f64,
    /// The device's timestamps at the frame's start and after its readback copies (the
    /// device's own clock, nanoseconds): frames are compared with them in `brume bench`.
    pub gpu_start_ns: f64,
    pub gpu_end_ns: f64,
    /// The pixels that the scatter pass listed for the walk pass (over its dispatches), and the
    /// most walks one dispatch asked for (0 without a walk pass: `passes::scatter::WalkList`).
    pub walk_pixels: u32,
    pub walk_items: u32,
}
