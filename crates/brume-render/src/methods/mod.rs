//! Airlight methods, one module each, all evaluated by the same compute pass and chosen with
//! `--method`. A method gives its name, the GLSL file that evaluates each light kind it has a
//! form for, its macro definitions, and the tables it reads (which the renderer uploads and
//! binds by name: a method never sees a binding number). Adding a method is one module here,
//! its entry in [`FAMILIES`], and its shader (docs/architecture.md).
//!
//! - `table` (default): point lights by the exact tail R(a, T) tabulated ([`table`]);
//!   `table:RES` on a grid of RES columns a decade. Profile lights by epipolar slice tables
//!   built for each frame ([`slices`]).
//! - `cells`: point lights as `table`; profile lights walk the profile's web cell by cell along
//!   each ray's great circle (exact, and slow: the baseline of `table`'s profile lights).
//! - `paper-taylor:N`, `paper-fit:N` (N = 0..8): the seed paper's polynomial in θ ([`paper`]).
//! - `march:N`: N uniform steps along the ray, as engines do ([`march`]).
//! - `quad:N`: N-point Gauss–Legendre in the angle seen from the light ([`quad`]).
//! - `dn`, `dn:K`: profile lights by the seed paper's great-circle tables `D_n(ψ)`, the arc cut
//!   into K pieces ([`circles`]); point lights as `table`.

pub mod circles;
pub mod march;
pub mod paper;
pub mod quad;
pub mod slices;
pub mod table;

use crate::scene::{LightKind, ProfileRef};
use crate::tables::TableSource;
use brume_tables::Phase;
use std::fmt;
use std::sync::Arc;

/// What a method's tables and definitions depend on.
pub struct MethodInputs<'a> {
    /// The phase functions compiled in (one, or all five for `--no-prune`), in layer order.
    pub phases: &'a [Phase],
    /// The profiles of the scene's profile lights.
    pub profiles: &'a [ProfileRef],
    /// The light kinds compiled in.
    pub kinds: &'a [LightKind],
    /// How many of a frame's lights may be profile lights (the light capacity, or 0).
    pub profile_lights: usize,
    /// Pixel records for lamps fixed to the camera (`RendererOptions::pixel_records`).
    pub pixel_records: bool,
}

/// The data of a table a method reads.
pub enum ResourceData {
    /// Equally sized `width` × `height` layers of texels of `texel_floats` f32s (1: R32, 4:
    /// RGBA32), bound as `sampler2DArray NAME`.
    Layers { width: u32, height: u32, texel_floats: u32, layers: Vec<Arc<Vec<f32>>> },
    /// f32 values as texels of `texel_floats` f32s (1: R32F, 4: RGBA32F), bound as
    /// `samplerBuffer NAME` and read by `texelFetch`. On lavapipe a texel fetch is one gather,
    /// where a storage buffer's load is a loop over the lanes and an array image's fetch costs
    /// more (docs/method.md, "The method tables as texel buffers too").
    Texels { texel_floats: u32, values: Vec<f32> },
}

impl ResourceData {
    /// The interface slot that binds this data.
    pub fn slot(&self) -> crate::gpu::interface::Slot {
        use crate::gpu::interface::Slot;
        match self {
            ResourceData::Layers { .. } => Slot::Sampler2DArray,
            ResourceData::Texels { .. } => Slot::TexelBuffer { sampler: "samplerBuffer" },
        }
    }
}

/// One table a method reads: its GLSL name, its data and where each part came from.
pub struct MethodResource {
    pub name: &'static str,
    pub data: ResourceData,
    /// (what, where it came from), for `--explain` and `brume bench`.
    pub sources: Vec<(String, TableSource)>,
}

impl MethodResource {
    pub fn bytes(&self) -> usize {
        match &self.data {
            ResourceData::Layers { layers, .. } => layers.iter().map(|l| l.len() * 4).sum(),
            ResourceData::Texels { values, .. } => values.len() * 4,
        }
    }
}

/// What a method's per-frame tables are built from.
pub struct FrameInputs<'a> {
    pub camera: &'a crate::camera::CameraBasis,
    pub lights: &'a [crate::scene::Light],
    pub profiles: &'a [ProfileRef],
    pub medium: &'a crate::scene::Medium,
    /// With culling, per light: whether any pixel may evaluate it (`cull::TileLists::needed`);
    /// a light that none may needs no tables this frame.
    pub needed: Option<&'a [bool]>,
}

