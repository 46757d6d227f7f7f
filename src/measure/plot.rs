//! PNG plots of a sweep: error against resolution on log-log axes with the fitted order, and
//! error against bake time. Drawn with plotters' pure-Rust bitmap backend, text in DejaVu Sans
//! embedded from `data/fonts/` (no system font lookup), encoded with the `png` crate.

use std::io::Write;
use std::path::Path;
use std::sync::Once;

use plotters::prelude::*;

use super::reference::Feature;
use super::sweep::{Sweep, SweepRow};
use crate::error::{Error, Result};
use crate::grid::io::write_atomic;

/// DejaVu Sans 2.37 (Debian fonts-dejavu-core 2.37-6; licence and provenance in
/// `data/README.md`).
static FONT: &[u8] = include_bytes!("../../data/fonts/DejaVuSans.ttf");
const FAMILY: &str = "sans-serif";

/// Width and height of every plot, pixels.
pub const PLOT_SIZE: (u32, u32) = (1200, 700);
/// Width of the legend panel at the right of each plot, pixels.
const LEGEND_WIDTH: u32 = 340;

fn register_font() {
    static ONCE: Once = Once::new();
    ONCE.call_once(|| {
        // The font is compiled in and parsed by ab_glyph; a failure here is a build defect,
        // which the plot tests catch.
        let _ = plotters::style::register_font(FAMILY, FontStyle::Normal, FONT);
    });
}

/// One plotted curve.
struct Curve {
    label: String,
    color: RGBColor,
    points: Vec<(f64, f64)>,
}

const BLUE_: RGBColor = RGBColor(31, 119, 180);
const RED_: RGBColor = RGBColor(214, 39, 40);
const GREEN_: RGBColor = RGBColor(44, 160, 44);
const ORANGE_: RGBColor = RGBColor(255, 127, 14);
const GREY_: RGBColor = RGBColor(90, 90, 90);
const PURPLE_: RGBColor = RGBColor(148, 103, 189);
const BROWN_: RGBColor = RGBColor(140, 86, 75);
const PINK_: RGBColor = RGBColor(227, 119, 194);
const TEAL_: RGBColor = RGBColor(23, 190, 207);

fn positive(points: impl IntoIterator<Item = (f64, f64)>) -> Vec<(f64, f64)> {
    points
        .into_iter()
        .filter(|&(x, y)| x > 0.0 && y > 0.0 && x.is_finite() && y.is_finite())
        .collect()
}

fn error_curves(s: &Sweep, x: impl Fn(&SweepRow) -> f64) -> Vec<Curve> {
    let pick = |label: &str, color, f: &dyn Fn(&SweepRow) -> Option<f64>| Curve {
        label: label.into(),
        color,
        points: positive(s.rows.iter().filter_map(|r| f(r).map(|e| (x(r), e)))),
    };
    let band = s.config.band_voxels;
    let mut curves = vec![
        pick(&format!("near-surface max (< {band} voxels)"), RED_, &|r| {
            (r.near.count > 0).then_some(r.near.max)
        }),
        pick(
            &format!("near-surface RMS (< {band} voxels)"),
            BLUE_,
            &|r| (r.near.count > 0).then_some(r.near.rms),
        ),
        pick("on-surface RMS", GREEN_, &|r| {
            (r.surface.count > 0).then_some(r.surface.rms)
        }),
        pick("uniform-in-box RMS", ORANGE_, &|r| {
            (r.uniform.count > 0).then_some(r.uniform.rms)
        }),
    ];
    // Shapes with sharp features also get their near-surface RMS by feature, which shows
    // where the error is.
    if s.rows.iter().any(|r| r.features.is_some()) {
        for (k, color) in [
            (Feature::Edge, PURPLE_),
            (Feature::Corner, PINK_),
            (Feature::Face, BROWN_),
        ] {
            curves.push(pick(&format!("near {}s RMS", k.name()), color, &|r| {
                r.features
                    .as_ref()
                    .map(|f| f.get(k))
                    .filter(|e| e.count > 0)
                    .map(|e| e.rms)
            }));
        }
    }
    // The surface extracted from each grid, against the reference surface.
    if s.rows.iter().any(|r| r.surface_mesh.is_some()) {
        curves.push(pick("extracted surface Hausdorff", GREY_, &|r| {
            r.surface_mesh.map(|m| m.error.hausdorff)
        }));
        curves.push(pick("extracted surface Chamfer", TEAL_, &|r| {
            r.surface_mesh.map(|m| m.error.chamfer)
        }));
    }
    curves
}

