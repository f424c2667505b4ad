//! `bumper`: a proprioceptive virtual bumper for robots (command-line tool).
//!
//! Exit codes: 0 success, 1 a failed run (bad input file, unknown name), 2 bad usage.

#![forbid(unsafe_code)]

use anyhow::{Context, Result, bail};
use bumper_eval::batch::{BatchOptions, LogSource, run_all};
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
        bumper run --urdf my_robot.urdf --floating-base --config bumper.toml --out out/ a.csv b.csv.gz\n  \
        my_recorder | bumper run --live --quiet --config mine.toml --out out/ -\n  \
        bumper run --stream --jobs 8 --out out/ logs/*.csv.gz   (memory bounded by the windows)\n\n\
        LOG '-' is standard input (plain or gzip CSV, read once). --live: one JSON line on stdout per\n\
        collision when detected, {\"type\":\"start\",\"file\",\"t\",\"body\"}, and when it ends,\n\
        {\"type\":\"event\", and the events.json fields}; the per-log summaries then go to stderr.\n\
        events.json: [{\"file\",\"start\",\"end\",\"body\",\"peak_force\",\"direction\",\"peak_force_raw\",\"peak_force_observer\"}] (s, N, world);\n\
        timeseries.csv (one log) or FILE.timeseries.csv (several): per tick t, mode, collision, body,\n\
        tau_ext.<dof>, and per hypothesis F_ext, filtered F', threshold, F_dis, F_c (x/y/z), detector\n\
        phase, epsilon, |F_c|, rank flag. Fault counters (gaps, duplicates, non-finite ticks, ...) per log.")]
    Run(RunCmd),
    /// Run the pipeline over logs with ground truth and evaluate it with the thesis's metrics:
    /// everything `run` writes, plus DIR/metrics.json, DIR/report.md, DIR/collisions.csv (one row per
    /// true collision: detected, delay, errors), DIR/false_positives.csv and figures in DIR/plots/.
    #[command(after_help = "Examples:\n  \
        bumper eval --out eval/ suite/*.csv.gz\n  \
        bumper eval --urdf my_robot.urdf --floating-base --config bumper.toml --out eval/ --plots 3 a.csv.gz\n\n\
        Ground truth: a collision is a maximal interval with |gt.f| >= --gt-threshold (1 N), intervals closer\n\
        than 0.1 s merged; a detection matches a collision when their intervals overlap. metrics.json:\n\
        {\"overall\":{M},\"scenarios\":{\"<label prefix>\":{M}}} (see docs/evaluation.md).")]
    Eval(EvalArgs),
    /// Tune the detection and isolation thresholds on logs with ground truth (lowest values without
    /// false positives, times a margin) and report the result on held-apart validation logs.
    #[command(after_help = "Examples:\n  \
        bumper tune --out tuned.toml suite/*.csv.gz\n  \
        bumper tune --urdf my.urdf --floating-base --config my.toml --margin 1.5 --validation-every 4 --out tuned.toml logs/*.csv\n  \
        bumper tune --auto-margin --config my.toml --out tuned.toml logs/*.csv.gz\n\n\
        Every --validation-every-th log (in the order given) is held apart for validation; the others tune.\n\
        Per mode and force component: threshold = margin x the largest |F'| on collision-free ticks (outside\n\
        each true collision, 0.3 s before to 2.5 s after); isolation thresholds: those maximising the balanced\n\
        arm/base isolation accuracy on the tuning collisions (with isolation.method = \"residual_chain\": per joint,\n\
        margin x the largest peak of the tuning collisions on the groups it rules out). The tuned file is the input configuration with these\n\
        values; its header records what was chosen and the validation metrics. --auto-margin evaluates each\n\
        candidate margin on the tuning logs (the thesis's rule: as low as possible with no false positives or\n\
        negatives) and keeps the one with the fewest false positives + misses.")]
    Tune(TuneArgs),
    /// Compare the thesis's method choices on the same logs: every torque estimator, band-pass vs
    /// frequency-domain filter (rectangular, half-Hann), constant vs dynamic thresholds, conventional
    /// vs time-span detector, identification vs raw observer force, isolation by joint torques vs by
    /// residual. DIR/compare.md, compare.json, plots.
    #[command(after_help = "Examples:\n  \
        bumper compare --out cmp/ suite/*.csv.gz\n  \
        bumper compare --urdf my.urdf --floating-base --config my.toml --validation-every 4 --out cmp/ logs/*.csv\n\n\
        Each variant's constant thresholds are tuned by the rule of `bumper tune` on the tuning logs; the metrics\n\
        are on the held-apart validation logs (every --validation-every-th log), so methods compete on equal terms.")]
    Compare(CompareArgs),
    /// Per-stage median, p99 and p99.9 time per tick on this machine for a robot (size your control
    /// loop), and how often the machine itself stalls a running thread (the floor under every tail);
    /// with --log, every tick of a recorded log replayed through the pipeline and timed, by kind of
    /// tick (contact changes, lost ticks, rank-deficient stacks, as they occur in that stream).
    #[command(
        after_help = "Examples:\n  bumper bench\n  bumper bench --urdf builtin:panda --config panda.toml --json\n  \
        bumper bench --log trot__r00.csv.gz --warm-up\n  bumper bench --urdf my.urdf --floating-base --config my.toml --log my_log.csv.gz --json"
    )]
    Bench(BenchArgs),
    /// The pipeline's TOML configuration.
    #[command(subcommand)]
    Config(ConfigCommand),
    /// The main job: the thesis's pipeline on the embedded MuJoCo demo logs, evaluated against their
    /// ground truth (metrics table on stdout, report and figures in ./bumper-demo/).
    #[command(after_help = "Examples:\n  bumper demo\n  bumper demo --out /tmp/demo")]
    Demo {
        /// Output directory.
        #[arg(long, value_name = "DIR", default_value = "bumper-demo")]
        out: String,
    },
}

#[derive(Subcommand)]
enum LogCommand {
    /// Duration, rate, columns found/missing, modes, dropouts and ground-truth collisions of logs.
    #[command(after_help = "Examples:\n  \
        bumper log info run.csv.gz\n  \
        bumper log info --urdf robots/panda/panda.urdf arm.csv --json\n  \
        bumper log info --config mine.toml recorder.csv     (a log in another shape: the config's [log] section)")]
    Info(LogInfoArgs),
}

/// The robot and its pipeline configuration (shared by run, eval, tune, compare, bench).
#[derive(clap::Args)]
struct RobotArgs {
    /// URDF file, or builtin:NAME (default builtin:anymal-kinova).
    #[arg(long, value_name = "PATH", default_value = DEFAULT_ROBOT)]
    urdf: String,
    /// Attach the URDF root with a free-flyer joint (bundled robots use their own default).
    #[arg(long)]
    floating_base: bool,
    /// Pipeline configuration (TOML: `bumper config default`, `bumper config init`); default: the
    /// thesis's parameters when the robot is the bundled anymal-kinova. Its `[log]` section, if
    /// any, names the logs' columns (docs/log-format.md, *Other logs*).
    #[arg(long, value_name = "C.toml")]
    config: Option<String>,
}

#[derive(clap::Args)]
struct RunCmd {
    #[command(flatten)]
    run: RunArgs,
    /// Print each collision as a JSON line on stdout when it is detected and when it ends (for
    /// a log streamed on standard input, `-`); per-log summaries go to stderr. The run ends, and
    /// writes events.json, when its input ends or at Ctrl-C / SIGTERM (after the next row read;
    /// an ongoing collision ends at the last tick); a second Ctrl-C exits at once.
    #[arg(long)]
    live: bool,
}

#[derive(clap::Args)]
struct RunArgs {
    /// Log files (.csv or .csv.gz, docs/log-format.md); `-`: standard input.
    #[arg(required = true, value_name = "LOG")]
    logs: Vec<String>,
    /// Output directory (created).
    #[arg(long, value_name = "DIR")]
    out: String,
    #[command(flatten)]
    robot: RobotArgs,
    /// Refuse dropouts and time gaps instead of skipping and counting them.
    #[arg(long)]
    strict: bool,
    /// No per-file summary lines and no progress line.
    #[arg(long)]
    quiet: bool,
    /// Worker threads, one log each (default: all cores); with at least twice as many threads as
    /// logs, each log's gzip decompression gets a thread of its own. Results do not depend on it.
    #[arg(long, value_name = "N", default_value_t = 0)]
    jobs: usize,
    /// Decompress gzip logs as they are read, memory bounded by the pipeline's windows, instead
    /// of decoding each file of up to 128 MiB at once (faster; holds the log in memory while it
    /// is read). Results do not depend on it.
    #[arg(long)]
    stream: bool,
}

#[derive(clap::Args)]
struct EvalArgs {
    #[command(flatten)]
    run: RunArgs,
    /// Ground truth: collision while |gt.f| >= this (N).
    #[arg(long, default_value_t = 1.0, value_name = "N")]
    gt_threshold: f64,
    /// Figures for the first N logs (time series; the boxplots always cover all logs).
    #[arg(long, default_value_t = 4, value_name = "N")]
    plots: usize,
    /// Do not write the per-tick CSVs.
    #[arg(long)]
    no_timeseries: bool,
}

#[derive(clap::Args)]
struct TuneArgs {
    /// Logs with ground truth.
    #[arg(required = true, value_name = "LOG")]
    logs: Vec<String>,
    /// Output TOML file.
    #[arg(long, value_name = "tuned.toml")]
    out: String,
    #[command(flatten)]
    robot: RobotArgs,
    /// Factor on the largest collision-free filtered force.
    #[arg(long, default_value_t = 1.25)]
    margin: f64,
    /// Choose the margin instead: of 1.25, 1.5, 1.75, 2, 2.5 and 3 (and --margin), the one with
    /// the fewest false positives + missed collisions on the tuning logs (ties: the lowest).
    #[arg(long)]
    auto_margin: bool,
    /// Hold every N-th log apart for validation (0: none).
    #[arg(long, default_value_t = 3, value_name = "N")]
    validation_every: usize,
    /// Refuse dropouts and time gaps.
    #[arg(long)]
    strict: bool,
}

#[derive(clap::Args)]
struct CompareArgs {
    /// Logs with ground truth.
    #[arg(required = true, value_name = "LOG")]
    logs: Vec<String>,
    /// Output directory.
    #[arg(long, value_name = "DIR")]
    out: String,
    #[command(flatten)]
    robot: RobotArgs,
    /// Margin of the threshold tuning.
    #[arg(long, default_value_t = 1.5)]
    margin: f64,
    /// Hold every N-th log apart for validation (0 or 1: tune and evaluate on all logs).
    #[arg(long, default_value_t = 3, value_name = "N")]
    validation_every: usize,
}

#[derive(clap::Args)]
struct BenchArgs {
    #[command(flatten)]
    robot: RobotArgs,
    /// Ticks timed per stage (at most 2,000 of them at the control rate, T_s of wall time each).
    #[arg(long, default_value_t = 20000)]
    ticks: usize,
    /// Replay this log (.csv or .csv.gz, read ahead in chunks; the reading is not timed) through the
    /// pipeline and time each tick, instead of the per-stage table; also counts the page faults
    /// taken while stepping (Linux).
    #[arg(long, value_name = "LOG")]
    log: Option<String>,
    /// With --log: warm the pipeline up on the log's first row first (`Pipeline::warm_up`, what a
    /// control loop calls before arming its deadline watchdog), so that the first tick is timed
    /// after it.
    #[arg(long, requires = "log")]
    warm_up: bool,
    /// Print JSON.
    #[arg(long)]
    json: bool,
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
    /// Log files (.csv or .csv.gz); `-`: standard input.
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
    /// Configuration file whose `[log]` section names the logs' columns (docs/log-format.md,
    /// *Other logs*); its other sections are not used here.
    #[arg(long, value_name = "C.toml")]
    config: Option<String>,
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
            load_config(Some(&file), &model)?;
            println!("{file}: valid for {} (nv = {})", model.name, model.nv);
            Ok(ExitCode::SUCCESS)
        }
        Command::Demo { out } => cmd_demo(&out),
        Command::Eval(args) => cmd_eval(&args),
        Command::Bench(args) => cmd_bench(&args),
        Command::Tune(args) => cmd_tune(&args),
        Command::Compare(args) => cmd_compare(&args),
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
    let columns = match &args.config {
        Some(path) => bumper_io::config::ConfigFile::load(Some(path), &model)?.column_map(&model, path)?,
        None => None,
    };
    let read = bumper_io::ReadOptions { strict: args.strict, columns, ..Default::default() };
    let mut failures = 0;
    let mut reports = Vec::new();
    for path in &args.logs {
        match bumper_io::info::log_info(path, &model, read.clone()) {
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

/// The log reader's column map of a configuration (`[log]`; None: bumper's format).
type Columns = Option<std::sync::Arc<bumper_io::ColumnMap>>;

/// The configuration file `path`, or the built-in one for the bundled robot, with its pipeline
/// configuration and its logs' column map (both checked against `model`).
fn load_config_checked(
    path: Option<&str>,
    model: &bumper_dynamics::Model,
) -> Result<(bumper_io::config::ConfigFile, bumper_pipeline::PipelineConfig, Columns)> {
    let file = bumper_io::config::ConfigFile::load(path, model)?;
    let name = path.unwrap_or(bumper_io::config::DEFAULT_CONFIG_NAME);
    let cfg = file.to_pipeline(model, name)?;
    let columns = file.column_map(model, name)?;
    Ok((file, cfg, columns))
}

/// The pipeline configuration of `path`, or the built-in one for the bundled robot, and its
/// logs' column map.
fn load_config(
    path: Option<&str>,
    model: &bumper_dynamics::Model,
) -> Result<(bumper_pipeline::PipelineConfig, Columns)> {
    let (_, cfg, columns) = load_config_checked(path, model)?;
    Ok((cfg, columns))
}

fn load_robot_and_config(
    urdf: &str,
    floating: bool,
    config: Option<&str>,
) -> Result<(bumper_dynamics::Model, bumper_pipeline::PipelineConfig, Columns)> {
    let (model, _) = load_robot(urdf, floating)?;
    for w in &model.warnings {
        eprintln!("warning: {w}");
    }
    let (cfg, columns) = load_config(config, &model)?;
    Ok((model, cfg, columns))
}

/// What [`run_batch`] writes besides events.json.
struct Outputs {
    /// Per-tick CSVs.
    timeseries: bool,
    /// Plot traces for the first this-many logs.
    trace_logs: usize,
    /// JSON lines on stdout as collisions happen (`run --live`).
    live: bool,
}

/// Runs the logs, prints one line per log (unless quiet) and the errors; returns the results
/// that worked, the number of failures, and all events as JSON.
fn run_batch(
    args: &RunArgs,
    model: &bumper_dynamics::Model,
    cfg: &bumper_pipeline::PipelineConfig,
    columns: Columns,
    run: bumper_eval::RunOptions,
    what: Outputs,
) -> Result<(Vec<bumper_eval::LogResult>, usize)> {
    let Outputs { timeseries, trace_logs, live } = what;
    let out = std::path::Path::new(&args.out);
    if args.logs.iter().filter(|l| *l == bumper_io::STDIN_ARG).count() > 1 {
        bail!("'-' (standard input) is given more than once: it can be read once");
    }
    std::fs::create_dir_all(out).with_context(|| format!("{}: cannot create the output directory", args.out))?;
    let read = bumper_io::ReadOptions { strict: args.strict, stream: args.stream, columns, ..Default::default() };
    warn_fixed_base(model, &args.logs, &read);
    let sources: Vec<LogSource> = args.logs.iter().map(|p| LogSource::from_arg(p)).collect();
    let sink = live.then(|| {
        bumper_eval::batch::LiveOut(std::sync::Arc::new(|file: &str, l: bumper_eval::Live<'_>| {
            let line = match l {
                bumper_eval::Live::Start(e) => {
                    serde_json::json!({"type": "start", "file": file, "t": e.event.start, "body": e.body})
                }
                bumper_eval::Live::End(e) => {
                    let mut v = bumper_eval::runner::event_json(file, e);
                    v["type"] = "event".into();
                    v
                }
            };
            // One line per report, flushed at once; a closed stdout (the consumer quit) is not
            // the pipeline's failure, and events.json is still written.
            let mut o = std::io::stdout().lock();
            let _ = writeln!(o, "{line}").and_then(|()| o.flush());
        }) as std::sync::Arc<bumper_eval::LiveSink>)
    });
    let opts = BatchOptions {
        run,
        read,
        timeseries_dir: timeseries.then(|| out.to_path_buf()),
        workers: args.jobs,
        progress: !args.quiet,
        trace_logs,
        live: sink,
    };
    let results = run_all(&sources, model, cfg, &opts);
    let mut ok = Vec::new();
    let mut failures = 0;
    for r in results {
        match r {
            Ok(res) => {
                if !res.feet_without_contact.is_empty() {
                    eprintln!(
                        "warning: {}: no contact.* column for the configured feet {} (counted as always in contact)",
                        res.file,
                        res.feet_without_contact.join(", ")
                    );
                }
                if !args.quiet {
                    let faults = res.stats.summary();
                    let say = |text: String| if live { eprintln!("{text}") } else { println!("{text}") };
                    say(format!(
                        "{}: {} ticks, {} collisions detected{}{}",
                        res.file,
                        res.ticks,
                        res.events.len(),
                        res.ground_truth.as_ref().map_or(String::new(), |g| format!(" (ground truth: {})", g.len())),
                        if faults.is_empty() { String::new() } else { format!("; {faults}") }
                    ));
                }
                ok.push(res);
            }
            Err(e) => {
                eprintln!("error: {e}");
                failures += 1;
            }
        }
    }
    let events: Vec<serde_json::Value> = ok.iter().flat_map(bumper_eval::runner::events_json).collect();
    let ev_path = out.join("events.json");
    std::fs::write(&ev_path, serde_json::to_string_pretty(&events)?)
        .with_context(|| format!("{}: cannot write", ev_path.display()))?;
    Ok((ok, failures))
}

/// Set by `run --live`'s Ctrl-C handler; the runs stop before their next row.
static INTERRUPTED: std::sync::atomic::AtomicBool = std::sync::atomic::AtomicBool::new(false);

fn cmd_run(cmd: &RunCmd) -> Result<ExitCode> {
    let args = &cmd.run;
    let (model, cfg, columns) =
        load_robot_and_config(&args.robot.urdf, args.robot.floating_base, args.robot.config.as_deref())?;
    let mut run = bumper_eval::RunOptions::default();
    if cmd.live {
        // Ctrl-C (SIGINT, or SIGTERM) ends a live run as the end of its input would: the
        // ongoing collision is reported as ending at the last tick read and events.json is
        // written. A second one exits at once.
        ctrlc::set_handler(|| {
            if INTERRUPTED.swap(true, std::sync::atomic::Ordering::SeqCst) {
                std::process::exit(130);
            }
        })
        .context("cannot install the Ctrl-C handler")?;
        run.stop = Some(&INTERRUPTED);
    }
    let (_, failures) =
        run_batch(args, &model, &cfg, columns, run, Outputs { timeseries: true, trace_logs: 0, live: cmd.live })?;
    if INTERRUPTED.load(std::sync::atomic::Ordering::SeqCst) {
        eprintln!("interrupted: {}/events.json holds the collisions up to the last tick read", args.out);
    }
    if failures > 0 {
        eprintln!("{failures} of {} logs failed", args.logs.len());
        return Ok(ExitCode::from(1));
    }
    Ok(ExitCode::SUCCESS)
}

/// metrics.json, report.md and the figures of an evaluation.
fn write_evaluation(
    out: &std::path::Path,
    results: &[bumper_eval::LogResult],
    model: &bumper_dynamics::Model,
    cfg: &bumper_pipeline::PipelineConfig,
    title: &str,
    context: &[String],
    plots: usize,
) -> Result<bumper_eval::Evaluation> {
    let bodies = bumper_eval::BodyMap::new(model, &cfg.isolation);
    let ev = bumper_eval::evaluate(results, &bodies);
    let mpath = out.join("metrics.json");
    std::fs::write(&mpath, serde_json::to_string_pretty(&ev)?)
        .with_context(|| format!("{}: cannot write", mpath.display()))?;
    let (collisions, false_positives) = bumper_eval::report::collisions_csv(&ev);
    for (name, text) in [("collisions.csv", collisions), ("false_positives.csv", false_positives)] {
        let p = out.join(name);
        std::fs::write(&p, text).with_context(|| format!("{}: cannot write", p.display()))?;
    }
    let rpath = out.join("report.md");
    let mut ctx = context.to_vec();
    let pdir = out.join("plots");
    let mut figures = Vec::new();
    if plots > 0 {
        std::fs::create_dir_all(&pdir).with_context(|| format!("{}: cannot create", pdir.display()))?;
        for r in results.iter().filter(|r| r.trace.is_some()).take(plots) {
            let Some(tr) = &r.trace else { continue };
            let stem = LogSource::File(&r.file).stem();
            let gts = r.ground_truth.clone().unwrap_or_default();
            let f1 = pdir.join(format!("{stem}.force"));
            bumper_eval::plot::force_figure(&f1, &format!("{stem}: collision force"), tr, &r.events, &gts)?;
            let f2 = pdir.join(format!("{stem}.filtered"));
            bumper_eval::plot::filtered_figure(
                &f2,
                &format!("{stem}: band-passed arm-hypothesis force"),
                tr,
                0,
                &r.events,
            )?;
            figures.push(format!("plots/{stem}.force.svg"));
            figures.push(format!("plots/{stem}.filtered.svg"));
        }
        use bumper_eval::plot::{boxplot_figure, push_by_scenario};
        let by_scenario = |f: fn(&bumper_eval::metrics::CollisionRecord) -> Option<f64>, method: &str| {
            let mut boxes = Vec::new();
            push_by_scenario(&mut boxes, &ev.collisions, method, f);
            boxes
        };
        boxplot_figure(
            &pdir.join("delay"),
            "Detection delay per scenario",
            "delay (ms)",
            &by_scenario(|c| c.delay_ms, "bumper"),
        )?;
        let mut id = by_scenario(|c| c.force_error_pct, "identification (F_c)");
        // With identification's force low-pass the raw box is low-passed too; the thesis's
        // baseline (F_ext unfiltered but while trotting) then gets a box of its own.
        let lowpassed = ev.collisions.iter().any(|c| c.observer_force_error_pct != c.raw_force_error_pct);
        let raw = if lowpassed { "raw observer (F_ext low-passed like F_c)" } else { "raw observer (F_ext)" };
        push_by_scenario(&mut id, &ev.collisions, raw, |c| c.raw_force_error_pct);
        if lowpassed {
            push_by_scenario(&mut id, &ev.collisions, "thesis's baseline (F_ext unfiltered)", |c| {
                c.observer_force_error_pct
            });
        }
        boxplot_figure(&pdir.join("force_error"), "Collision-force peak error per scenario", "peak error (%)", &id)?;
        boxplot_figure(
            &pdir.join("time_span_error"),
            "Time-span error per scenario",
            "time-span error (%)",
            &by_scenario(|c| c.time_span_error_pct, "bumper"),
        )?;
        figures.extend([
            "plots/delay.svg".to_string(),
            "plots/force_error.svg".into(),
            "plots/time_span_error.svg".into(),
        ]);
    }
    let mut report = bumper_eval::report::eval_report(&ev, title, &ctx);
    if !figures.is_empty() {
        report.push_str("\n## Figures\n\n");
        for f in &figures {
            report.push_str(&format!("![{f}]({f})\n\n"));
        }
    }
    ctx.clear();
    std::fs::write(&rpath, report).with_context(|| format!("{}: cannot write", rpath.display()))?;
    Ok(ev)
}

fn cmd_eval(args: &EvalArgs) -> Result<ExitCode> {
    let a = &args.run;
    let (model, cfg, columns) = load_robot_and_config(&a.robot.urdf, a.robot.floating_base, a.robot.config.as_deref())?;
    let run = bumper_eval::RunOptions { gt_threshold: args.gt_threshold, trace_ticks: 400_000, ..Default::default() };
    let (results, mut failures) = run_batch(
        a,
        &model,
        &cfg,
        columns,
        run,
        Outputs { timeseries: !args.no_timeseries, trace_logs: args.plots, live: false },
    )?;
    for r in results.iter().filter(|r| r.ground_truth.is_none()) {
        eprintln!(
            "error: {}: no ground truth (columns gt.fx, gt.fy, gt.fz): it cannot be evaluated (use `bumper run`)",
            r.file
        );
        failures += 1;
    }
    let context = vec![
        format!(
            "robot: {} (nv = {}), configuration: {}",
            model.name,
            model.nv,
            a.robot.config.as_deref().unwrap_or("the thesis's default")
        ),
        format!("{} logs evaluated, {} failed", results.iter().filter(|r| r.ground_truth.is_some()).count(), failures),
        format!("ground truth: |gt.f| >= {} N, intervals closer than 0.1 s merged", args.gt_threshold),
    ];
    let out = std::path::Path::new(&a.out);
    let ev = write_evaluation(out, &results, &model, &cfg, "bumper evaluation", &context, args.plots)?;
    print!("{}", bumper_eval::report::text_table(&ev));
    println!("wrote {}/metrics.json, report.md, collisions.csv, false_positives.csv, events.json", a.out);
    if failures > 0 {
        eprintln!("{failures} of {} logs failed", a.logs.len());
        return Ok(ExitCode::from(1));
    }
    Ok(ExitCode::SUCCESS)
}

fn cmd_demo(out_dir: &str) -> Result<ExitCode> {
    let b = &BUNDLED[0];
    let (model, _) = load_robot(&format!("builtin:{}", b.name), false)?;
    println!("bumper demo: the thesis's pipeline (continuous MBO, arm/base wrench, 0.4-3 Hz band-pass, constant");
    println!("thresholds per mode, time-span detector, isolation, identification) on the embedded MuJoCo logs");
    println!("of the bundled {} ({}).\n", b.name, b.description);
    let (cfg, _) = load_config(None, &model)?;
    let out = std::path::Path::new(out_dir);
    std::fs::create_dir_all(out).with_context(|| format!("{out_dir}: cannot create the output directory"))?;
    let sources: Vec<LogSource> = bumper_io::demo::DEMO_LOGS.iter().map(LogSource::Demo).collect();
    let opts = BatchOptions {
        run: bumper_eval::RunOptions { trace_ticks: 100_000, ..Default::default() },
        progress: false,
        trace_logs: usize::MAX,
        ..Default::default()
    };
    let mut results = Vec::new();
    for r in run_all(&sources, &model, &cfg, &opts) {
        results.push(r?);
    }
    for res in &results {
        let gts = res.ground_truth.clone().unwrap_or_default();
        println!("{} ({} ticks)", res.file, res.ticks);
        let mut matched = vec![false; res.events.len()];
        for g in &gts {
            match res.events.iter().position(|e| e.event.start <= g.end && e.event.end >= g.start) {
                Some(i) => {
                    matched[i] = true;
                    let e = &res.events[i];
                    println!(
                        "  collision {:5.2}-{:5.2} s on {:16} peak {:6.1} N | detected {:5.2}-{:5.2} s on {:5} peak {:6.1} N (delay {:4.0} ms)",
                        g.start,
                        g.end,
                        g.link,
                        g.peak,
                        e.event.start,
                        e.event.end,
                        e.body,
                        e.event.peak_force,
                        (e.event.start - g.start) * 1e3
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
                    e.event.start, e.event.end, e.body, e.event.peak_force
                );
            }
        }
    }
    let context = vec![
        format!(
            "robot: bundled {} ({}); configuration: the thesis's default (`bumper config default`)",
            b.name, b.description
        ),
        "logs: the embedded demo dataset (crates/bumper-io/data/demo, MuJoCo world of sim/)".into(),
    ];
    let ev = write_evaluation(out, &results, &model, &cfg, "bumper demo", &context, results.len())?;
    let events: Vec<serde_json::Value> = results.iter().flat_map(bumper_eval::runner::events_json).collect();
    std::fs::write(out.join("events.json"), serde_json::to_string_pretty(&events)?)?;
    println!();
    print!("{}", bumper_eval::report::text_table(&ev));
    let o = &ev.overall;
    println!(
        "\noverall: {} of {} collisions detected ({:.0} %), {} false positives",
        o.detected,
        o.collisions,
        100.0 * o.success_rate.unwrap_or(0.0),
        o.false_positives
    );
    println!("wrote {out_dir}/report.md, metrics.json, events.json and figures in {out_dir}/plots/");
    Ok(ExitCode::SUCCESS)
}

/// Writes tuned thresholds into `file`; one note per decision.
fn apply_tuning(
    file: &mut bumper_io::config::ConfigFile,
    tuned: &bumper_eval::tune::Tuned,
    default: &str,
) -> Vec<String> {
    let mut notes = Vec::new();
    let modes = ["stance", "arm motion", "trot"];
    for (m, name) in modes.iter().enumerate() {
        let slot = match m {
            0 => &mut file.thresholds.stance,
            1 => &mut file.thresholds.arm_motion,
            _ => &mut file.thresholds.trot,
        };
        match tuned.thresholds[m] {
            Some(b) => {
                notes.push(format!(
                    "{name}: [{:.2}, {:.2}, {:.2}] N (largest collision-free |F'| [{:.2}, {:.2}, {:.2}] N over {} ticks; was [{}, {}, {}])",
                    b[0],
                    b[1],
                    b[2],
                    tuned.stats.quiet_max[m][0],
                    tuned.stats.quiet_max[m][1],
                    tuned.stats.quiet_max[m][2],
                    tuned.stats.quiet_ticks[m],
                    slot[0],
                    slot[1],
                    slot[2]
                ));
                *slot = b.map(|x| (x * 100.0).round() / 100.0);
            }
            None => notes.push(format!(
                "{name}: not enough collision-free ticks in the logs, kept [{}, {}, {}]",
                slot[0], slot[1], slot[2]
            )),
        }
    }
    match &tuned.isolation {
        Some(iso) => {
            let mut k = 0;
            for g in file.isolation.group.iter_mut() {
                for t in g.thresholds.iter_mut() {
                    *t = (iso[k] * 1000.0).round() / 1000.0;
                    k += 1;
                }
            }
            let thr = file.isolation.group.iter().flat_map(|g| g.thresholds.clone()).collect::<Vec<_>>();
            notes.push(match tuned.wrongly_ruled_out {
                Some((before, after)) => format!(
                    "isolation (chain rule): {thr:?} N m (each joint above the largest peak of the tuning collisions \
                     on the groups it rules out; of {} tuning collisions wrongly ruled out: {before} -> {after})",
                    tuned.stats.iso_peaks.len(),
                ),
                None => format!(
                    "isolation: {thr:?} N m (balanced accuracy on {} tuning collisions, {} on '{}': {:.1} % -> {:.1} %)",
                    tuned.stats.iso_peaks.len(),
                    tuned.stats.default_collisions,
                    default,
                    100.0 * tuned.isolation_accuracy.0,
                    100.0 * tuned.isolation_accuracy.1
                ),
            });
        }
        None => notes.push(format!("isolation: no collision on '{default}' in the tuning logs, thresholds kept")),
    }
    notes
}

/// Warns once before `run`, `eval`, `tune` and `compare` start, naming the files (up to three),
/// when logs have a floating base's base.* columns and the model's base is fixed (only headers
/// are read; a file that cannot be opened is reported later, where it is used).
fn warn_fixed_base(model: &bumper_dynamics::Model, logs: &[String], read: &bumper_io::ReadOptions) {
    if model.root == bumper_dynamics::RootJoint::Floating {
        return;
    }
    let with_base: Vec<&str> = logs
        .iter()
        .filter(|l| {
            *l != bumper_io::STDIN_ARG
                && bumper_io::LogReader::open(l, model, read.clone()).is_ok_and(|r| r.has_base_columns())
        })
        .map(|l| l.as_str())
        .collect();
    if !with_base.is_empty() {
        eprintln!(
            "warning: {} of the logs ({}{}) have a floating base's base.* columns but the model's base is fixed, \
             so they are not read; for a floating-base robot pass --floating-base",
            with_base.len(),
            with_base[..with_base.len().min(3)].join(", "),
            if with_base.len() > 3 { ", ..." } else { "" }
        );
    }
}

/// The tuning logs and the held-apart validation logs: every `every`-th log (0 or 1: none).
fn split_logs(logs: &[String], every: usize) -> (Vec<&str>, Vec<&str>) {
    let (mut tuning, mut validation) = (Vec::new(), Vec::new());
    for (i, l) in logs.iter().enumerate() {
        if every > 1 && i % every == every - 1 { validation.push(l.as_str()) } else { tuning.push(l.as_str()) }
    }
    (tuning, validation)
}

/// `--margin` must be a finite factor >= 1 (exit code 2 otherwise).
fn bad_margin(margin: f64) -> Option<ExitCode> {
    if margin.is_finite() && margin >= 1.0 {
        return None;
    }
    eprintln!("error: --margin {margin}: must be a finite number >= 1");
    Some(ExitCode::from(2))
}

/// `tune` and `compare` read every log more than once: standard input cannot be one of them.
fn no_stdin(cmd: &str, logs: &[String]) -> Result<()> {
    if logs.iter().any(|l| l == bumper_io::STDIN_ARG) {
        bail!("{cmd} reads each log more than once, so '-' (standard input) cannot be one: save it to a file first");
    }
    Ok(())
}

fn cmd_tune(args: &TuneArgs) -> Result<ExitCode> {
    if let Some(code) = bad_margin(args.margin) {
        return Ok(code);
    }
    no_stdin("tune", &args.logs)?;
    let (model, _) = load_robot(&args.robot.urdf, args.robot.floating_base)?;
    let (base, cfg, columns) = load_config_checked(args.robot.config.as_deref(), &model)?;
    if base.thresholds.kind != bumper_io::config::ThresholdKind::Constant {
        bail!("tune: thresholds.kind must be \"constant\" (the dynamic thresholds' parameters are not tuned)");
    }
    let read = bumper_io::ReadOptions { strict: args.strict, columns, ..Default::default() };
    warn_fixed_base(&model, &args.logs, &read);
    let (tuning, validation) = split_logs(&args.logs, args.validation_every);
    let opts = bumper_eval::tune::TuneOptions { margin: args.margin, ..Default::default() };
    let sources: Vec<LogSource> = tuning.iter().map(|p| LogSource::File(p)).collect();
    let run = bumper_eval::tune::tune_logs(&sources, &model, &cfg, &read, &opts);
    for (file, e) in &run.failures {
        eprintln!("error: {file}: {e}");
    }
    let failures = run.failures.len();
    let Some(tuned) = run.tuned else { bail!("no tuning log could be read") };
    let default = run.default_group;
    let ok_logs = run.logs;
    let chain = run.chain;
    let eval_on = |logs: &[&str], cfg: &bumper_pipeline::PipelineConfig| -> Result<bumper_eval::Evaluation> {
        let sources: Vec<LogSource> = logs.iter().map(|p| LogSource::File(p)).collect();
        let res: Vec<bumper_eval::LogResult> =
            run_all(&sources, &model, cfg, &BatchOptions { read: read.clone(), ..Default::default() })
                .into_iter()
                .filter_map(|r| r.ok())
                .collect();
        Ok(bumper_eval::evaluate(&res, &bumper_eval::BodyMap::new(&model, &cfg.isolation)))
    };
    // The margin: given, or chosen by the thesis's rule ("as low as possible with no false
    // positives or negatives") on the tuning logs: the fewest FP + FN, the lowest on a tie. The
    // statistics do not depend on the margin; only the choice and the evaluation are repeated.
    let (margin, tuned, mut margin_notes, mut tuning_after) = if args.auto_margin {
        let mut candidates = vec![1.25, 1.5, 1.75, 2.0, 2.5, 3.0, args.margin];
        candidates.sort_by(f64::total_cmp);
        candidates.dedup();
        let mut best: Option<(usize, f64, bumper_eval::tune::Tuned, bumper_eval::Evaluation)> = None;
        let mut lines = Vec::new();
        for m in candidates {
            let o = bumper_eval::tune::TuneOptions { margin: m, ..opts.clone() };
            let t = bumper_eval::tune::choose(
                std::slice::from_ref(&tuned.stats),
                &o,
                &cfg.isolation.thresholds,
                chain.as_deref(),
            );
            let mut f = base.clone();
            apply_tuning(&mut f, &t, &default);
            let e = eval_on(&tuning, &f.to_pipeline(&model, &args.out)?)?;
            let errors = e.overall.false_positives + e.overall.false_negatives;
            lines.push(format!(
                "margin {m}: {} false positives + {} missed on the tuning logs",
                e.overall.false_positives, e.overall.false_negatives
            ));
            if best.as_ref().is_none_or(|b| errors < b.0) {
                best = Some((errors, m, t, e));
            }
        }
        let Some((_, m, t, e)) = best else { bail!("no margin candidate") };
        lines.push(format!("chosen margin {m} (fewest false positives + misses on the tuning logs, lowest on a tie)"));
        (m, t, lines, Some(e))
    } else {
        (args.margin, tuned, Vec::new(), None)
    };
    let mut file = base.clone();
    let mut notes = vec![format!(
        "tuned by `bumper tune` on {} logs (margin {}), validated on {} held-apart logs",
        ok_logs,
        margin,
        validation.len()
    )];
    notes.append(&mut margin_notes);
    notes.extend(apply_tuning(&mut file, &tuned, &default));
    // Validate.
    let tuned_cfg = file.to_pipeline(&model, &args.out)?;
    let mut text = String::new();
    for (what, logs) in [("tuning", &tuning), ("validation", &validation)] {
        if logs.is_empty() {
            continue;
        }
        let before = eval_on(logs, &cfg)?;
        // The chosen margin's evaluation of the tuning logs is the "after" already.
        let after = match tuning_after.take().filter(|_| what == "tuning") {
            Some(e) => e,
            None => eval_on(logs, &tuned_cfg)?,
        };
        for (label, e) in [("before", &before), ("after", &after)] {
            let o = &e.overall;
            notes.push(format!(
                "{what} logs, {label}: {} collisions, success {:.1} % (at onset {:.1} %), precision {:.1} %, {} false positives, delay median {:.0} ms, isolation {:.1} %",
                o.collisions,
                100.0 * o.success_rate.unwrap_or(0.0),
                100.0 * o.onset_success_rate.unwrap_or(0.0),
                100.0 * o.precision.unwrap_or(0.0),
                o.false_positives,
                o.delay_ms.median.unwrap_or(f64::NAN),
                100.0 * o.isolation_accuracy.unwrap_or(0.0)
            ));
        }
        text.push_str(&format!("\n{what} logs, tuned thresholds:\n{}", bumper_eval::report::text_table(&after)));
    }
    let mut toml = String::new();
    for n in &notes {
        toml.push_str(&format!("# {n}\n"));
        println!("{n}");
    }
    toml.push('\n');
    toml.push_str(&file.to_commented_toml());
    std::fs::write(&args.out, toml).with_context(|| format!("{}: cannot write", args.out))?;
    print!("{text}");
    println!("wrote {}", args.out);
    if failures > 0 {
        eprintln!("{failures} of {} tuning logs failed", tuning.len());
        return Ok(ExitCode::from(1));
    }
    Ok(ExitCode::SUCCESS)
}

fn cmd_compare(args: &CompareArgs) -> Result<ExitCode> {
    use bumper_eval::plot::{BoxGroup, Series};
    if let Some(code) = bad_margin(args.margin) {
        return Ok(code);
    }
    no_stdin("compare", &args.logs)?;
    let (model, _) = load_robot(&args.robot.urdf, args.robot.floating_base)?;
    let (base, _, columns) = load_config_checked(args.robot.config.as_deref(), &model)?;
    let read = bumper_io::ReadOptions { columns, ..Default::default() };
    let out = std::path::Path::new(&args.out);
    let pdir = out.join("plots");
    std::fs::create_dir_all(&pdir).with_context(|| format!("{}: cannot create", pdir.display()))?;
    warn_fixed_base(&model, &args.logs, &read);
    let k = args.validation_every;
    let (tuning, mut validation) = split_logs(&args.logs, k);
    if validation.is_empty() {
        validation = tuning.clone();
    }
    let opts = bumper_eval::tune::TuneOptions { margin: args.margin, ..Default::default() };
    let tsrc: Vec<LogSource> = tuning.iter().map(|p| LogSource::File(p)).collect();
    let vsrc: Vec<LogSource> = validation.iter().map(|p| LogSource::File(p)).collect();
    let mut evals = Vec::new();
    let mut traces: Vec<(String, bumper_eval::Trace)> = Vec::new();
    let mut first_gt: Option<bumper_io::GtCollision> = None;
    let mut base_tuned: Option<bumper_pipeline::PipelineConfig> = None;
    let mut gt_trace: Option<bumper_eval::Trace> = None;
    for v in bumper_eval::compare::variants(&base) {
        let clock = std::time::Instant::now();
        let mut file = v.file.clone();
        let cfg0 = file.to_pipeline(&model, &v.name)?;
        if v.tune {
            let run = bumper_eval::tune::tune_logs(&tsrc, &model, &cfg0, &read, &opts);
            if let Some(tuned) = &run.tuned {
                apply_tuning(&mut file, tuned, &run.default_group);
            }
        }
        let cfg = file.to_pipeline(&model, &v.name)?;
        if v.name == "continuous MBO" {
            base_tuned = Some(cfg.clone());
        }
        // The estimators' figure needs the trace of the first validation log.
        let trace_first = v.group == "estimator";
        let run = bumper_eval::RunOptions { trace_ticks: if trace_first { 400_000 } else { 0 }, ..Default::default() };
        let mut results = run_all(
            &vsrc,
            &model,
            &cfg,
            &BatchOptions { run, read: read.clone(), trace_logs: 1, ..Default::default() },
        );
        if let Some(Ok(r)) = results.first_mut() {
            if trace_first && first_gt.is_none() {
                first_gt = r.ground_truth.as_ref().and_then(|g| g.first().cloned());
                gt_trace = r.trace.clone();
            }
            if let Some(t) = r.trace.take() {
                traces.push((v.name.clone(), t));
            }
        }
        let mut res: Vec<bumper_eval::LogResult> = results.into_iter().filter_map(|r| r.ok()).collect();
        let ev = bumper_eval::evaluate(&res, &bumper_eval::BodyMap::new(&model, &cfg.isolation));
        res.clear();
        println!(
            "{:<34} success {:5.1} % (onset {:5.1} %)  precision {:5.1} %  delay {:6.1} ms  id. error {:5.1} % (raw {:5.1} %)  ({:.1} s)",
            v.name,
            100.0 * ev.overall.success_rate.unwrap_or(0.0),
            100.0 * ev.overall.onset_success_rate.unwrap_or(0.0),
            100.0 * ev.overall.precision.unwrap_or(0.0),
            ev.overall.delay_ms.median.unwrap_or(f64::NAN),
            ev.overall.force_error_pct.median.unwrap_or(f64::NAN),
            ev.overall.raw_force_error_pct.median.unwrap_or(f64::NAN),
            clock.elapsed().as_secs_f64()
        );
        evals.push((v, ev));
    }
    // Appendix E-1-2: detection on forces vs on the arm's joint torques, on the arm collisions.
    let mut extra: Vec<(String, bumper_eval::Evaluation)> = Vec::new();
    if let Some(cfg) = &base_tuned {
        let bodies = bumper_eval::BodyMap::new(&model, &cfg.isolation);
        let run = bumper_eval::RunOptions::default();
        let mut forces: Vec<bumper_eval::LogResult> =
            run_all(&vsrc, &model, cfg, &BatchOptions { run: run.clone(), read: read.clone(), ..Default::default() })
                .into_iter()
                .filter_map(|r| r.ok())
                .collect();
        let mut torques: Vec<bumper_eval::LogResult> = bumper_eval::batch::par_map(&vsrc, 0, |s| {
            bumper_eval::compare::torque_detection(s, &model, cfg, &read, &run)
        })
        .into_iter()
        .flatten()
        .filter_map(|r| r.ok())
        .collect();
        for r in forces.iter_mut().chain(torques.iter_mut()) {
            bumper_eval::compare::restrict_to_group(r, &bodies, "arm");
        }
        for (name, res) in
            [("arm collisions: detection on forces", &forces), ("arm collisions: detection on joint torques", &torques)]
        {
            let ev = bumper_eval::evaluate(res, &bodies);
            println!(
                "{:<44} success {:5.1} % (onset {:5.1} %)  precision {:5.1} %  delay {:6.1} ms",
                name,
                100.0 * ev.overall.success_rate.unwrap_or(0.0),
                100.0 * ev.overall.onset_success_rate.unwrap_or(0.0),
                100.0 * ev.overall.precision.unwrap_or(0.0),
                ev.overall.delay_ms.median.unwrap_or(f64::NAN)
            );
            extra.push((name.to_string(), ev));
        }
    }
    let methods: Vec<bumper_eval::report::MethodResult> = evals
        .iter()
        .map(|(v, e)| bumper_eval::report::MethodResult { name: v.name.clone(), eval: e })
        .chain(extra.iter().map(|(n, e)| bumper_eval::report::MethodResult { name: n.clone(), eval: e }))
        .collect();
    let context = vec![
        format!("robot: {} (nv = {}); base configuration: {}", model.name, model.nv, args.robot.config.as_deref().unwrap_or("the thesis's default")),
        format!(
            "{} tuning logs, {} validation logs (every {}-th); constant thresholds of each variant tuned on the tuning logs (margin {}), metrics on the validation logs",
            tuning.len(),
            validation.len(),
            k,
            args.margin
        ),
        "dynamic thresholds keep their Table D-7/D-8 parameters (their trotting set is tuned like the constant ones would be: not at all)".into(),
        "the last two rows (Appendix E-1-2): on the arm collisions only, the tuned thesis pipeline's detection on forces vs a conventional detector on the band-passed arm joint torques with the tuned isolation thresholds".into(),
    ];
    let mut report = bumper_eval::report::compare_report(&methods, &context);
    // Figures: boxplots per scenario and method (Figs. 6, 8, 9), estimator comparison (Fig. 7).
    let boxes = |group: &str, f: fn(&bumper_eval::metrics::CollisionRecord) -> Option<f64>| -> Vec<BoxGroup> {
        let mut out: Vec<BoxGroup> = Vec::new();
        for (v, e) in
            evals.iter().filter(|(v, _)| v.group == group || (group == "filter" && v.name == "continuous MBO"))
        {
            bumper_eval::plot::push_by_scenario(&mut out, &e.collisions, &v.name, f);
        }
        out
    };
    type Pick = fn(&bumper_eval::metrics::CollisionRecord) -> Option<f64>;
    let specs: [(&str, &str, &str, &str, Pick); 4] = [
        ("delay_estimators", "Detection delay per estimator", "delay (ms)", "estimator", |c| c.delay_ms),
        ("error_estimators", "Identification error per estimator", "peak error (%)", "estimator", |c| {
            c.force_error_pct
        }),
        ("delay_filters", "Detection delay per filter / detector", "delay (ms)", "filter", |c| c.delay_ms),
        ("time_span_filters", "Time-span error per filter / detector", "time-span error (%)", "filter", |c| {
            c.time_span_error_pct
        }),
    ];
    for (file, title, y, group, f) in specs {
        bumper_eval::plot::boxplot_figure(&pdir.join(file), title, y, &boxes(group, f))?;
    }
    let mut figures = vec!["delay_estimators", "error_estimators", "delay_filters", "time_span_filters"];
    if let (Some(g), Some(gt)) = (&first_gt, &gt_trace) {
        let mut series = vec![Series { name: "ground truth |F|", t: &gt.t, y: &gt.gt }];
        for (name, t) in &traces {
            series.push(Series { name, t: &t.t, y: &t.force[0] });
        }
        bumper_eval::plot::lines_figure(
            &pdir.join("estimators"),
            &format!("Estimated force magnitude per estimator ({})", g.label),
            "|F_ext| of the arm hypothesis (N)",
            &series,
            (g.start - 1.0, g.end + 1.5),
        )?;
        figures.push("estimators");
    }
    report.push_str("\n## Figures\n\n");
    for f in figures {
        report.push_str(&format!("![{f}](plots/{f}.svg)\n\n"));
    }
    std::fs::write(out.join("compare.md"), report)?;
    let json: serde_json::Map<String, serde_json::Value> = evals
        .iter()
        .map(|(v, e)| (v.name.clone(), e))
        .chain(extra.iter().map(|(n, e)| (n.clone(), e)))
        .map(|(n, e)| (n, serde_json::to_value(e).unwrap_or_default()))
        .collect();
    std::fs::write(out.join("compare.json"), serde_json::to_string_pretty(&json)?)?;
    println!("wrote {}/compare.md, compare.json, plots/", args.out);
    Ok(ExitCode::SUCCESS)
}

fn cmd_bench(args: &BenchArgs) -> Result<ExitCode> {
    let (model, cfg, columns) =
        load_robot_and_config(&args.robot.urdf, args.robot.floating_base, args.robot.config.as_deref())?;
    if let Some(log) = &args.log {
        if log == bumper_io::STDIN_ARG {
            bail!("--log -: a replay reads its log from a file, not from standard input");
        }
        let read = bumper_io::ReadOptions { columns, ..Default::default() };
        warn_fixed_base(&model, std::slice::from_ref(log), &read);
        let reader = bumper_io::LogReader::open(log, &model, read)?;
        let report = bumper_eval::bench::replay(reader, &model, &cfg, args.warm_up)?;
        if report.ticks == 0 {
            bail!("{log}: no data rows to replay (a header only)");
        }
        if args.json {
            print_json(&report)?;
        } else {
            print!("{}", report.to_text());
        }
        return Ok(ExitCode::SUCCESS);
    }
    let report = bumper_eval::bench::bench(&model, &cfg, args.ticks.max(100))?;
    if args.json {
        print_json(&report)?;
    } else {
        print!("{}", report.to_text());
    }
    Ok(ExitCode::SUCCESS)
}