/// The texels of a per-frame buffer. Each is one texel buffer (`uniform samplerBuffer NAME` or
/// `usamplerBuffer`, read by `texelFetch`), written in parts, each at its own
/// `FrameBuffer::offset`. Not a storage buffer: on lavapipe a texel fetch is a vector gather,
/// where a storage buffer's load is a loop over a group's invocations, component by component,
/// about 1 000 instructions per vec4 load for a group of 8 (docs/method.md, "The slice tables
/// as texel buffers").
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum FrameElement {
    /// RGBA32F: four floats a fetch.
    Vec4,
    /// R32UI.
    Uint,
    /// RGBA32UI: a struct of `gpu/layout.rs` read a texel at a time (uints, so that a float's
    /// bits never pass through a float texel, which a device may flush as a denormal).
    Uint4,
}

impl FrameElement {
    /// The texel format and its bytes.
    pub fn format(self) -> (brume_vk::vk::Format, u64) {
        match self {
            FrameElement::Vec4 => (brume_vk::vk::Format::R32G32B32A32_SFLOAT, 16),
            FrameElement::Uint => (brume_vk::vk::Format::R32_UINT, 4),
            FrameElement::Uint4 => (brume_vk::vk::Format::R32G32B32A32_UINT, 16),
        }
    }

    /// The GLSL type of the binding.
    pub fn sampler(self) -> &'static str {
        match self {
            FrameElement::Vec4 => "samplerBuffer",
            FrameElement::Uint | FrameElement::Uint4 => "usamplerBuffer",
        }
    }
}

/// One frame's contents of part `index` of a per-frame buffer, at byte `offset` in it. Shared,
/// so that contents kept from an earlier frame (the same `Arc` at the same place) are not
/// written to a slot again.
pub struct FrameBuffer {
    pub name: &'static str,
    pub index: u32,
    pub offset: u64,
    pub bytes: std::sync::Arc<Vec<u8>>,
}

/// A per-frame buffer binding: its GLSL name and texels.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct FrameBinding {
    pub name: &'static str,
    pub element: FrameElement,
}

/// Builds a method's tables for each frame (a renderer owns one, so it may keep a cache).
pub trait FrameTables: Send {
    /// The buffers it fills, bound by these names in the scatter pass.
    fn buffers(&self) -> Vec<FrameBinding>;
    /// Decides, before the tile lists are built, which lights the frame reads from pixel
    /// records (per light; empty: none), and keeps that for its `prepare`. The scatter pass
    /// evaluates those lamps in a loop of their own, and the tile lists leave them out
    /// (docs/method.md, "Mixed frames: pixel records beside slice tables"). `frame.needed` is
    /// not known yet.
    fn read_from_records(&mut self, _frame: &FrameInputs) -> Vec<bool> {
        Vec::new()
    }
    /// Their contents for one frame: one `FrameBuffer` per buffer of `buffers`.
    fn prepare(&mut self, frame: &FrameInputs) -> crate::error::Result<Vec<FrameBuffer>>;
    /// What the last `prepare` built, for `brume bench` and `--explain`.
    fn stats(&self) -> FrameTableStats;
    /// Whether the last `prepare`'s frame reads profile lamps from pixel records and has no
    /// profile lamp for the slice tables, so that the scatter pass may run its variant without
    /// the slice tables' code.
    fn records_only(&self) -> bool {
        false
    }
    /// Waits for what it builds in the background (pixel records), so that the next frame has
    /// it.
    fn wait_for_background_builds(&mut self) {}
}

/// What a method's last per-frame build made.
#[derive(Clone, Copy, Debug, Default)]
pub struct FrameTableStats {
    /// Lamps whose tables were built (the others were kept from the frame before).
    pub built: usize,
    pub kept: usize,
    /// Slices over all lamps, and the bytes of all tables.
    pub slices: usize,
    pub bytes: usize,
    /// Lamps left without tables: no pixel of the frame may evaluate them (culling).
    pub skipped: usize,
    /// Lamps read from pixel records this frame; records whose build (in the background)
    /// finished since the frame before, and the longest of those builds' seconds (they run at
    /// once, sharing the host's cores); builds still running; the bytes of this frame's records.
    pub recorded: usize,
    pub records_built: usize,
    pub record_build_seconds: f64,
    pub records_pending: usize,
    pub record_bytes: usize,
}