/// A log range holding every value, widened to whole decades when the data span less.
fn log_range(values: impl Iterator<Item = f64>, pad: f64) -> (f64, f64) {
    let (lo, hi) = values.fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| {
        (a.min(v), b.max(v))
    });
    if !(lo.is_finite() && hi.is_finite()) {
        return (1e-8, 1.0);
    }
    let (lo, hi) = (lo / pad, hi * pad);
    if hi / lo < 10.0 {
        let mid = (lo * hi).sqrt();
        (mid / 10f64.sqrt(), mid * 10f64.sqrt())
    } else {
        (lo, hi)
    }
}

fn sci(v: f64) -> String {
    let e = v.log10().floor();
    let m = v / 10f64.powf(e);
    if (m - 1.0).abs() < 1e-6 {
        format!("1e{}", e as i32)
    } else {
        format!("{m:.0}e{}", e as i32)
    }
}

fn draw_err(e: impl std::fmt::Display, path: &Path) -> Error {
    Error::io(
        path,
        std::io::Error::other(format!("drawing the plot failed: {e}")),
    )
}

/// Draws one log-log chart into an RGB buffer. `x_keys`, when given, are the only x labels.
#[allow(clippy::too_many_arguments)]
fn draw(
    path: &Path,
    title: &str,
    x_desc: &str,
    y_desc: &str,
    curves: &[Curve],
    fit: Option<Curve>,
    x_keys: Option<Vec<f64>>,
    x_fmt: &dyn Fn(&f64) -> String,
    point_labels: &[(f64, f64, String)],
    x_pad: f64,
) -> Result<Vec<u8>> {
    register_font();
    let (w, h) = PLOT_SIZE;
    let mut buf = vec![0u8; (w * h * 3) as usize];
    {
        let root = BitMapBackend::with_buffer(&mut buf, (w, h)).into_drawing_area();
        root.fill(&WHITE).map_err(|e| draw_err(e, path))?;
        let root = root
            .margin(14, 0, 0, 0)
            .titled(title, (FAMILY, 26))
            .map_err(|e| draw_err(e, path))?;
        // The legend gets its own panel on the right, so it never covers a point.
        let (plot_area, legend_area) = root.split_horizontally(w - LEGEND_WIDTH);
        draw_legend(&legend_area, curves, fit.as_ref()).map_err(|e| draw_err(e, path))?;
        let all = curves
            .iter()
            .flat_map(|c| c.points.iter())
            .chain(fit.iter().flat_map(|c| c.points.iter()));
        let xr = log_range(all.clone().map(|p| p.0), x_pad);
        let yr = log_range(all.map(|p| p.1), 2.0);
        let mut b = ChartBuilder::on(&plot_area);
        b.margin(24).x_label_area_size(60).y_label_area_size(90);
        let y_axis = (yr.0..yr.1).log_scale();
        macro_rules! body {
            ($chart:expr) => {{
                let mut chart = $chart;
                chart
                    .configure_mesh()
                    .x_desc(x_desc)
                    .y_desc(y_desc)
                    .axis_desc_style((FAMILY, 20))
                    .label_style((FAMILY, 17))
                    .x_label_formatter(x_fmt)
                    .y_label_formatter(&|v| sci(*v))
                    .light_line_style(RGBColor(235, 235, 235))
                    .bold_line_style(RGBColor(205, 205, 205))
                    .draw()
                    .map_err(|e| draw_err(e, path))?;
                for cv in curves.iter().filter(|c| !c.points.is_empty()) {
                    let c = cv.color;
                    chart
                        .draw_series(
                            LineSeries::new(cv.points.iter().copied(), c.stroke_width(3))
                                .point_size(5),
                        )
                        .map_err(|e| draw_err(e, path))?;
                }
                // The fit goes on top, dashed, so it stays visible where it runs along its data.
                if let Some(f) = &fit {
                    let c = f.color;
                    chart
                        .draw_series(DashedLineSeries::new(
                            f.points.iter().copied(),
                            10,
                            6,
                            c.stroke_width(2),
                        ))
                        .map_err(|e| draw_err(e, path))?;
                }
                for (x, y, t) in point_labels {
                    chart
                        .draw_series(std::iter::once(Text::new(
                            t.clone(),
                            (*x, *y),
                            (FAMILY, 15).into_font().color(&GREY_),
                        )))
                        .map_err(|e| draw_err(e, path))?;
                }
            }};
        }
        match x_keys {
            Some(k) => body!(
                b.build_cartesian_2d((xr.0..xr.1).log_scale().with_key_points(k), y_axis)
                    .map_err(|e| draw_err(e, path))?
            ),
            None => body!(
                b.build_cartesian_2d((xr.0..xr.1).log_scale(), y_axis)
                    .map_err(|e| draw_err(e, path))?
            ),
        }
        root.present().map_err(|e| draw_err(e, path))?;
    }
    Ok(buf)
}

