//! `bumper`: a proprioceptive virtual bumper for robots (command-line tool).
//!
//! Exit codes: 0 success, 1 a failed run (bad input file, unknown name), 2 bad usage.

#![forbid(unsafe_code)]

mod run;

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
    /// Run the collision pipeline over logs: DIR/events.json and per-tick DIR/timeseries.csv.
    #[command(after_help = "Examples:\n  \
        bumper run --out out/ run1.csv.gz\n  \
        bumper run --urdf my_robot.urdf --floating-base --config bumper.toml --out out/ a.csv b.csv.gz\n\n\
        events.json: [{\"file\",\"start\",\"end\",\"body\",\"peak_force\",\"direction\"}] (s, N, world frame);\n\
        timeseries.csv (one log) or FILE.timeseries.csv (several): per tick and hypothesis the wrench\n\
        force, filtered force, threshold, detector phase, epsilon and identified |F_c|.")]
    Run(RunArgs),
    /// The pipeline's TOML configuration.
    #[command(subcommand)]
    Config(ConfigCommand),
    /// Run the collision pipeline on the embedded demo logs and compare with their ground truth.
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
struct RunArgs {
    /// Log files (.csv or .csv.gz, docs/log-format.md).
    #[arg(required = true, value_name = "LOG")]
    logs: Vec<String>,
    /// Output directory (created).
    #[arg(long, value_name = "DIR")]
    out: String,
    /// URDF file, or builtin:NAME (default builtin:anymal-kinova).
    #[arg(long, value_name = "PATH", default_value = DEFAULT_ROBOT)]
    urdf: String,
    /// Attach the URDF root with a free-flyer joint (bundled robots use their own default).
    #[arg(long)]
    floating_base: bool,
    /// Pipeline configuration (TOML: `bumper config default`, `bumper config init`); default: the
    /// thesis's parameters when the robot is the bundled anymal-kinova.
    #[arg(long, value_name = "C.toml")]
    config: Option<String>,
    /// Refuse dropouts and time gaps instead of skipping and counting them.
    #[arg(long)]
    strict: bool,
    /// No per-file summary lines.
    #[arg(long)]
    quiet: bool,
}

