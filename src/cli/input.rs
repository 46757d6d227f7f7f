//! Resolving a command's INPUT argument to a field: `scene:NAME` (built-in analytic scenes), and
//! the one place where grid files and meshes will be recognised.

use std::path::Path;

use sdfbake::render::Field;
use sdfbake::sdf::scenes::{self, SCENE_NAMES};
use sdfbake::{Error, Result};

/// How inputs that need work are turned into fields.
#[derive(Clone, Copy, Debug)]
pub struct InputOptions {
    /// Samples along the longest axis when a mesh is baked on the fly.
    #[allow(dead_code)] // read once mesh inputs are wired in
    pub res: u32,
}

/// The field named by `input`:
///
/// - `scene:NAME`: a built-in analytic scene ([`SCENE_NAMES`]); an unknown name is an error
///   listing the known ones.
/// - a path: a grid file or a mesh. Neither reader exists on this branch yet, so an existing
///   file is refused with a clear message and a missing one is a not-found error.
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
    let _ = opts;
    if !path.exists() {
        return Err(Error::io(
            path,
            std::io::Error::new(std::io::ErrorKind::NotFound, "no such file"),
        ));
    }
    // Grid files (native, NPY, EXR) and meshes (baked at `opts.res`) are resolved here once
    // their readers land.
    Err(Error::unsupported(
        path,
        "this build renders scene:NAME inputs only; grid files and meshes are not readable here yet",
    ))
}
