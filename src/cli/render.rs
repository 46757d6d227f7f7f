//! `sdfbake render INPUT -o IMAGE`: renders a field (scene, grid or mesh) to PNG or EXR with a
//! chosen marching method, and reports ray counts, steps and speed.

use std::path::PathBuf;

use anyhow::{Context, Result};
use glam::Vec3;
use serde_json::json;

use super::Outcome;
use super::common::{render_scenes, with_threads};
use super::input::{InputOptions, load_input};
use super::progress::Progress;
use sdfbake::march::{MarchConfig, Method};
use sdfbake::render::{self, Aov, Camera, Field, ImageFormat, RenderConfig, ShadeConfig, Shadows};
use sdfbake::sdf::scenes::SceneView;

/// Largest image side accepted.
const MAX_SIDE: u32 = 16384;
/// Largest pixel count accepted (a frame keeps about 40 bytes per pixel).
const MAX_PIXELS: u64 = 1 << 26;

/// Marching method names on the command line.
#[derive(Clone, Copy, Debug, clap::ValueEnum)]
pub enum MethodArg {
    /// Sphere tracing (Hart 1996).
    Sphere,
    /// Enhanced sphere tracing (Keinert et al. 2014).
    Enhanced,
    /// DDA through grid cells with the exact cubic root (analytic inputs are baked at --res).
    Dda,
}

impl From<MethodArg> for Method {
    fn from(m: MethodArg) -> Method {
        match m {
            MethodArg::Sphere => Method::Sphere,
            MethodArg::Enhanced => Method::Enhanced,
            MethodArg::Dda => Method::Dda,
        }
    }
}

/// Views on the command line.
#[derive(Clone, Copy, Debug, clap::ValueEnum)]
pub enum AovArg {
    /// Lit colour.
    Shaded,
    /// Normals as colour.
    Normal,
    /// Hit distance.
    Depth,
    /// Step-count heat map.
    Steps,
}

impl From<AovArg> for Aov {
    fn from(a: AovArg) -> Aov {
        match a {
            AovArg::Shaded => Aov::Shaded,
            AovArg::Normal => Aov::Normal,
            AovArg::Depth => Aov::Depth,
            AovArg::Steps => Aov::Steps,
        }
    }
}

/// Shadow models on the command line.
#[derive(Clone, Copy, Debug, clap::ValueEnum)]
pub enum ShadowArg {
    /// No shadows.
    None,
    /// Shadow rays.
    Hard,
    /// Penumbrae.
    Soft,
}

/// March settings shared by `render` and `ray`.
#[derive(clap::Args, Debug)]
pub struct MarchArgs {
    /// Marching method.
    #[arg(long, value_enum, default_value = "sphere")]
    pub method: MethodArg,
    /// Hit threshold (default: 1e-4 of the field's bounds diagonal; 1e-3 when unbounded).
    #[arg(long)]
    pub eps: Option<f32>,
    /// Farthest ray parameter (default: past the far corner of the bounds; 50 when unbounded).
    #[arg(long)]
    pub far: Option<f32>,
    /// Step limit per ray; rays that reach it are counted as capped.
    #[arg(long, default_value_t = 256)]
    pub max_steps: u32,
    /// Over-relaxation factor of the enhanced method, in [1, 2).
    #[arg(long, default_value_t = 1.6)]
    pub relaxation: f32,
    /// Do not clip rays to the field's bounds (march from t = 0 as the seed does).
    #[arg(long)]
    pub no_clip: bool,
    /// Samples along the longest axis when a mesh, or an analytic scene for --method dda, is
    /// baked on the fly.
    #[arg(long, default_value_t = 128)]
    pub res: u32,
}

impl MarchArgs {
    /// The field for `input`, baked when the method needs samples, with the view of the input
    /// (a baked scene keeps its scene's view) and the bake resolution if it was baked.
    pub fn field(&self, input: &str) -> Result<(Field, Option<SceneView>, Option<u32>)> {
        let field = load_input(input, &InputOptions { res: self.res })?;
        let view = field.default_view();
        let method = Method::from(self.method);
        if method == Method::Dda && matches!(field, Field::Analytic { .. }) {
            if let Some(spec) = field
                .bake_spec(self.res)
                .with_context(|| format!("{input}: baking for --method dda"))?
            {
                super::common::check_grid_memory(
                    &spec,
                    0,
                    &format!("baking {input} for --method dda at --res {}", self.res),
                    "use a smaller --res",
                )?;
            }
            let f = field
                .baked(self.res)
                .with_context(|| format!("{input}: baking for --method dda"))?;
            return Ok((f, view, Some(self.res)));
        }
        Ok((field, view, None))
    }

    /// March settings: the field's defaults for a view from `eye`, overridden by the flags.
    pub fn config(&self, field: &Field, eye: Vec3) -> Result<MarchConfig> {
        let mut cfg = field.march_config(eye);
        if let Some(e) = self.eps {
            cfg.eps = e;
        }
        if let Some(f) = self.far {
            cfg.far = f;
        }
        cfg.max_steps = self.max_steps;
        cfg.relaxation = self.relaxation;
        cfg.clip_to_bounds = !self.no_clip;
        cfg.validate()?;
        Ok(cfg)
    }
}

