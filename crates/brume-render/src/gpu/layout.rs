//! The data the shaders read, declared once in Rust: `#[repr(C)]` plain-old-data structs whose
//! GLSL declarations are generated from the same field list ([`GlslStruct::glsl`]), so the two
//! languages cannot drift apart. Every struct here follows std430 (the test at the bottom
//! checks every offset against std430's rules), and integers travel as integers.

use bytemuck::{Pod, Zeroable};

/// One field of a struct shared with GLSL.
#[derive(Clone, Copy, Debug)]
pub struct GlslField {
    pub name: &'static str,
    /// GLSL type: `float`, `uint`, `int`, `vec2`, `vec3`, `vec4`, `uvec4` or `mat4`.
    pub glsl: &'static str,
    pub offset: usize,
    pub size: usize,
}

/// A Rust struct with a GLSL twin.
pub trait GlslStruct: Pod {
    const NAME: &'static str;
    fn fields() -> Vec<GlslField>;

    /// `struct NAME { ... };`
    fn glsl() -> String {
        let body: String = Self::fields().iter().map(|f| format!("    {} {};\n", f.glsl, f.name)).collect();
        format!("struct {} {{\n{body}}};\n", Self::NAME)
    }

    /// The fields alone, for a buffer block that starts with them.
    fn glsl_members() -> String {
        Self::fields().iter().map(|f| format!("    {} {};\n", f.glsl, f.name)).collect()
    }
}

