//! OBJ meshes (with MTL `Kd` as Lambertian reflectance), flattened to a triangle list with one
//! face normal per triangle: the raster pass and the CPU reference see the same flat triangles.

use crate::error::{Error, Result};
use brume_tables::vec3::{cross, norm, sub, Vec3};
use std::path::{Path, PathBuf};

/// Reflectance of faces without a material.
pub const DEFAULT_REFLECTANCE: f64 = 0.5;

#[derive(Clone, Copy, Debug)]
pub struct Triangle {
    pub vertices: [Vec3; 3],
    /// Unit face normal (counter-clockwise winding).
    pub normal: Vec3,
    pub reflectance: [f64; 3],
}

fn mesh_error(path: &Path, line: Option<usize>, message: String) -> Error {
    Error::Mesh { path: path.to_path_buf(), line, message }
}

/// The first line of `text` that looks like the cause of a tobj error (tobj reports none).
fn locate(text: &str, prefix: &str, well_formed: impl Fn(&[&str]) -> bool) -> Option<usize> {
    text.lines().enumerate().find_map(|(i, line)| {
        let mut fields = line.split_whitespace();
        (fields.next() == Some(prefix) && !well_formed(&fields.collect::<Vec<_>>())).then_some(i + 1)
    })
}

fn floats_ok(fields: &[&str], min: usize) -> bool {
    fields.len() >= min && fields.iter().all(|f| f.parse::<f64>().map(|v| v.is_finite()).unwrap_or(false))
}

/// A mesh's triangles and the material libraries it read (inputs, like the OBJ itself).
pub struct LoadedMesh {
    pub triangles: Vec<Triangle>,
    pub mtl_files: Vec<PathBuf>,
}

/// Reads an MTL library brume's way: only `newmtl` and `Kd` matter (others are ignored), and
/// `Kd` is one value (grey) or three, each in [0, 1]. tobj's own MTL reader panics on `Kd 0.5`
/// (issue 15, item 13) and names no line, so the library is checked here and handed to tobj
/// only in the form it reads safely.
fn read_mtl(path: &Path) -> Result<String> {
    let bytes = std::fs::read(path).map_err(|e| mesh_error(path, None, format!("cannot read this material library: {e}")))?;
    let text = String::from_utf8_lossy(&bytes);
    let text = text.strip_prefix('\u{feff}').unwrap_or(&text);
    let mut clean = String::new();
    let mut in_material = false;
    for (i, line) in text.lines().enumerate() {
        let line = line.split('#').next().unwrap_or("");
        let mut fields = line.split_whitespace();
        match fields.next() {
            Some("newmtl") => {
                let name = line.trim_start().strip_prefix("newmtl").unwrap_or("").trim();
                if name.is_empty() {
                    return Err(mesh_error(path, Some(i + 1), "newmtl needs a material name".into()));
                }
                clean += &format!("newmtl {name}\n");
                in_material = true;
            }
            Some("Kd") => {
                let values: Vec<&str> = fields.collect();
                if !in_material {
                    return Err(mesh_error(path, Some(i + 1), "Kd before any newmtl; name the material first".into()));
                }
                let kd: Vec<f64> = values.iter().map(|v| v.parse::<f64>().unwrap_or(f64::NAN)).collect();
                let rgb = match kd.as_slice() {
                    [g] => [*g; 3],
                    [r, g, b] => [*r, *g, *b],
                    _ => {
                        return Err(mesh_error(
                            path,
                            Some(i + 1),
                            format!("Kd {}: give one number (grey) or three (r g b), each in [0, 1]", values.join(" ")),
                        ))
                    }
                };
                if rgb.iter().any(|c| !(0.0..=1.0).contains(c)) {
                    return Err(mesh_error(
                        path,
                        Some(i + 1),
                        format!("Kd {}: a diffuse reflectance must be in [0, 1] (energy conservation)", values.join(" ")),
                    ));
                }
                clean += &format!("Kd {:?} {:?} {:?}\n", rgb[0], rgb[1], rgb[2]);
            }
            _ => {}
        }
    }
    Ok(clean)
}

