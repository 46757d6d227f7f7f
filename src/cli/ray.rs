//! `sdfbake ray INPUT --origin X,Y,Z --dir X,Y,Z`: one ray's march, step by step, and its hit
//! (t, steps, normal): the one-pixel debug view.

use anyhow::Result;
use glam::Vec3;
use serde_json::{Value, json};

use super::Outcome;
use super::common::{check_report_output, emit_report};
use super::render::{MarchArgs, input_help, parse_vec3};
use sdfbake::march::{Method, Ray, Step, StepKind, TraceKind, normal_tetrahedron};

/// The examples of `sdfbake ray --help`.
const EXAMPLES: &str = "Examples:
  sdfbake ray scene:seed --origin 0,0,-5 --dir 0,0,1
  sdfbake ray bunny.sdfb --origin 0,0.1,-1 --dir 0,0,1 --method dda -o trace.json";

#[derive(clap::Args, Debug)]
#[command(after_help = EXAMPLES)]
pub struct Args {
    #[arg(help = input_help())]
    input: String,
    /// Ray origin X,Y,Z.
    #[arg(long, value_parser = parse_vec3, allow_hyphen_values = true)]
    origin: Vec3,
    /// Ray direction X,Y,Z (normalised here).
    #[arg(long, value_parser = parse_vec3, allow_hyphen_values = true)]
    dir: Vec3,
    #[command(flatten)]
    march: MarchArgs,
    /// Also write the JSON object (the steps and the outcome) to this file.
    #[arg(short = 'o', long = "output", alias = "out", value_name = "TRACE.json")]
    output: Option<std::path::PathBuf>,
    /// Print one JSON object (the steps and the outcome).
    #[arg(long)]
    json: bool,
}

fn step_json(s: &Step) -> Value {
    let mut v = json!({ "index": s.index, "t": s.t, "value": s.value });
    let (kind, extra) = match s.kind {
        StepKind::Advance { length } => ("advance", json!({ "length": length })),
        StepKind::Rollback { length } => ("rollback", json!({ "length": length })),
        StepKind::Cell { cell } => ("cell", json!({ "cell": cell.to_array() })),
        StepKind::Jump { cell, length } => {
            ("jump", json!({ "cell": cell.to_array(), "length": length }))
        }
        StepKind::Solve { cell, root } => {
            ("solve", json!({ "cell": cell.to_array(), "root": root }))
        }
        StepKind::Hit => ("hit", json!({})),
    };
    v["kind"] = json!(kind);
    if let (Value::Object(m), Value::Object(e)) = (&mut v, extra) {
        m.extend(e);
    }
    v
}

fn step_text(s: &Step) -> String {
    let what = match s.kind {
        StepKind::Advance { length } => format!("advance {length:.6}"),
        StepKind::Rollback { length } => format!("rollback {length:.6}"),
        StepKind::Cell { cell } => format!("cell {} {} {}: no crossing", cell.x, cell.y, cell.z),
        StepKind::Jump { cell, length } => {
            format!("cell {} {} {}: jump {length:.6}", cell.x, cell.y, cell.z)
        }
        StepKind::Solve { cell, root } => match root {
            Some(r) => format!(
                "cell {} {} {}: cubic root at t={r:.6}",
                cell.x, cell.y, cell.z
            ),
            None => format!("cell {} {} {}: cubic has no root", cell.x, cell.y, cell.z),
        },
        StepKind::Hit => "below eps: hit".into(),
    };
    format!(
        "step {:4}  t={:.6}  value={:.6}  {what}",
        s.index, s.t, s.value
    )
}

pub fn run(args: Args) -> Result<Outcome> {
    let ray = Ray::new(args.origin, args.dir)
        .ok_or_else(|| anyhow::anyhow!("--dir {} must be a non-zero direction", args.dir))?;
    check_report_output(args.output.as_deref())?;
    let (field, _, baked) = args.march.field(&args.input)?;
    let cfg = args.march.config(&field, ray.origin)?;
    let method = Method::from(args.march.method);
    let marcher = field.marcher(method)?;
    let mut steps = Vec::new();
    let trace = marcher.trace_observed(&ray, &cfg, &mut |s| steps.push(*s));
    let normal = (trace.kind == TraceKind::Hit)
        .then(|| normal_tetrahedron(marcher.field(), ray.at(trace.t), field.normal_h()));
    let outcome = match trace.kind {
        TraceKind::Hit => "hit",
        TraceKind::Miss => "miss",
        TraceKind::Capped => "capped",
    };
    let report = json!({
            "input": args.input,
            "method": method.name(),
            "baked_res": baked,
            "origin": ray.origin.to_array(),
            "dir": ray.dir.to_array(),
            "eps": cfg.eps,
            "far": cfg.far,
            "max_steps_limit": cfg.max_steps,
            "outcome": outcome,
            "t": trace.t,
            "steps": trace.steps,
            "point": trace.hit_t().map(|t| ray.at(t).to_array()),
            "normal": normal.map(|n| n.to_array()),
            "trace": steps.iter().map(step_json).collect::<Vec<_>>(),
    });
    if emit_report(&report, args.json, args.output.as_deref())? {
        println!(
            "{} ray from {} along {} ({}, eps {}, far {}, max {} steps)",
            args.input,
            ray.origin,
            ray.dir,
            method.name(),
            cfg.eps,
            cfg.far,
            cfg.max_steps
        );
        for s in &steps {
            println!("{}", step_text(s));
        }
        match normal {
            Some(n) => println!(
                "hit at t={:.6} in {} steps, point {}, normal {}",
                trace.t,
                trace.steps,
                ray.at(trace.t),
                n
            ),
            None => println!("{outcome} after {} steps (t={:.6})", trace.steps, trace.t),
        }
    }
    Ok(Outcome::Ok)
}