/// The examples of `sdfbake render --help`.
const EXAMPLES: &str = "Examples:
  sdfbake render scene:seed -o seed.png
  sdfbake render bunny.sdfb -o bunny.png --size 1024x768 --method enhanced --threads 2
  sdfbake render data/torus.obj -o torus.exr --res 256 --eye 0,2,-4 --json
  sdfbake render scene:grazing -o steps.png --aov steps --method dda";

/// The INPUT help of `render` and `ray`, with the scene list the input resolver accepts.
pub fn input_help() -> String {
    format!(
        "{}, a grid file or a mesh (baked at --res)",
        render_scenes()
    )
}

#[derive(clap::Args, Debug)]
#[command(after_help = EXAMPLES)]
pub struct Args {
    #[arg(help = input_help())]
    input: String,
    /// Output image: .png (one view, --aov) or .exr (float depth, normal, steps, colour).
    #[arg(short = 'o', long = "output", alias = "out")]
    output: PathBuf,
    #[command(flatten)]
    march: MarchArgs,
    /// Image size in pixels, WxH.
    #[arg(long, default_value = "512x512", value_parser = parse_size)]
    size: (u32, u32),
    /// Camera position X,Y,Z (default: the scene's view, or one framing the bounds).
    #[arg(long, value_parser = parse_vec3, allow_hyphen_values = true)]
    eye: Option<Vec3>,
    /// Point looked at X,Y,Z.
    #[arg(long, value_parser = parse_vec3, allow_hyphen_values = true)]
    target: Option<Vec3>,
    /// Up direction X,Y,Z.
    #[arg(long, value_parser = parse_vec3, allow_hyphen_values = true)]
    up: Option<Vec3>,
    /// Vertical field of view in degrees (pinhole).
    #[arg(long)]
    fov: Option<f32>,
    /// Orthographic projection instead of a pinhole.
    #[arg(long)]
    ortho: bool,
    /// World height of the orthographic view (default: frames the bounds).
    #[arg(long)]
    ortho_height: Option<f32>,
    /// Which view a PNG shows.
    #[arg(long, value_enum, default_value = "shaded")]
    aov: AovArg,
    /// Scale the hit threshold with distance: eps(t) = max(eps, t * pixel size) (pinhole), or
    /// eps = max(eps, pixel size) (orthographic).
    #[arg(long)]
    pixel_eps: bool,
    /// Shadow model.
    #[arg(long, value_enum, default_value = "soft")]
    shadows: ShadowArg,
    /// Turn ambient occlusion off.
    #[arg(long)]
    no_ao: bool,
    /// Worker threads (default: all cores).
    #[arg(long)]
    threads: Option<usize>,
    /// Print one JSON object with the counts and timing (and no progress).
    #[arg(long)]
    json: bool,
}

/// Parses `WxH`.
pub fn parse_size(s: &str) -> Result<(u32, u32), String> {
    let (w, h) = s
        .split_once(['x', 'X'])
        .ok_or_else(|| format!("size '{s}' must be WxH, e.g. 512x512"))?;
    let parse = |v: &str| {
        v.trim()
            .parse::<u32>()
            .map_err(|_| format!("size '{s}': '{v}' is not a whole number"))
    };
    let (w, h) = (parse(w)?, parse(h)?);
    if w == 0 || h == 0 || w > MAX_SIDE || h > MAX_SIDE || u64::from(w) * u64::from(h) > MAX_PIXELS
    {
        return Err(format!(
            "size {w}x{h}: each side must be 1 to {MAX_SIDE} and the image at most {MAX_PIXELS} pixels"
        ));
    }
    Ok((w, h))
}

/// Parses `X,Y,Z` (finite numbers).
pub fn parse_vec3(s: &str) -> Result<Vec3, String> {
    let parts: Vec<&str> = s.split(',').collect();
    if parts.len() != 3 {
        return Err(format!("'{s}' must be three numbers X,Y,Z"));
    }
    let mut v = [0.0f32; 3];
    for (o, p) in v.iter_mut().zip(&parts) {
        *o = p
            .trim()
            .parse::<f32>()
            .ok()
            .filter(|x| x.is_finite())
            .ok_or_else(|| format!("'{s}': '{p}' is not a finite number"))?;
    }
    Ok(Vec3::from(v))
}

/// The camera as JSON: what was asked for (`eye`, `target`, `up`, `fov_degrees`) and the frame
/// the renderer built from it (`forward`, `right`, `up_frame`), so a viewer or script can put a
/// camera in the same place.
fn camera_json(
    camera: &Camera,
    eye: Vec3,
    target: Vec3,
    up: Vec3,
    fov: f32,
    ortho: bool,
) -> serde_json::Value {
    let v = |v: Vec3| json!([v.x, v.y, v.z]);
    let (projection, height) = match camera.projection {
        sdfbake::render::Projection::Orthographic { height } => ("orthographic", Some(height)),
        sdfbake::render::Projection::Pinhole { .. } => ("pinhole", None),
    };
    debug_assert_eq!(ortho, projection == "orthographic");
    json!({
        "projection": projection,
        "eye": v(eye),
        "target": v(target),
        "up": v(up),
        "fov_degrees": (!ortho).then_some(fov),
        "ortho_height": height,
        "forward": v(camera.forward),
        "right": v(camera.right),
        "up_frame": v(camera.up),
    })
}

