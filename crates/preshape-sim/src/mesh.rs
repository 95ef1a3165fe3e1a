//! Reading mesh files (the core takes meshes, not files).

use crate::Mesh;
use preshape_core::geometry::P3;

/// Reads a Wavefront OBJ file's triangles (all objects merged; polygons are triangulated).
pub fn load_obj(path: &std::path::Path) -> Result<Mesh, crate::SimError> {
    preshape_files::check(path, preshape_files::MAX_DATA_FILE)
        .map_err(|e| crate::SimError::File(e.to_string()))?;
    let (models, _) = tobj::load_obj(
        path,
        &tobj::LoadOptions {
            triangulate: true,
            single_index: false,
            ..Default::default()
        },
    )
    .map_err(|e| crate::SimError::File(format!("{}: {e}", path.display())))?;
    let mut mesh = Mesh::default();
    for m in models {
        let base = mesh.vertices.len() as u32;
        let pos = &m.mesh.positions;
        if pos.iter().any(|c| !c.is_finite()) {
            return Err(crate::SimError::File(format!(
                "{}: non-finite vertex coordinates",
                path.display()
            )));
        }
        mesh.vertices.extend(
            pos.chunks_exact(3)
                .map(|c| P3::new(c[0] as f64, c[1] as f64, c[2] as f64)),
        );
        let n = (pos.len() / 3) as u32;
        for t in m.mesh.indices.chunks_exact(3) {
            if t.iter().any(|&i| i >= n) {
                return Err(crate::SimError::File(format!(
                    "{}: face index out of range",
                    path.display()
                )));
            }
            mesh.triangles.push([t[0] + base, t[1] + base, t[2] + base]);
            mesh.labels.push(0);
        }
    }
    if mesh.triangles.is_empty() {
        return Err(crate::SimError::File(format!(
            "{}: no faces",
            path.display()
        )));
    }
    Ok(mesh)
}
