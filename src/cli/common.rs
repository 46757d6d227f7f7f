//! Helpers shared by the subcommands: vector arguments, memory limits, progress bars.

use anyhow::Result;
use glam::{UVec3, Vec3};

/// Parses `X,Y,Z` into a vector.
#[allow(dead_code)] // for the camera flags of render and ray
pub fn parse_vec3(s: &str) -> Result<Vec3, String> {
    let parts: Vec<&str> = s.split(',').map(str::trim).collect();
    if parts.len() != 3 {
        return Err(format!("expected X,Y,Z, got '{s}'"));
    }
    let mut v = [0.0f32; 3];
    for (o, p) in v.iter_mut().zip(&parts) {
        *o = p.parse().map_err(|_| format!("'{p}' is not a number"))?;
        if !o.is_finite() {
            return Err(format!("'{p}' is not finite"));
        }
    }
    Ok(Vec3::from(v))
}

/// Parses `X,Y,Z` into unsigned dims.
pub fn parse_uvec3(s: &str) -> Result<UVec3, String> {
    let parts: Vec<&str> = s.split(',').map(str::trim).collect();
    if parts.len() != 3 {
        return Err(format!("expected X,Y,Z, got '{s}'"));
    }
    let mut v = [0u32; 3];
    for (o, p) in v.iter_mut().zip(&parts) {
        *o = p
            .parse()
            .map_err(|_| format!("'{p}' is not a whole number"))?;
    }
    Ok(UVec3::from(v))
}

/// Refuses work that needs more than `max_mib` (if given) or 80% of the available memory: the
/// library's one check ([`sdfbake::memory::check`]), with the limit in MiB as the flags give it.
pub fn check_memory(needed: u64, max_mib: Option<u64>, what: &str, hint: &str) -> Result<()> {
    let max_bytes = max_mib.map(|m| m.saturating_mul(1 << 20));
    Ok(sdfbake::memory::check(needed, max_bytes, what, hint)?)
}

/// Refuses a dense grid of `spec` that would not fit in memory (see [`check_memory`]), before
/// anything is allocated: the grid's values plus, for a mesh bake, about 600 bytes per
/// triangle for the BVH and winding-number data. `what` names the grid ("a dense 64x64x64
/// grid of bunny.obj"), `hint` says what to change.
pub fn check_grid_memory(
    spec: &sdfbake::grid::GridSpec,
    triangles: usize,
    what: &str,
    hint: &str,
) -> Result<()> {
    let needed = spec
        .dense_bytes()
        .saturating_add((triangles as u64).saturating_mul(600));
    check_memory(
        needed,
        None,
        &format!(
            "{what} ({}x{}x{} samples)",
            spec.dims.x, spec.dims.y, spec.dims.z
        ),
        hint,
    )
}

/// Padding around a mesh's (or field's) box, in voxels, wherever a grid is made from a
/// resolution: `bake`, `sweep`, `demo`, and the on-the-fly bakes of `render`, `ray` and `query`
/// inputs. One default, so `--res 128` is the same voxel size in every command.
pub use sdfbake::bake::options::DEFAULT_PAD;

/// `scene:NAME` for each name, comma-separated: the lists in `--help` are made from the same
/// lists the commands accept.
pub fn scene_list(names: &[&str]) -> String {
    names
        .iter()
        .map(|n| format!("scene:{n}"))
        .collect::<Vec<_>>()
        .join(", ")
}

/// The scenes `render`, `ray` and `bake`-style inputs accept (every built-in scene).
pub fn render_scenes() -> String {
    scene_list(sdfbake::sdf::scenes::SCENE_NAMES)
}

/// The scenes `eval` and `sweep` can measure against (the bounded ones).
pub fn measured_scenes() -> String {
    scene_list(&sdfbake::measure::reference::scene_names())
}

/// Prints `value` as one JSON line when `json`, and writes it to `output` (atomically) when
/// given: the `-o/--output` of commands whose result is a report (`info`, `eval`, `ray`).
/// Returns whether the human summary should still be printed (not under `--json`).
pub fn emit_report(
    value: &serde_json::Value,
    json: bool,
    output: Option<&std::path::Path>,
) -> Result<bool> {
    if let Some(path) = output {
        let text = format!("{value:#}\n");
        sdfbake::grid::io::write_atomic(path, |w| {
            std::io::Write::write_all(w, text.as_bytes()).map_err(|e| sdfbake::Error::io(path, e))
        })?;
    }
    if json {
        super::print_json(value);
    }
    Ok(!json)
}

/// Checks that a report's `-o/--output` can be written, before any work.
pub fn check_report_output(output: Option<&std::path::Path>) -> Result<()> {
    if let Some(p) = output {
        sdfbake::grid::io::check_writable(p)?;
    }
    Ok(())
}

/// Runs `f` on a rayon pool of `threads` threads (the global pool when `None`), refusing 0 and
/// more than [`sdfbake::bake::options::MAX_THREADS`]: the library's one pool set-up.
pub fn with_threads<T: Send>(threads: Option<usize>, f: impl FnOnce() -> T + Send) -> Result<T> {
    Ok(sdfbake::bake::options::with_threads(threads, f)?)
}