/// The legend panel: a line sample and the label of each curve, the fit last (dashed).
fn draw_legend<DB: DrawingBackend>(
    area: &DrawingArea<DB, plotters::coord::Shift>,
    curves: &[Curve],
    fit: Option<&Curve>,
) -> std::result::Result<(), DrawingAreaErrorKind<DB::ErrorType>> {
    let x0 = 10;
    let mut y = 60;
    let font = (FAMILY, 17).into_font();
    for c in curves.iter().filter(|c| !c.points.is_empty()) {
        area.draw(&PathElement::new(
            vec![(x0, y), (x0 + 30, y)],
            c.color.stroke_width(3),
        ))?;
        area.draw(&Circle::new((x0 + 15, y), 5, c.color.stroke_width(2)))?;
        area.draw(&Text::new(c.label.clone(), (x0 + 40, y - 9), font.clone()))?;
        y += 28;
    }
    if let Some(f) = fit {
        let mut x = x0;
        while x < x0 + 30 {
            area.draw(&PathElement::new(
                vec![(x, y), ((x + 10).min(x0 + 30), y)],
                f.color.stroke_width(2),
            ))?;
            x += 16;
        }
        area.draw(&Text::new(f.label.clone(), (x0 + 40, y - 9), font.clone()))?;
        y += 28;
    }
    let note = (FAMILY, 15).into_font().color(&GREY_);
    for line in [
        "error = |grid(p) - reference(p)| at seeded",
        "sample points p; h = voxel size",
    ] {
        y += 20;
        area.draw(&Text::new(line, (x0, y), note.clone()))?;
    }
    Ok(())
}

/// Encodes an 8-bit RGB buffer of `PLOT_SIZE` as PNG bytes.
fn encode_png(path: &Path, rgb: &[u8]) -> Result<Vec<u8>> {
    let (w, h) = PLOT_SIZE;
    let mut out = Vec::new();
    let mut enc = png::Encoder::new(&mut out, w, h);
    enc.set_color(png::ColorType::Rgb);
    enc.set_depth(png::BitDepth::Eight);
    let err = |e: png::EncodingError| Error::io(path, std::io::Error::other(e.to_string()));
    let mut wr = enc.write_header().map_err(err)?;
    wr.write_image_data(rgb).map_err(err)?;
    wr.finish().map_err(err)?;
    Ok(out)
}

fn save_png(path: &Path, rgb: &[u8]) -> Result<()> {
    let bytes = encode_png(path, rgb)?;
    write_atomic(path, |w| {
        w.write_all(&bytes).map_err(|e| Error::io(path, e))
    })
}

/// Error against resolution, log-log, with the fitted near-surface RMS line and its order in
/// the legend. Written atomically to `path`.
pub fn error_vs_resolution(s: &Sweep, path: &Path) -> Result<()> {
    let curves = error_curves(s, |r| r.res as f64);
    // The fit is in h; drawn against resolution through each row's own (res, h).
    let fit = s.orders.near_rms.map(|f| Curve {
        label: format!("fit: near RMS ∝ h^{:.2} (R² {:.3})", f.order, f.r_squared),
        color: BLACK,
        points: positive(
            s.rows
                .iter()
                .map(|r| (r.res as f64, f.predict(r.voxel_size as f64))),
        ),
    });
    let keys: Vec<f64> = s.rows.iter().map(|r| r.res as f64).collect();
    let rgb = draw(
        path,
        &format!(
            "{}: grid error vs resolution (convergence order {})",
            s.reference,
            s.orders
                .near_rms
                .map_or("n/a".into(), |f| format!("{:.2}", f.order))
        ),
        "resolution (samples along the longest axis)",
        "absolute error (world units)",
        &curves,
        fit,
        Some(keys),
        &|v| format!("{:.0}", v),
        &[],
        1.15,
    )?;
    save_png(path, &rgb)
}

/// Near-surface error against bake time, log-log, each point labelled with its resolution.
/// Written atomically to `path`.
pub fn error_vs_bake_time(s: &Sweep, path: &Path) -> Result<()> {
    let curves: Vec<Curve> = error_curves(s, |r| r.bake_seconds.max(1e-6))
        .into_iter()
        .take(2)
        .collect();
    let labels: Vec<(f64, f64, String)> = s
        .rows
        .iter()
        .filter(|r| r.near.count > 0 && r.near.max > 0.0)
        .map(|r| {
            (
                r.bake_seconds.max(1e-6),
                r.near.max * 1.25,
                format!("res {}", r.res),
            )
        })
        .collect();
    let rgb = draw(
        path,
        &format!("{}: grid error vs bake time", s.reference),
        "bake time (seconds, wall clock)",
        "absolute error (world units)",
        &curves,
        None,
        None,
        &|v| sci(*v),
        &labels,
        1.6,
    )?;
    save_png(path, &rgb)
}