#[derive(Subcommand)]
enum ConfigCommand {
    /// Print the commented default configuration (the thesis's parameters, bundled anymal-kinova).
    #[command(after_help = "Example:\n  bumper config default > bumper.toml")]
    Default,
    /// Propose a configuration for any URDF robot (feet, arm, base and DoF roles from its structure).
    #[command(after_help = "Examples:\n  \
        bumper config init --urdf my_quadruped.urdf --floating-base --ts 0.002 > bumper.toml\n  \
        bumper config init --urdf builtin:panda > panda.toml")]
    Init {
        /// URDF file, or builtin:NAME.
        #[arg(long, value_name = "PATH")]
        urdf: String,
        /// Attach the URDF root with a free-flyer joint (legged robots).
        #[arg(long)]
        floating_base: bool,
        /// Sampling time of the robot's logs (s).
        #[arg(long, default_value_t = 0.0025)]
        ts: f64,
    },
    /// Check a configuration file against a robot: parse it and build every pipeline stage.
    #[command(after_help = "Example:\n  bumper config check bumper.toml --urdf builtin:anymal-kinova")]
    Check {
        /// The TOML file.
        file: String,
        /// URDF file, or builtin:NAME (default builtin:anymal-kinova).
        #[arg(long, value_name = "PATH", default_value = DEFAULT_ROBOT)]
        urdf: String,
        /// Attach the URDF root with a free-flyer joint (bundled robots use their own default).
        #[arg(long)]
        floating_base: bool,
    },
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
        Command::Run(args) => cmd_run(&args),
        Command::Config(ConfigCommand::Default) => {
            print!("{}", bumper_io::config::ConfigFile::anymal_kinova().to_commented_toml());
            Ok(ExitCode::SUCCESS)
        }
        Command::Config(ConfigCommand::Init { urdf, floating_base, ts }) => {
            let (model, _) = load_robot(&urdf, floating_base)?;
            let p = bumper_io::propose::propose(&model, ts);
            let text = p.to_toml();
            // The proposal must at least build; say so if it does not.
            if let Err(e) = p.file.to_pipeline(&model, "(proposal)") {
                eprintln!("warning: the proposal does not build a pipeline yet ({e}); edit it before use");
            }
            print!("{text}");
            Ok(ExitCode::SUCCESS)
        }
        Command::Config(ConfigCommand::Check { file, urdf, floating_base }) => {
            let (model, _) = load_robot(&urdf, floating_base)?;
            let text = std::fs::read_to_string(&file).with_context(|| format!("{file}: cannot read configuration"))?;
            let cfg = bumper_io::config::ConfigFile::from_toml(&text, &file)?;
            cfg.to_pipeline(&model, &file)?;
            println!("{file}: valid for {} (nv = {})", model.name, model.nv);
            Ok(ExitCode::SUCCESS)
        }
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

fn load_config(path: Option<&str>, model: &bumper_dynamics::Model) -> Result<bumper_pipeline::PipelineConfig> {
    let file = match path {
        None => match bumper_io::config::ConfigFile::default_for(model) {
            Some(c) => return Ok(c.to_pipeline(model, "(default configuration)")?),
            None => bail!(
                "no configuration for robot '{}': the built-in default applies to the bundled anymal-kinova only; \
                 propose one with `bumper config init --urdf URDF > bumper.toml`, review it, and pass --config bumper.toml",
                model.name
            ),
        },
        Some(p) => p,
    };
    let text = std::fs::read_to_string(file).with_context(|| format!("{file}: cannot read configuration"))?;
    Ok(bumper_io::config::ConfigFile::from_toml(&text, file)?.to_pipeline(model, file)?)
}

fn cmd_run(args: &RunArgs) -> Result<ExitCode> {
    let (model, _) = load_robot(&args.urdf, args.floating_base)?;
    for w in &model.warnings {
        eprintln!("warning: {w}");
    }
    let cfg = load_config(args.config.as_deref(), &model)?;
    let out = std::path::Path::new(&args.out);
    std::fs::create_dir_all(out).with_context(|| format!("{}: cannot create the output directory", args.out))?;
    let single = args.logs.len() == 1;
    let opts = bumper_io::ReadOptions { strict: args.strict };
    // One log per worker, both cores in use.
    let process = |path: &String| -> Result<(String, run::LogResult)> {
        let reader = bumper_io::LogReader::open(path, &model, opts)?;
        let stem = std::path::Path::new(path)
            .file_name()
            .map_or("log".into(), |s| s.to_string_lossy().replace(".csv.gz", "").replace(".csv", ""));
        let ts_path = if single { out.join("timeseries.csv") } else { out.join(format!("{stem}.timeseries.csv")) };
        let f = std::fs::File::create(&ts_path).with_context(|| format!("{}: cannot write", ts_path.display()))?;
        let mut w = std::io::BufWriter::new(f);
        let r = run::run_log(reader, &model, &cfg, Some(&mut w))?;
        w.flush()?;
        Ok((path.clone(), r))
    };
    let workers = std::thread::available_parallelism().map_or(1, |n| n.get()).min(args.logs.len()).max(1);
    let results: Vec<Result<(String, run::LogResult)>> = std::thread::scope(|sc| {
        let chunks: Vec<Vec<(usize, &String)>> =
            (0..workers).map(|w| args.logs.iter().enumerate().filter(|(i, _)| i % workers == w).collect()).collect();
        let handles: Vec<_> = chunks
            .into_iter()
            .map(|chunk| sc.spawn(|| chunk.into_iter().map(|(i, p)| (i, process(p))).collect::<Vec<_>>()))
            .collect();
        let mut all: Vec<(usize, Result<(String, run::LogResult)>)> =
            handles.into_iter().flat_map(|h| h.join().unwrap_or_default()).collect();
        all.sort_by_key(|(i, _)| *i);
        all.into_iter().map(|(_, r)| r).collect()
    });
    let mut events = Vec::new();
    let mut failures = 0;
    for r in results {
        match r {
            Ok((file, res)) => {
                if !args.quiet {
                    println!(
                        "{file}: {} ticks, {} collisions detected{}{}",
                        res.ticks,
                        res.events.len(),
                        res.ground_truth.as_ref().map_or(String::new(), |g| format!(" (ground truth: {})", g.len())),
                        if res.skipped + res.gaps > 0 {
                            format!("; {} ticks skipped, {} gaps", res.skipped, res.gaps)
                        } else {
                            String::new()
                        }
                    );
                }
                if let serde_json::Value::Array(list) = run::events_json(&res) {
                    for mut e in list {
                        e["file"] = serde_json::Value::String(file.clone());
                        events.push(e);
                    }
                }
            }
            Err(e) => {
                eprintln!("error: {e:#}");
                failures += 1;
            }
        }
    }
    let ev_path = out.join("events.json");
    std::fs::write(&ev_path, serde_json::to_string_pretty(&events)?)
        .with_context(|| format!("{}: cannot write", ev_path.display()))?;
    if failures > 0 {
        eprintln!("{failures} of {} logs failed", args.logs.len());
        return Ok(ExitCode::from(1));
    }
    Ok(ExitCode::SUCCESS)
}

fn cmd_demo() -> Result<ExitCode> {
    let b = &BUNDLED[0];
    let (model, _) = load_robot(&format!("builtin:{}", b.name), false)?;
    println!("bumper demo: the thesis's pipeline (continuous MBO, arm/base wrench, 0.4-3 Hz band-pass, constant");
    println!("thresholds per mode, time-span detector, isolation, identification) on the embedded MuJoCo logs.");
    println!("(Evaluation metrics, tuning and plots are not implemented yet; this prints the raw comparison.)");
    println!("robot: {} ({})", b.name, b.description);
    let cfg = load_config(None, &model)?;
    let (mut n_gt, mut n_tp, mut n_fp) = (0usize, 0usize, 0usize);
    for log in &bumper_io::demo::DEMO_LOGS {
        let res = run::run_log(log.reader(&model)?, &model, &cfg, None)?;
        let gts = res.ground_truth.clone().unwrap_or_default();
        println!("\n{} ({} ticks)", log.name, res.ticks);
        let mut matched = vec![false; res.events.len()];
        for g in &gts {
            match res.events.iter().position(|e| e.start <= g.end && e.end >= g.start) {
                Some(i) => {
                    matched[i] = true;
                    let e = &res.events[i];
                    println!(
                        "  collision {:5.2}-{:5.2} s on {:16} peak {:6.1} N | detected {:5.2}-{:5.2} s on {:5} peak {:6.1} N (delay {:4.0} ms)",
                        g.start,
                        g.end,
                        g.link,
                        g.peak,
                        e.start,
                        e.end,
                        res.bodies[e.body],
                        e.peak_force,
                        (e.start - g.start) * 1e3
                    );
                }
                None => println!(
                    "  collision {:5.2}-{:5.2} s on {:16} peak {:6.1} N | MISSED",
                    g.start, g.end, g.link, g.peak
                ),
            }
        }
        for (e, m) in res.events.iter().zip(&matched) {
            if !m {
                println!(
                    "  false positive {:5.2}-{:5.2} s on {}, peak {:.1} N",
                    e.start, e.end, res.bodies[e.body], e.peak_force
                );
            }
        }
        n_gt += gts.len();
        n_tp += matched.iter().filter(|m| **m).count();
        n_fp += matched.iter().filter(|m| !**m).count();
    }
    println!(
        "\noverall: {n_tp} of {n_gt} collisions detected ({:.0} %), {n_fp} false positives",
        100.0 * n_tp as f64 / n_gt.max(1) as f64
    );
    Ok(ExitCode::SUCCESS)
}
