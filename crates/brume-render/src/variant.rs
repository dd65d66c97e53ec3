//! What a scene needs, derived from it: whether the scatter pass runs at all, which phase
//! functions are compiled and tabulated, whether the medium is grey, which light kinds and
//! output layers there are. The shaders are compiled for exactly this (macro definitions), and
//! tables are baked only for the phase functions listed. `prune: false` builds the all-features
//! variant instead (every phase function chosen at run time, per-channel geometry, the scatter
//! pass always), which `brume bench --no-prune` measures against.

use crate::methods::Method;
use crate::scene::{LightKind, Scene};
use brume_photometry::System;
use brume_tables::Phase;

/// Output layers besides the final radiance.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Layers {
    pub surface: bool,
    pub airlight: bool,
    pub depth: bool,
}

impl Layers {
    pub const ALL: Layers = Layers { surface: true, airlight: true, depth: true };

    pub fn names(&self) -> Vec<&'static str> {
        [("surface", self.surface), ("airlight", self.airlight), ("depth", self.depth)]
            .iter()
            .filter(|(_, on)| *on)
            .map(|(n, _)| *n)
            .collect()
    }
}

/// The asymmetry compiled into the all-features variant when the scene has no HG medium.
pub const UNPRUNED_DEFAULT_G: f64 = 0.85;

#[derive(Clone, Debug, PartialEq)]
pub struct Variant {
    pub prune: bool,
    /// Run the scatter pass (and bake tables).
    pub scatter: bool,
    /// Phase functions compiled in and tabulated, in table-layer order.
    pub phases: Vec<Phase>,
    /// Table layer of the scene's own phase function.
    pub phase_layer: usize,
    /// One extinction for all channels: the geometric part is computed once.
    pub grey: bool,
    /// Light kinds compiled in, in `LightKind::ALL` order.
    pub light_kinds: Vec<LightKind>,
    /// Profiles (intensity distributions) uploaded.
    pub profiles: usize,
    /// The web systems (types A, B, C) whose code is compiled in: those of the scene's
    /// profiles, or all three without pruning. The shaders fold the others away
    /// (`PROFILE_WEB_A`, `_B`, `_C`; shaders/profile.glsl, `profile_system`).
    pub web_systems: Vec<System>,
    pub layers: Layers,
    /// Why the scatter pass is left out, when it is.
    pub no_scatter_reason: Option<String>,
    /// The airlight method compiled into the scatter pass.
    pub method: Method,
    /// Compositor mode: the scatter pass reads the host's surface radiance and distances
    /// (`COMPOSITOR`) and no raster pass runs.
    pub compositor: bool,
    /// Light culling compiled in (`cull.rs`).
    pub cull: Option<crate::cull::CullSettings>,
}

impl Variant {
    pub fn for_scene(scene: &Scene, prune: bool) -> Variant {
        let m = &scene.medium;
        let scatters = m.scattering().iter().any(|&s| s > 0.0);
        let e = m.extinction;
        let layers = scene.layers;
        if !prune {
            let g = match m.phase {
                Phase::HenyeyGreenstein { g } => g,
                _ => UNPRUNED_DEFAULT_G,
            };
            let phases = vec![Phase::Isotropic, Phase::HenyeyGreenstein { g }, Phase::Rayleigh, Phase::NishitaHazy, Phase::NishitaMurky];
            let phase_layer = phases.iter().position(|p| p.shader_id() == m.phase.shader_id()).expect("every model is listed");
            return Variant {
                prune,
                scatter: true,
                phases,
                phase_layer,
                grey: false,
                light_kinds: LightKind::ALL.to_vec(),
                profiles: scene.profiles.len(),
                web_systems: System::ALL.to_vec(),
                layers,
                no_scatter_reason: None,
                method: Method::default(),
                compositor: false,
                cull: None,
            };
        }
        let no_scatter_reason = if !scatters {
            Some("the medium does not scatter (σs = 0 in every channel)".to_string())
        } else if scene.lights.is_empty() {
            Some("the scene has no lights".to_string())
        } else {
            None
        };
        let scatter = no_scatter_reason.is_none();
        Variant {
            prune,
            scatter,
            phases: if scatter { vec![m.phase] } else { vec![] },
            phase_layer: 0,
            grey: e[0] == e[1] && e[1] == e[2],
            light_kinds: LightKind::ALL.into_iter().filter(|k| scene.lights.iter().any(|l| l.kind() == *k)).collect(),
            profiles: scene.profiles.len(),
            web_systems: System::ALL.into_iter().filter(|s| scene.profiles.iter().any(|p| p.profile.system == *s)).collect(),
            layers,
            no_scatter_reason,
            method: Method::default(),
            compositor: false,
            cull: None,
        }
    }

