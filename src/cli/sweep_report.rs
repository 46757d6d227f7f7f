//! The parts of `sdfbake sweep` that make `report.html`: each grid's shaded render and viewer
//! page (written while the grid is at hand), then the page itself ([`sdfbake::measure::report`]).

use std::path::{Path, PathBuf};

use sdfbake::grid::DenseGrid;
use sdfbake::march::Method;
use sdfbake::measure::report::{self, ReportGrid, ViewerLink};
use sdfbake::measure::sweep::{self as sw, Sweep};
use sdfbake::render::{self, Aov, Field};
use sdfbake::sdf::Sdf;
use sdfbake::sdf::scenes::SceneView;
use sdfbake::view::{self, Page, Precision};

/// Side of each grid's render in the report.
const RENDER_SIDE: u32 = 256;

/// Grids up to this many samples (`128^3`, a 5.6 MB page) get a viewer page beside the report;
/// larger ones get the command that writes one, so a sweep to 256 or 512 stays quick and small.
const VIEWER_SAMPLES: u64 = 1 << 21;

/// Renders `grid` (shaded, the sweep's camera) to `DIR/render_RES.png` and, when it is small
/// enough, writes `DIR/view_RES.html` with the error against `reference` on its surface.
pub fn grid_extras(
    dir: &Path,
    input: &str,
    res: u32,
    grid: &DenseGrid,
    view_at: SceneView,
    reference: &dyn Sdf,
) -> sdfbake::Result<ReportGrid> {
    let field = Field::Grid(Box::new(grid.clone()));
    let (frame, _) = render::render_view(
        &field,
        view_at,
        RENDER_SIDE,
        RENDER_SIDE,
        Method::Sphere,
        true,
    )?;
    let png = dir.join(format!("render_{res}.png"));
    render::write_frame(&png, &frame, Aov::Shaded)?;
    let viewer = if grid.spec().num_samples() <= VIEWER_SAMPLES {
        let name = format!("view_{res}.html");
        let errors = view::error_samples(grid, reference, 2.0);
        let page = Page {
            grid,
            view: view_at,
            eps: field.march_config(view_at.eye).eps,
            max_steps: 256,
            title: format!("{input} at res {res}"),
            kind: format!("sweep grid at res {res}"),
            error: Some((&errors, input.to_string())),
            precision: Precision::F16,
        };
        view::write(&dir.join(&name), &page)?;
        ViewerLink::Page(name)
    } else {
        ViewerLink::Command(format!(
            "sdfbake view {input} --res {res} --reference {input} -o {}",
            dir.join(format!("view_{res}.html")).display()
        ))
    };
    Ok(ReportGrid {
        res,
        render_png: Some(png),
        viewer,
    })
}

/// Writes `DIR/report.html` and returns its path.
pub fn write(
    dir: &Path,
    sweep: &Sweep,
    note: &str,
    plots: &[(&str, &PathBuf)],
    grids: &[ReportGrid],
) -> anyhow::Result<PathBuf> {
    let path = dir.join("report.html");
    let plots: Vec<(&str, &Path)> = plots.iter().map(|(c, p)| (*c, p.as_path())).collect();
    let html = report::report_html(sweep, note, &plots, grids)?;
    sw::write_text(&path, &html)?;
    Ok(path)
}
