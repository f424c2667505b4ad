//! `bumper`: a proprioceptive virtual bumper for robots (command-line tool).
//!
//! Exit codes: 0 success, 1 a failed run (bad input file, unknown name), 2 bad usage.

#![forbid(unsafe_code)]

use anyhow::{Context, Result, bail};
use bumper_io::{BUNDLED, RobotState, load_robot, model_report, model_summary, parse_state};
use clap::{Parser, Subcommand};
use std::io::Write;
use std::process::ExitCode;

const DEFAULT_ROBOT: &str = "builtin:anymal-kinova";

#[derive(Parser)]
#[command(
    name = "bumper",
    version,
    about = "Proprioceptive collision detection, isolation and identification for robots"
)]
#[command(
    after_help = "Examples:\n  bumper demo\n  bumper model --urdf robots/panda/panda.urdf\n  bumper model --frames LF_FOOT,j2s6s200_end_effector"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Inspect a robot model: summary, or M, h, g, C and frame Jacobians at a state (JSON on stdout).
    #[command(after_help = "Examples:\n  \
        bumper model --urdf robots/anymal_kinova/anymal-kinova.urdf --floating-base\n  \
        bumper model --urdf builtin:panda --frames panda_hand_tcp\n  \
        bumper model --floating-base --urdf my_robot.urdf --state state.json --frames base,LF_FOOT\n\n\
        STATE.json: {\"base\":{\"position\":[x,y,z],\"quaternion_xyzw\":[x,y,z,w],\"linear_velocity\":[..],\n\
        \"angular_velocity\":[..]},\"joints\":{\"NAME\":{\"q\":..,\"v\":..}}} (base velocities in the base frame;\n\
        missing joints are 0; no state means the neutral configuration at rest).")]
    Model(ModelArgs),
    /// Inspect logs (docs/log-format.md).
    #[command(subcommand)]
    Log(LogCommand),
    /// Run the embedded demo (for now: the bundled robot's model summary; the collision demo comes
    /// with the pipeline).
    #[command(after_help = "Example:\n  bumper demo")]
    Demo,
}

#[derive(Subcommand)]
enum LogCommand {
    /// Duration, rate, columns found/missing, modes, dropouts and ground-truth collisions of logs.
    #[command(after_help = "Examples:\n  \
        bumper log info run.csv.gz\n  \
        bumper log info --urdf robots/panda/panda.urdf arm.csv --json")]
    Info(LogInfoArgs),
}

#[derive(clap::Args)]
struct LogInfoArgs {
    /// Log files (.csv or .csv.gz).
    #[arg(required = true, value_name = "LOG")]
    logs: Vec<String>,
    /// URDF file, or builtin:NAME (default builtin:anymal-kinova).
    #[arg(long, value_name = "PATH", default_value = DEFAULT_ROBOT)]
    urdf: String,
    /// Attach the URDF root with a free-flyer joint (bundled robots use their own default).
    #[arg(long)]
    floating_base: bool,
    /// Refuse dropouts and time gaps instead of counting them.
    #[arg(long)]
    strict: bool,
    /// Print JSON instead of text.
    #[arg(long)]
    json: bool,
}

#[derive(clap::Args)]
struct ModelArgs {
    /// URDF file, or builtin:NAME for a bundled robot (builtin:anymal-kinova, builtin:panda).
    #[arg(long, value_name = "PATH", default_value = DEFAULT_ROBOT)]
    urdf: String,
    /// Attach the URDF root link to the world with a 6-DoF free-flyer joint (legged robots).
    /// Bundled robots use their own default (anymal-kinova is floating).
    #[arg(long)]
    floating_base: bool,
    /// Robot state (JSON, see below); without it the neutral configuration at rest.
    #[arg(long, value_name = "STATE.json")]
    state: Option<String>,
    /// Comma-separated frame names (links or joints) whose placement and Jacobian to print.
    #[arg(long, value_name = "F1,F2,...", value_delimiter = ',')]
    frames: Vec<String>,
}

