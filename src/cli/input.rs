//! Resolving a command's INPUT argument to a field: `scene:NAME` (built-in analytic scenes), a
//! grid file (native, NPY with sidecar, EXR; recognised by content), or a mesh (`.obj`, `.gltf`,
//! `.glb`, `.stl`, `.ply`; baked on the fly at `--res`). A file that is neither a grid by
//! content nor has a grid or mesh extension is refused as an unsupported mesh format.

use std::path::Path;

use sdfbake::grid::GridSpec;
use sdfbake::grid::io::GridFormat;
use sdfbake::grid::io::native::AnyGrid;
use sdfbake::query::{MeshSdf, SignMethod};
use sdfbake::render::Field;
use sdfbake::sdf::scenes::{self, SCENE_NAMES};
use sdfbake::{Error, Result};

/// How inputs that need work are turned into fields.
#[derive(Clone, Copy, Debug)]
pub struct InputOptions {
    /// Samples along the longest axis when a mesh is baked on the fly.
    pub res: u32,
}

/// The field named by `input`:
///
/// - `scene:NAME`: a built-in analytic scene ([`SCENE_NAMES`]); an unknown name is an error
///   listing the known ones.
/// - a path with a mesh extension: the mesh, baked densely at `opts.res` samples along its
///   longest axis (2 voxels of padding, fast-winding signs);
/// - any other path: a grid file, its format found from its first bytes; if it is not one and
///   its extension is not a grid extension, the error is [`sdfbake::mesh::unsupported_format`]
///   (`render x.fbx` names the mesh formats rather than the grid magics).
pub fn load_input(input: &str, opts: &InputOptions) -> Result<Field> {
    if let Some(name) = input.strip_prefix("scene:") {
        let s = scenes::scene(name).ok_or_else(|| {
            Error::InvalidArgument(format!(
                "unknown scene '{name}' (known: {})",
                SCENE_NAMES
                    .iter()
                    .map(|n| format!("scene:{n}"))
                    .collect::<Vec<_>>()
                    .join(", ")
            ))
        })?;
        return Ok(Field::Analytic {
            sdf: s.sdf,
            view: Some(s.view),
        });
    }
    let path = Path::new(input);
    if !path.exists() {
        return Err(Error::io(
            path,
            std::io::Error::new(std::io::ErrorKind::NotFound, "no such file"),
        ));
    }
    if is_mesh_path(path) {
        let (mesh, _) = sdfbake::mesh::load(path)?;
        let spec = GridSpec::from_bounds_res(mesh.bounds(), opts.res, super::common::DEFAULT_PAD)?;
        // Before the BVH and the grid are allocated: a --res of 60000 is within the per-axis
        // limit but needs terabytes.
        super::common::check_grid_memory(
            &spec,
            mesh.num_triangles(),
            &format!("baking {input} on the fly at --res {}", opts.res),
            "use a smaller --res, or bake it once with sdfbake bake and pass the grid",
        )
        .map_err(|e| match e.downcast::<Error>() {
            Ok(e) => e,
            Err(e) => Error::TooLarge(format!("{e:#}")),
        })?;
        let sdf = MeshSdf::new(&mesh, SignMethod::FastWinding);
        let (grid, _) = sdfbake::bake::bake_mesh(&sdf, &spec, None);
        return Ok(Field::Grid(Box::new(grid)));
    }
    let is_grid_ext = path.extension().and_then(|e| e.to_str()).is_some_and(|e| {
        GridFormat::ALL
            .iter()
            .any(|f| e.eq_ignore_ascii_case(f.extension()))
    });
    if !is_grid_ext && sdfbake::grid::io::detect_format(path).is_err() {
        return Err(Error::unsupported(
            path,
            format!(
                "{}, and not a grid file (.sdfb .npy .exr) by its content",
                sdfbake::mesh::unsupported_format_detail(path)
            ),
        ));
    }
    let (grid, _meta) = sdfbake::grid::io::load_any(path)?;
    Ok(match grid {
        AnyGrid::Dense(g) => Field::Grid(Box::new(g)),
        AnyGrid::Sparse(g) => Field::Grid(Box::new(g)),
    })
}

/// True for file names with a mesh extension ([`sdfbake::mesh::MESH_EXTENSIONS`], any case).
pub fn is_mesh_path(path: &Path) -> bool {
    sdfbake::mesh::is_mesh_path(path)
}