pub fn load_obj(path: &Path) -> Result<LoadedMesh> {
    let bytes = std::fs::read(path).map_err(|cause| Error::Read { path: path.to_path_buf(), cause })?;
    let text = String::from_utf8(bytes).map_err(|e| mesh_error(path, None, format!("not UTF-8 text: {e}")))?;
    // A UTF-8 byte-order mark is not part of the first line.
    let text = text.strip_prefix('\u{feff}').unwrap_or(&text).to_string();
    // Non-finite coordinates parse as floats in tobj; refuse them here, with their line, and
    // refuse coordinates beyond what the f32 GPU side can hold.
    if let Some(line) = locate(&text, "v", |f| floats_ok(f, 3)) {
        return Err(mesh_error(path, Some(line), "malformed vertex: `v x y z` needs three finite numbers".into()));
    }
    let limit = crate::scene::MAX_COORDINATE;
    if let Some(line) = locate(&text, "v", |f| f.iter().take(3).all(|c| c.parse::<f64>().map(|v| v.abs() <= limit).unwrap_or(false))) {
        return Err(mesh_error(path, Some(line), format!("vertex coordinate out of range; brume takes coordinates within ±{limit:e} m")));
    }
    let folder = path.parent().unwrap_or(Path::new("."));
    let mtl_files = std::cell::RefCell::new(Vec::new());
    let mtl_error = std::cell::RefCell::new(None);
    let material_loader = |name: &Path| {
        let file = folder.join(name);
        mtl_files.borrow_mut().push(file.clone());
        match read_mtl(&file) {
            Ok(clean) => tobj::load_mtl_buf(&mut clean.as_bytes()),
            Err(e) => {
                mtl_error.borrow_mut().get_or_insert(e);
                Err(tobj::LoadError::OpenFileFailed)
            }
        }
    };
    let options = tobj::LoadOptions { triangulate: true, single_index: true, ..Default::default() };
    let loaded = tobj::load_obj_buf(&mut text.as_bytes(), &options, material_loader);
    if let Some(e) = mtl_error.into_inner() {
        let line = locate(&text, "mtllib", |_| false);
        return Err(Error::Mesh {
            path: path.to_path_buf(),
            line,
            message: format!("its material library: {e} (mtllib paths are relative to the OBJ file)"),
        });
    }
    let (models, materials) = loaded.map_err(|e| {
        let line = match e {
            tobj::LoadError::NormalParseError => locate(&text, "vn", |f| floats_ok(f, 3)),
            tobj::LoadError::TexcoordParseError => locate(&text, "vt", |f| floats_ok(f, 1)),
            tobj::LoadError::FaceParseError | tobj::LoadError::FaceVertexOutOfBounds | tobj::LoadError::InvalidPolygon => {
                let count = text.lines().filter(|l| l.trim_start().starts_with("v ")).count() as i64;
                locate(&text, "f", |f| {
                    f.len() >= 3
                        && f.iter().all(|v| {
                            v.split('/').next().and_then(|i| i.parse::<i64>().ok()).map(|i| i != 0 && i.abs() <= count).unwrap_or(false)
                        })
                })
            }
            _ => None,
        };
        mesh_error(path, line, format!("malformed OBJ: {e}"))
    })?;
    let materials = materials.map_err(|e| mesh_error(path, None, format!("cannot load its MTL material library: {e}")))?;
    warn_about_usemtl(path, &text, &materials);
    let mut out = Vec::new();
    for model in &models {
        let m = &model.mesh;
        let reflectance = match m.material_id {
            Some(id) => match materials.get(id).and_then(|mat| mat.diffuse) {
                Some(kd) => {
                    // Checked in [0, 1] by read_mtl, and written there exactly as an f64 prints.
                    kd.map(|c| c as f64)
                }
                None => [DEFAULT_REFLECTANCE; 3],
            },
            None => [DEFAULT_REFLECTANCE; 3],
        };
        let p = |i: u32| {
            let i = i as usize * 3;
            [m.positions[i] as f64, m.positions[i + 1] as f64, m.positions[i + 2] as f64]
        };
        for tri in m.indices.chunks_exact(3) {
            let vertices = [p(tri[0]), p(tri[1]), p(tri[2])];
            let n = cross(sub(vertices[1], vertices[0]), sub(vertices[2], vertices[0]));
            let len = norm(n);
            if len == 0.0 {
                continue; // degenerate: covers no pixel
            }
            out.push(Triangle { vertices, normal: n.map(|c| c / len), reflectance });
        }
    }
    if out.is_empty() {
        tracing::warn!("{}: the mesh has no faces (or only degenerate ones); it covers no pixel", path.display());
    }
    Ok(LoadedMesh { triangles: out, mtl_files: mtl_files.into_inner() })
}

/// Warns (does not fail) where `usemtl` names a material no library defines: tobj gives those
/// faces no material, so they get the default reflectance.
fn warn_about_usemtl(path: &Path, text: &str, materials: &[tobj::Material]) {
    for (i, line) in text.lines().enumerate() {
        if let Some(name) = line.trim_start().strip_prefix("usemtl") {
            let name = name.trim();
            if !name.is_empty() && !materials.iter().any(|m| m.name == name) {
                tracing::warn!(
                    "{}:{}: usemtl {name:?}: no such material in its libraries; its faces get reflectance {DEFAULT_REFLECTANCE}",
                    path.display(),
                    i + 1
                );
            }
        }
    }
}