/// An airlight method.
pub trait AirlightMethod: fmt::Debug + Send + Sync {
    /// The name `--method` takes and reports print (`quad:16`).
    fn name(&self) -> String;
    /// The GLSL file defining `method_airlight` (point lights) or `method_profile_airlight`
    /// (profile lights) for `kind`; `None` when the method has no form for that kind.
    fn shader(&self, kind: LightKind) -> Option<&'static str>;
    /// How it evaluates `kind`, one phrase for `--explain`.
    fn describe(&self, kind: LightKind) -> String;
    /// Macro definitions of its parameters.
    fn defines(&self, _inputs: &MethodInputs) -> Vec<(String, String)> {
        Vec::new()
    }
    /// The tables it reads, found or baked now.
    fn resources(&self, _inputs: &MethodInputs) -> Vec<MethodResource> {
        Vec::new()
    }
    /// Tables it builds for every frame (from the camera and the lights), if any.
    fn frame_tables(&self, _inputs: &MethodInputs) -> Option<Box<dyn FrameTables>> {
        None
    }
    /// Whether its scatter pass lists the cell walks that some rays need, for the walk pass
    /// (`shaders/walk.comp`) to run after it, instead of walking them itself.
    fn lists_walks(&self, _inputs: &MethodInputs) -> bool {
        false
    }
    /// Whether it keeps pixel records of profile lamps fixed to the camera
    /// (`methods/slices/records.rs`): the scatter pass then has a second variant, for frames
    /// whose profile lamps all have records (`FrameTables::records_only`).
    fn keeps_pixel_records(&self, _inputs: &MethodInputs) -> bool {
        false
    }
}

/// A method, as `--method` names it. Cheap to clone; equal when the names are.
#[derive(Clone)]
pub struct Method(Arc<dyn AirlightMethod>);

impl Method {
    pub fn new(m: impl AirlightMethod + 'static) -> Method {
        Method(Arc::new(m))
    }

    pub fn name(&self) -> String {
        self.0.name()
    }

    pub fn has_form_for(&self, kind: LightKind) -> bool {
        self.0.shader(kind).is_some()
    }

    pub fn imp(&self) -> &dyn AirlightMethod {
        &*self.0
    }
}

impl Default for Method {
    fn default() -> Self {
        Method::new(table::Table { res: None, walk: false })
    }
}

impl PartialEq for Method {
    fn eq(&self, other: &Method) -> bool {
        self.name() == other.name()
    }
}

impl fmt::Debug for Method {
    fn fmt(&self, f: &mut fmt::Formatter) -> fmt::Result {
        write!(f, "Method({})", self.name())
    }
}

impl fmt::Display for Method {
    fn fmt(&self, f: &mut fmt::Formatter) -> fmt::Result {
        f.write_str(&self.name())
    }
}

/// A family of methods: the name before the colon, how its argument is read, and the
/// variants `brume report` measures.
pub struct Family {
    pub name: &'static str,
    /// How the family is written, for the error listing them.
    pub usage: &'static str,
    pub parse: fn(Option<&str>) -> Result<Method, String>,
    /// Variants in the point-light report (`docs/error-vs-runtime.md`).
    pub report_points: &'static [&'static str],
    /// Variants in the profile-light report (`docs/error-vs-runtime-profiles.md`).
    pub report_profiles: &'static [&'static str],
}

