//! A pass's shader interface, written once in Rust: the list of what its shaders read and
//! write. From it come both the descriptor set layout and the GLSL declarations (with their
//! binding numbers), so a binding number is never written by hand in either language.

use crate::gpu::layout::{FrameHeader, GlslStruct};
use brume_vk::pipeline::{Binding, DescriptorLayout};
use brume_vk::{vk, Context};
use std::sync::Arc;

/// What a binding holds.
#[derive(Clone, Debug, PartialEq)]
pub enum Slot {
    /// The frame header and room for `lights` lights (`frame.glsl`'s `frame`): a uniform
    /// buffer, std140 (the shared structs' std430 offsets are std140's too: `gpu/layout.rs`).
    /// On lavapipe a storage buffer's loads cost 2.8× the whole scatter pass of seven point
    /// lights (issue 13, item 3, docs/culling.md).
    FrameData {
        lights: u32,
    },
    /// `uniform NAME_block { ELEM data[count]; } NAME` (std140): a small table fixed when the
    /// renderer is built. On lavapipe a uniform buffer's load with a dynamically uniform index
    /// is one vector gather, a storage buffer's a loop over the group's invocations.
    UniformArray {
        element: &'static str,
        count: u32,
    },
    /// `readonly buffer { ELEM data[]; } NAME`.
    ReadBuffer {
        element: &'static str,
    },
    /// `writeonly buffer { ELEM data[]; } NAME`.
    WriteBuffer {
        element: &'static str,
    },
    /// A read/write buffer `{ ELEM data[]; } NAME`.
    Buffer {
        element: &'static str,
    },
    /// `uniform SAMPLER NAME`: a uniform texel buffer read by `texelFetch` (`Buffer::texels`),
    /// `samplerBuffer` for float texels (RGBA32F or R32F, as its view says), `usamplerBuffer`
    /// for R32UI.
    TexelBuffer {
        sampler: &'static str,
    },
    Sampler2D,
    Sampler2DArray,
    /// `writeonly image2D` with a format qualifier.
    WriteImage {
        format: &'static str,
    },
    /// A read/write `image2D` with a format qualifier.
    Image {
        format: &'static str,
    },
}

impl Slot {
    fn descriptor_type(&self) -> vk::DescriptorType {
        match self {
            Slot::FrameData { .. } | Slot::UniformArray { .. } => vk::DescriptorType::UNIFORM_BUFFER,
            Slot::ReadBuffer { .. } | Slot::WriteBuffer { .. } | Slot::Buffer { .. } => vk::DescriptorType::STORAGE_BUFFER,
            Slot::TexelBuffer { .. } => vk::DescriptorType::UNIFORM_TEXEL_BUFFER,
            Slot::Sampler2D | Slot::Sampler2DArray => vk::DescriptorType::COMBINED_IMAGE_SAMPLER,
            Slot::WriteImage { .. } | Slot::Image { .. } => vk::DescriptorType::STORAGE_IMAGE,
        }
    }
}

#[derive(Clone, Debug)]
pub struct Entry {
    /// The GLSL name.
    pub name: String,
    pub slot: Slot,
    pub stages: vk::ShaderStageFlags,
}

/// The bindings of one descriptor set (set 0), numbered in the order they were added.
#[derive(Clone, Debug, Default)]
pub struct Interface {
    entries: Vec<Entry>,
}

impl Interface {
    pub fn new() -> Interface {
        Interface::default()
    }

    pub fn add(&mut self, name: &str, slot: Slot, stages: vk::ShaderStageFlags) -> &mut Interface {
        assert!(self.binding_of(name).is_none(), "binding {name} declared twice");
        self.entries.push(Entry { name: name.to_string(), slot, stages });
        self
    }

    pub fn entries(&self) -> &[Entry] {
        &self.entries
    }

    /// The binding number of `name`.
    pub fn binding_of(&self, name: &str) -> Option<u32> {
        self.entries.iter().position(|e| e.name == name).map(|i| i as u32)
    }

    /// The binding number of `name`, which the pass declared.
    pub fn binding(&self, name: &str) -> u32 {
        self.binding_of(name).unwrap_or_else(|| panic!("no binding {name} in this interface"))
    }

    pub fn bindings(&self) -> Vec<Binding> {
        self.entries
            .iter()
            .enumerate()
            .map(|(i, e)| Binding { binding: i as u32, ty: e.slot.descriptor_type(), stages: e.stages, count: 1 })
            .collect()
    }

    pub fn layout(&self, ctx: &Context) -> brume_vk::Result<Arc<DescriptorLayout>> {
        DescriptorLayout::new(ctx, &self.bindings())
    }

    /// GLSL declarations of every binding (the generated `bindings.glsl`).
    pub fn glsl(&self) -> String {
        let mut out = String::from("// Generated from the pass's interface in brume-render/src/gpu/interface.rs.\n");
        for (i, e) in self.entries.iter().enumerate() {
            let at = format!("set = 0, binding = {i}");
            let name = &e.name;
            out.push_str(&match &e.slot {
                Slot::FrameData { lights } => format!(
                    "layout(std140, {at}) uniform FrameData {{\n{}    GpuLight lights[{lights}];\n}} frame;\n",
                    FrameHeader::glsl_members()
                ),
                Slot::UniformArray { element, count } => {
                    format!("layout(std140, {at}) uniform {name}_block {{ {element} data[{count}]; }} {name};\n")
                }
                Slot::ReadBuffer { element } => {
                    format!("layout(std430, {at}) readonly buffer {name}_block {{ {element} data[]; }} {name};\n")
                }
                Slot::WriteBuffer { element } => {
                    format!("layout(std430, {at}) writeonly buffer {name}_block {{ {element} data[]; }} {name};\n")
                }
                Slot::Buffer { element } => format!("layout(std430, {at}) buffer {name}_block {{ {element} data[]; }} {name};\n"),
                Slot::TexelBuffer { sampler } => format!("layout({at}) uniform {sampler} {name};\n"),
                Slot::Sampler2D => format!("layout({at}) uniform sampler2D {name};\n"),
                Slot::Sampler2DArray => format!("layout({at}) uniform sampler2DArray {name};\n"),
                Slot::WriteImage { format } => format!("layout({at}, {format}) uniform writeonly image2D {name};\n"),
                Slot::Image { format } => format!("layout({at}, {format}) uniform image2D {name};\n"),
            });
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bindings_and_declarations_come_from_one_list() {
        let c = vk::ShaderStageFlags::COMPUTE;
        let mut i = Interface::new();
        i.add("frame", Slot::FrameData { lights: 3 }, c).add("depth_image", Slot::Sampler2D, c).add(
            "out",
            Slot::WriteImage { format: "rgba32f" },
            c,
        );
        let g = i.glsl();
        assert!(g.contains("uniform FrameData {") && g.contains("GpuLight lights[3];"), "{g}");
        assert_eq!(i.bindings()[0].ty, vk::DescriptorType::UNIFORM_BUFFER);
        assert!(g.contains("binding = 1) uniform sampler2D depth_image;"), "{g}");
        assert!(g.contains("binding = 2, rgba32f) uniform writeonly image2D out;"), "{g}");
        assert_eq!(i.bindings()[2].ty, vk::DescriptorType::STORAGE_IMAGE);
        assert_eq!(i.binding("depth_image"), 1);
    }
}