    pub fn has_kind(&self, kind: LightKind) -> bool {
        self.light_kinds.contains(&kind)
    }

    /// What was compiled in and what was left out, and why, one line each.
    pub fn explain(&self) -> Vec<String> {
        let mut lines = Vec::new();
        if !self.prune {
            lines.push("all-features variant (--no-prune): nothing is left out".to_string());
        }
        match &self.no_scatter_reason {
            Some(why) => lines.push(format!("left out: the scatter pass, its shader and every table, because {why}")),
            None if self.compositor => lines.push(
                "compiled in: the scatter pass, compositing onto the host's surface radiance and distances (compositor mode: \
                 no raster pass)"
                    .to_string(),
            ),
            None => lines.push("compiled in: the scatter pass (compute, after the raster subpass)".to_string()),
        }
        if self.scatter {
            let names: Vec<String> = self.phases.iter().map(describe_phase).collect();
            lines.push(format!("compiled in: airlight method {}", self.method));
            lines.push(format!("compiled in: phase function(s) {}", names.join(", ")));
            if self.prune {
                let unused: Vec<&str> = ["isotropic", "hg", "rayleigh", "nishita-hazy", "nishita-murky"]
                    .into_iter()
                    .filter(|n| !self.phases.iter().any(|p| p.model_name() == *n))
                    .collect();
                lines.push(format!(
                    "left out: phase functions {} and their tables, because the medium does not use them",
                    unused.join(", ")
                ));
            }
            lines.push(if self.grey {
                "compiled in: the grey-medium path (one extinction for all channels: geometry once per light)".to_string()
            } else {
                "compiled in: per-channel geometry (the extinction differs between channels, or pruning is off)".to_string()
            });
        }
        match self.light_kinds.is_empty() {
            true => lines.push("left out: light code, because the scene has no lights".to_string()),
            false => {
                let kinds: Vec<&str> = self.light_kinds.iter().map(|k| k.name()).collect();
                lines.push(format!("compiled in: light kind(s) {}", kinds.join(", ")))
            }
        }
        if self.prune && !self.light_kinds.is_empty() {
            for kind in LightKind::ALL.into_iter().filter(|k| !self.has_kind(*k)) {
                lines.push(format!("left out: the {kind}-light code, because the scene has no {kind} light"));
            }
        }
        if self.scatter {
            for &kind in &self.light_kinds {
                lines.push(format!("compiled in: {kind} lights by {}", self.method.imp().describe(kind)));
            }
        }
        if self.has_kind(LightKind::Profile) {
            lines.push(format!("compiled in: {} intensity distribution(s)", self.profiles));
            let names = |want: bool| -> Vec<&str> {
                System::ALL.iter().filter(|s| self.web_systems.contains(s) == want).map(|s| s.name()).collect()
            };
            lines.push(format!("compiled in: the code of web type(s) {}", names(true).join(", ")));
            if !names(false).is_empty() {
                lines.push(format!(
                    "left out: the code of web type(s) {}, because no profile of the scene uses them",
                    names(false).join(", ")
                ));
            }
        }
        if self.scatter {
            lines.push(match &self.cull {
                Some(c) => format!(
                    "compiled in: light culling per {0}×{0} tile, of the airlight and the surfaces' lighting, leaving out at most {1:e} of each pixel's total",
                    c.tile, c.epsilon
                ),
                None => {
                    format!("left out: light culling (off, or fewer than {} lights): every light at every pixel", crate::cull::MIN_LIGHTS)
                }
            });
        }
        let asked = self.layers.names();
        lines.push(format!("layers written: R, G, B{}", asked.iter().map(|n| format!(", {n}")).collect::<String>()));
        lines
    }
}

fn describe_phase(p: &Phase) -> String {
    match p {
        Phase::HenyeyGreenstein { g } => format!("hg (g = {g})"),
        other => other.model_name().to_string(),
    }
}