pub fn run(args: Args) -> Result<Outcome> {
    // Check the output before the work: a wrong extension, a missing folder, a folder in
    // place of the file or a folder that cannot be written fails at once, not after the render.
    let format = ImageFormat::from_path(&args.output)?;
    sdfbake::grid::io::check_writable(&args.output)?;
    let progress = Progress::new(!args.json, "loading (a mesh is baked at --res)");
    with_threads(args.threads, || run_in_pool(&args, format, &progress))?
}

fn run_in_pool(args: &Args, format: ImageFormat, progress: &Progress) -> Result<Outcome> {
    let (field, view, baked) = args.march.field(&args.input)?;
    let (w, h) = args.size;
    let base = view.unwrap_or(SceneView {
        eye: Vec3::new(0.0, 0.0, -5.0),
        target: Vec3::ZERO,
        up: Vec3::Y,
        fov_degrees: 40.0,
    });
    let eye = args.eye.unwrap_or(base.eye);
    let target = args.target.unwrap_or(base.target);
    let up = args.up.unwrap_or(base.up);
    let fov = args.fov.unwrap_or(base.fov_degrees);
    let camera = if args.ortho {
        let height = match (args.ortho_height, field.bounds()) {
            (Some(hh), _) => hh,
            (None, Some(b)) => b.diagonal() * 1.05,
            (None, None) => 2.0 * (target - eye).length() * (0.5 * fov.to_radians()).tan(),
        };
        Camera::orthographic(eye, target, up, height)?
    } else {
        Camera::pinhole(eye, target, up, fov)?
    };
    let mut march = args.march.config(&field, eye)?;
    if args.pixel_eps {
        match camera.pixel_slope(h) {
            Some(s) => march.pixel_eps = Some(s),
            None => march.eps = march.eps.max(camera.ortho_pixel_size(h).unwrap_or(0.0)),
        }
    }
    let aov = Aov::from(args.aov);
    let wants_shading = aov == Aov::Shaded || format == ImageFormat::Exr;
    let shading = wants_shading.then(|| {
        let mut s = ShadeConfig::headlight(
            camera.right,
            camera.up,
            camera.forward,
            field.scale(),
            field.normal_h(),
        );
        s.shadows = match args.shadows {
            ShadowArg::None => Shadows::None,
            ShadowArg::Hard => Shadows::Hard,
            ShadowArg::Soft => Shadows::Soft { k: 12.0 },
        };
        s.ambient_occlusion = !args.no_ao;
        s
    });
    let normals = (aov == Aov::Normal || format == ImageFormat::Exr).then(|| field.normal_h());
    let method = Method::from(args.march.method);
    let marcher = field.marcher(method)?;
    let cfg = RenderConfig {
        width: w,
        height: h,
        march,
        shading,
        normals,
    };
    progress.phase(&format!("rendering {w}x{h}"));
    let t0 = std::time::Instant::now();
    let frame = render::render_observed(&marcher, &camera, &cfg, Some(&progress.callback()));
    let seconds = t0.elapsed().as_secs_f64();
    progress.phase("writing the image");
    render::write_frame(&args.output, &frame, aov)?;
    let s = frame.stats;
    let rps = if seconds > 0.0 {
        s.rays as f64 / seconds
    } else {
        0.0
    };
    if args.json {
        super::print_json(&json!({
            "input": args.input,
            "output": args.output.display().to_string(),
            "method": method.name(),
            "aov": aov.name(),
            "width": w,
            "height": h,
            "baked_res": baked,
            "eps": march.eps,
            "far": march.far,
            "max_steps_limit": march.max_steps,
            "rays": s.rays,
            "hits": s.hits,
            "capped": s.capped,
            "mean_steps": s.mean_steps(),
            "max_steps": s.max_steps,
            "seconds": seconds,
            "rays_per_second": rps,
            "camera": camera_json(&camera, eye, target, up, fov, args.ortho),
        }));
    } else {
        if let Some(r) = baked {
            println!(
                "baked {} at {r} samples along its longest axis for dda",
                args.input
            );
        }
        println!(
            "wrote {} ({w}x{h}, {}, {})",
            args.output.display(),
            method.name(),
            aov.name()
        );
        println!(
            "  {} rays: {} hits, {} capped at {} steps; mean {:.1} steps, max {}",
            s.rays,
            s.hits,
            s.capped,
            march.max_steps,
            s.mean_steps(),
            s.max_steps
        );
        println!("  {seconds:.3} s, {:.2} M rays/s", rps / 1e6);
    }
    Ok(Outcome::Ok)
}