fn main() -> ExitCode {
    let cli = match Cli::try_parse() {
        Ok(c) => c,
        Err(e) => {
            let _ = e.print();
            return if e.use_stderr() { ExitCode::from(2) } else { ExitCode::SUCCESS };
        }
    };
    match run(cli) {
        Ok(code) => code,
        Err(e) => {
            eprintln!("error: {e:#}");
            ExitCode::from(1)
        }
    }
}

fn run(cli: Cli) -> Result<ExitCode> {
    match cli.command {
        Command::Model(args) => cmd_model(&args),
        Command::Log(LogCommand::Info(args)) => cmd_log_info(&args),
        Command::Demo => cmd_demo(),
    }
}

fn print_json<T: serde::Serialize>(value: &T) -> Result<()> {
    let mut out = std::io::stdout().lock();
    serde_json::to_writer_pretty(&mut out, value).context("writing JSON to stdout")?;
    writeln!(out)?;
    Ok(())
}

fn cmd_model(args: &ModelArgs) -> Result<ExitCode> {
    let (model, _) = load_robot(&args.urdf, args.floating_base)?;
    for w in &model.warnings {
        eprintln!("warning: {w}");
    }
    if args.state.is_none() && args.frames.is_empty() {
        print_json(&model_summary(&model))?;
        return Ok(ExitCode::SUCCESS);
    }
    let state = match &args.state {
        None => RobotState::neutral(&model),
        Some(path) => {
            let text = std::fs::read_to_string(path).with_context(|| format!("{path}: cannot read state file"))?;
            parse_state(&text, path, &model)?
        }
    };
    for w in &state.warnings {
        eprintln!("warning: {w}");
    }
    for f in &args.frames {
        if model.frame_id(f).is_none() {
            let names: Vec<&str> = model.frames.iter().map(|f| f.name.as_str()).collect();
            bail!("--frames: unknown frame '{f}' in {} (frames: {})", args.urdf, names.join(", "));
        }
    }
    print_json(&model_report(&model, &state, &args.frames)?)?;
    Ok(ExitCode::SUCCESS)
}

fn cmd_log_info(args: &LogInfoArgs) -> Result<ExitCode> {
    let (model, _) = load_robot(&args.urdf, args.floating_base)?;
    let mut failures = 0;
    let mut reports = Vec::new();
    for path in &args.logs {
        match bumper_io::info::log_info(path, &model, bumper_io::ReadOptions { strict: args.strict }) {
            Ok(info) => {
                if args.json {
                    reports.push(serde_json::to_value(&info)?);
                } else {
                    print!("{}", info.to_text());
                }
            }
            Err(e) => {
                eprintln!("error: {e}");
                failures += 1;
            }
        }
    }
    if args.json {
        print_json(&reports)?;
    }
    if failures > 0 {
        eprintln!("{failures} of {} files failed", args.logs.len());
        return Ok(ExitCode::from(1));
    }
    Ok(ExitCode::SUCCESS)
}

fn cmd_demo() -> Result<ExitCode> {
    let b = &BUNDLED[0];
    let (model, _) = load_robot(&format!("builtin:{}", b.name), false)?;
    println!(
        "bumper demo: the collision pipeline is not implemented yet; this shows the robot and the embedded dataset."
    );
    println!("robot: {} ({})", b.name, b.description);
    println!(
        "  nq = {}, nv = {}, mass = {:.3} kg, root link '{}'",
        model.nq, model.nv, model.total_mass, model.root_link
    );
    println!("embedded demo logs (MuJoCo world, exact ground truth):");
    for log in &bumper_io::demo::DEMO_LOGS {
        let info = bumper_io::info::summarize(log.reader(&model)?, &model)?;
        print!("{}", info.to_text());
    }
    Ok(ExitCode::SUCCESS)
}