/// Every method `--method` accepts, in the order reports list them.
pub const FAMILIES: &[Family] = &[
    Family {
        name: "table",
        usage: "table, table:RES",
        parse: table::parse,
        report_points: &["table", "table:16", "table:32", "table:128"],
        report_profiles: &["table"],
    },
    Family { name: "cells", usage: "cells", parse: table::parse_cells, report_points: &[], report_profiles: &["cells"] },
    Family {
        name: "paper-taylor",
        usage: "paper-taylor:N",
        parse: paper::parse_taylor,
        report_points: &["paper-taylor:0", "paper-taylor:2", "paper-taylor:4", "paper-taylor:6", "paper-taylor:8"],
        report_profiles: &[],
    },
    Family {
        name: "paper-fit",
        usage: "paper-fit:N",
        parse: paper::parse_fit,
        report_points: &["paper-fit:0", "paper-fit:2", "paper-fit:4", "paper-fit:6", "paper-fit:8"],
        report_profiles: &[],
    },
    Family {
        name: "march",
        usage: "march:N",
        parse: march::parse,
        report_points: &["march:16", "march:64", "march:256", "march:1024"],
        // On the profile scenes only march:64: on lavapipe, march:256 ran about 11 minutes on
        // the demo scene before the loop budget ended the pass (8 lamps × 256 steps), and
        // march:1024 longer, so that the profile report could not be made in one run.
        report_profiles: &["march:64"],
    },
    Family {
        name: "quad",
        usage: "quad:N",
        parse: quad::parse,
        report_points: &["quad:4", "quad:8", "quad:16", "quad:32", "quad:64"],
        report_profiles: &["quad:16", "quad:32", "quad:64", "quad:128"],
    },
    Family { name: "dn", usage: "dn, dn:K", parse: circles::parse, report_points: &[], report_profiles: &["dn:8", "dn", "dn:64"] },
];

/// The variants a report measures, from every family.
pub fn report_variants(profiles: bool) -> Vec<Method> {
    FAMILIES
        .iter()
        .flat_map(|f| if profiles { f.report_profiles } else { f.report_points })
        .map(|name| name.parse().expect("report variants are valid method names"))
        .collect()
}

impl std::str::FromStr for Method {
    type Err = String;
    fn from_str(s: &str) -> Result<Method, String> {
        let (name, arg) = match s.split_once(':') {
            Some((n, a)) => (n, Some(a)),
            None => (s, None),
        };
        match FAMILIES.iter().find(|f| f.name == name) {
            Some(f) => (f.parse)(arg),
            None => Err(format!("unknown method {name:?}; use {}", FAMILIES.iter().map(|f| f.usage).collect::<Vec<_>>().join(", "))),
        }
    }
}

/// The whole number after `name:`, in `lo..=hi`.
pub fn number_arg(name: &str, arg: Option<&str>, lo: usize, hi: usize) -> Result<usize, String> {
    let a = arg.ok_or_else(|| format!("method {name:?} needs a number, as in {name}:{}", lo.max(4)))?;
    let n: usize = a.parse().map_err(|_| format!("{a:?} is not a whole number (method {name})"))?;
    if n < lo || n > hi {
        return Err(format!("method {name}: {n} is out of range {lo}..={hi}"));
    }
    Ok(n)
}

/// Refuses an argument for a family that takes none.
pub fn no_arg(name: &str, arg: Option<&str>, then: Method) -> Result<Method, String> {
    match arg {
        None => Ok(then),
        Some(a) => Err(format!("method {name} takes no argument (got {name}:{a})")),
    }
}

/// `float[N](x0, x1, ...)`, each value with enough digits to round to the same f32.
pub fn glsl_float_array(values: &[f64]) -> String {
    format!("float[{}]({})", values.len(), values.iter().map(|x| format!("{x:.9e}")).collect::<Vec<_>>().join(", "))
}

/// Gauss–Legendre nodes (ascending) and weights on [0, 1] as GLSL arrays `PREFIX_X`, `PREFIX_W`.
pub fn gauss_legendre_unit(prefix: &str, n: usize) -> Vec<(String, String)> {
    let (x, w) = brume_tables::paper::gauss_legendre(n);
    let mut nodes: Vec<(f64, f64)> = x.into_iter().zip(w).map(|(x, w)| (0.5 * (x + 1.0), 0.5 * w)).collect();
    nodes.sort_by(|a, b| a.0.total_cmp(&b.0));
    let (xs, ws): (Vec<f64>, Vec<f64>) = nodes.into_iter().unzip();
    vec![(format!("{prefix}_X"), glsl_float_array(&xs)), (format!("{prefix}_W"), glsl_float_array(&ws))]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_family_parses_its_own_names_back() {
        for name in ["table", "table:64", "cells", "paper-taylor:4", "paper-fit:8", "march:64", "quad:16", "dn", "dn:32"] {
            let m: Method = name.parse().unwrap_or_else(|e| panic!("{name}: {e}"));
            assert_eq!(m.name(), name);
        }
        for bad in ["tabel", "quad", "quad:0", "quad:x", "dn:1000", "table:7", "march:0"] {
            assert!(bad.parse::<Method>().is_err(), "{bad} should be refused");
        }
    }
}
