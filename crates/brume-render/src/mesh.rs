//! OBJ meshes (with MTL `Kd` as Lambertian reflectance), flattened to a triangle list with one
//! face normal per triangle: the raster pass and the CPU reference see the same flat triangles.

use crate::error::{Error, Result};
use brume_tables::vec3::{cross, norm, sub, Vec3};
use std::path::Path;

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

pub fn load_obj(path: &Path) -> Result<Vec<Triangle>> {
    let text = std::fs::read_to_string(path).map_err(|source| Error::Read { path: path.to_path_buf(), source })?;
    // Non-finite coordinates parse as floats in tobj; refuse them here, with their line.
    if let Some(line) = locate(&text, "v", |f| floats_ok(f, 3)) {
        return Err(mesh_error(path, Some(line), "malformed vertex: `v x y z` needs three finite numbers".into()));
    }
    let options = tobj::LoadOptions { triangulate: true, single_index: true, ..Default::default() };
    let (models, materials) = tobj::load_obj(path, &options).map_err(|e| {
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
    let mut out = Vec::new();
    for model in &models {
        let m = &model.mesh;
        let reflectance = match m.material_id {
            Some(id) => match materials.get(id).and_then(|mat| mat.diffuse) {
                Some(kd) => {
                    let kd = kd.map(|c| c as f64);
                    if kd.iter().any(|c| !(c.is_finite() && (0.0..=1.0).contains(c))) {
                        return Err(mesh_error(
                            path,
                            None,
                            format!("material {:?}: Kd = {kd:?} must be three numbers in [0, 1]", materials[id].name),
                        ));
                    }
                    kd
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
    Ok(out)
}