/// Declares a `#[repr(C)]` Pod struct and its GLSL twin from one list of `field: RustType =>
/// "glsl type"`.
macro_rules! gpu_struct {
    ($(#[$meta:meta])* pub struct $name:ident { $($(#[$fmeta:meta])* $field:ident : $ty:ty => $glsl:literal),* $(,)? }) => {
        $(#[$meta])*
        #[repr(C)]
        #[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
        pub struct $name {
            $($(#[$fmeta])* pub $field: $ty),*
        }

        impl GlslStruct for $name {
            const NAME: &'static str = stringify!($name);
            fn fields() -> Vec<GlslField> {
                vec![$(GlslField {
                    name: stringify!($field),
                    glsl: $glsl,
                    offset: std::mem::offset_of!($name, $field),
                    size: std::mem::size_of::<$ty>(),
                }),*]
            }
        }
    };
}

gpu_struct! {
    /// The per-frame header of `FrameData` (read by the raster and scatter passes), followed in
    /// the buffer by `light_count` [`GpuLight`]s.
    pub struct FrameHeader {
        /// World to clip, column-major: infinite reversed-z (depth = near / view distance).
        view_proj: [[f32; 4]; 4] => "mat4",
        eye: [f32; 4] => "vec4",
        /// Camera right times tan(horizontal half-fov).
        right: [f32; 4] => "vec4",
        /// Camera up times tan(vertical half-fov).
        up: [f32; 4] => "vec4",
        /// Unit view direction.
        forward: [f32; 4] => "vec4",
        sigma_t: [f32; 4] => "vec4",
        sigma_s: [f32; 4] => "vec4",
        width: u32 => "uint",
        height: u32 => "uint",
        /// Near plane, metres along the view axis.
        near: f32 => "float",
        light_count: u32 => "uint",
        /// Phase model id and HG g (read only by the all-features variant), and the layer of
        /// the medium's phase function in the table array.
        phase_model: u32 => "uint",
        phase_g: f32 => "float",
        table_layer: u32 => "uint",
        pad0: u32 => "uint",
    }
}

/// `GpuLight::kind` values.
pub const LIGHT_POINT: u32 = 0;
pub const LIGHT_PROFILE: u32 = 1;

gpu_struct! {
    /// One light of a frame.
    pub struct GpuLight {
        /// Metres.
        position: [f32; 3] => "vec3",
        /// `LIGHT_POINT` or `LIGHT_PROFILE`.
        kind: u32 => "uint",
        /// Candela (point) or the scale on the profile's candela (profile).
        intensity: [f32; 3] => "vec3",
        /// Index into the profile directory (profile lights).
        profile: u32 => "uint",
        /// The photometric axis (unit; profile lights).
        aim: [f32; 3] => "vec3",
        pad0: f32 => "float",
        /// Up, orthogonal to aim (unit; profile lights).
        up: [f32; 3] => "vec3",
        pad1: f32 => "float",
    }
}

gpu_struct! {
    /// Where profile `i`'s web lies in `profile_data` (see `profiles::pack_webs`).
    pub struct ProfileEntry {
        /// First value: `nh` horizontal (or C) angles, `nv` vertical (or γ) angles (radians,
        /// ascending), then `nh * nv` candela, horizontal-major.
        offset: u32 => "uint",
        nh: u32 => "uint",
        nv: u32 => "uint",
        /// 0: type A, 1: type B, 2: type C (and EULUMDAT).
        system: u32 => "uint",
        /// The web's dark boundary lines (`Profile::dark_sides`), a bit each: 1 the first
        /// horizontal (or C) line, 2 the last, 4 the first vertical (or γ) line, 8 the last.
        dark: u32 => "uint",
        /// (To 32 bytes: std140's array stride, as `profile_dir` is a uniform buffer.)
        pad0: u32 => "uint",
        pad1: u32 => "uint",
        pad2: u32 => "uint",
    }
}

gpu_struct! {
    /// One profile light's slice tables for a frame (`methods/slices`): the slice frame and
    /// where each table starts in `slice_floats` / `slice_uints`. The shader reads it as nine
    /// RGBA32UI texels (`slice_lamp` in shaders/profile_slices.glsl, which follows this order;
    /// `slice_lamp_is_nine_texels_in_field_order` below checks the offsets it assumes).
    pub struct SliceLampGpu {
        /// Lamp to eye (unit) and the eye's distance.
        e: [f32; 3] => "vec3",
        r0: f32 => "float",
        /// φ = 0 and φ = π/2 about `e`.
        b1: [f32; 3] => "vec3",
        gamma_lo: f32 => "float",
        b2: [f32; 3] => "vec3",
        gamma_hi: f32 => "float",
        /// σt r0 per channel.
        c: [f32; 3] => "vec3",
        end_span: f32 => "float",
        /// Per channel (x, y, z): the running table N, the kernel's panels (Ŵ at each panel's
        /// start and its Legendre coefficients, `kernel_panels` in methods/slices) and its end
        /// table.
        n_offset: [u32; 4] => "uvec4",
        panel_offset: [u32; 4] => "uvec4",
        end_offset: [u32; 4] => "uvec4",
        /// The fine moments of I; the base cells' first slices and levels (in slice_uints).
        fine_offset: u32 => "uint",
        cells_offset: u32 => "uint",
        slices: u32 => "uint",
        /// Where the lamp's pixel records begin in `pixel_heads` (`NO_PIXEL_RECORD`: it has
        /// none this frame; methods/slices/records.rs).
        record_heads: u32 => "uint",
        /// Its γ rows, how far apart their means may be before a ray is walked
        /// (`lookup::row_disagreement`), and the length in ψ below which a piece with a body is
        /// held to the slices' stricter agreement (`SliceLayout::short_body_panels`).
        gammas: u32 => "uint",
        row_disagreement: f32 => "float",
        short_body: f32 => "float",
        /// The first step of the binary search over a pixel's knots: the largest power of two
        /// below the lamp's most knots in one pixel (0 without records).
        record_steps: u32 => "uint",
    }
}

gpu_struct! {
    /// One ray of `brume probe`, its geometry computed in f64 on the host.
    pub struct ProbeRayGpu {
        /// tp, h, r0, d (INF for the sky).
        geometry: [f32; 4] => "vec4",
        /// s = d - tp, r1 (unused for the sky), unused, unused.
        end: [f32; 4] => "vec4",
        /// Intensity (cd), extinction, scattering, unused.
        medium: [f32; 4] => "vec4",
    }
}

/// All shared struct declarations, in dependency order (the generated `layout.glsl`).
pub fn glsl_structs() -> String {
    [GpuLight::glsl(), ProfileEntry::glsl(), SliceLampGpu::glsl(), ProbeRayGpu::glsl()].concat()
}

/// std430 alignment and size of a GLSL type.
pub fn std430(glsl: &str) -> (usize, usize) {
    match glsl {
        "float" | "uint" | "int" => (4, 4),
        "vec2" | "uvec2" | "ivec2" => (8, 8),
        "vec3" | "uvec3" | "ivec3" => (16, 12),
        "vec4" | "uvec4" | "ivec4" => (16, 16),
        "mat4" => (16, 64),
        other => panic!("std430: unknown GLSL type {other}"),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Lays out `fields` by std430's rules and checks that Rust put each at the same offset,
    /// and that the struct's size is std430's (a multiple of its alignment, as in an array).
    fn check<T: GlslStruct>() {
        let mut offset: usize = 0;
        let mut max_align = 1;
        for f in T::fields() {
            let (align, size) = std430(f.glsl);
            offset = offset.next_multiple_of(align);
            assert_eq!(f.offset, offset, "{}.{}: Rust offset {} is not std430's {offset}", T::NAME, f.name, f.offset);
            assert_eq!(f.size, size, "{}.{}: Rust size {} is not std430's {size}", T::NAME, f.name, f.size);
            offset += size;
            max_align = max_align.max(align);
        }
        assert_eq!(std::mem::size_of::<T>(), offset.next_multiple_of(max_align), "{}: size", T::NAME);
    }

    #[test]
    fn every_shared_struct_has_std430_offsets() {
        check::<FrameHeader>();
        check::<GpuLight>();
        check::<ProfileEntry>();
        check::<SliceLampGpu>();
        check::<ProbeRayGpu>();
    }

    /// `slice_lamp` (shaders/profile_slices.glsl) reads a `SliceLampGpu` as nine texels of four
    /// u32, each field at the offset written there.
    #[test]
    fn slice_lamp_is_nine_texels_in_field_order() {
        let shader = [
            ("e", 0),
            ("r0", 12),
            ("b1", 16),
            ("gamma_lo", 28),
            ("b2", 32),
            ("gamma_hi", 44),
            ("c", 48),
            ("end_span", 60),
            ("n_offset", 64),
            ("panel_offset", 80),
            ("end_offset", 96),
            ("fine_offset", 112),
            ("cells_offset", 116),
            ("slices", 120),
            ("record_heads", 124),
            ("gammas", 128),
            ("row_disagreement", 132),
            ("short_body", 136),
            ("record_steps", 140),
        ];
        let fields: Vec<(&str, usize)> = SliceLampGpu::fields().iter().map(|f| (f.name, f.offset)).collect();
        assert_eq!(fields, shader);
        assert_eq!(std::mem::size_of::<SliceLampGpu>(), 144);
    }

    /// `FrameHeader`, `GpuLight` and `ProfileEntry` travel in uniform buffers (std140): with no
    /// arrays among their fields, std140 places each field as std430 does, and an array of them
    /// has a stride of its size if that is a multiple of 16.
    #[test]
    fn the_frame_data_is_std140_too() {
        for (name, fields, size) in [
            ("FrameHeader", FrameHeader::fields(), std::mem::size_of::<FrameHeader>()),
            ("GpuLight", GpuLight::fields(), std::mem::size_of::<GpuLight>()),
            ("ProfileEntry", ProfileEntry::fields(), std::mem::size_of::<ProfileEntry>()),
        ] {
            assert!(fields.iter().all(|f| !f.glsl.contains('[')), "{name} has an array field");
            assert_eq!(size % 16, 0, "{name}: std140 rounds a struct to 16 bytes");
        }
    }

    #[test]
    fn glsl_declarations_list_every_field_in_order() {
        let g = GpuLight::glsl();
        let names: Vec<&str> = GpuLight::fields().iter().map(|f| f.name).collect();
        let mut at = 0;
        for n in names {
            let k = g[at..].find(&format!(" {n};")).unwrap_or_else(|| panic!("{n} missing or out of order in\n{g}"));
            at += k + 1;
        }
        assert!(g.starts_with("struct GpuLight {"));
    }
}
