//! The `coplan` command line: parses arguments, calls the library, maps outcomes to exit codes
//! (0 success, 2 bad input, 3 no secure plan / attack or violation found, 4 not implemented yet).

use clap::{Parser, Subcommand};
use coplan::pipeline::{PlanEvent, ScheduleResult, ScheduleStep};
use coplan::plan::{same_file, write_atomic, write_atomic_all, PlanFile};
use coplan::scenario::{Formulation, InputError, Scenario};
use coplan::solve::{admm::Decomposition, Settings};
use coplan::verify::attack::Witness;
use std::fmt::Write as _;
use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::sync::atomic::{AtomicBool, Ordering};

/// Set when a message could not be written to standard error (a full device, a closed pipe):
/// the run still finishes its work, and [`main`] then ends with exit status 2.
static STDERR_FAILED: AtomicBool = AtomicBool::new(false);

/// `eprintln!` that never panics (the standard one does when standard error cannot be written):
/// a failed write sets [`STDERR_FAILED`]. Every message of the command line goes through it.
macro_rules! eprintln {
    ($($arg:tt)*) => {{
        use std::io::Write as _;
        if writeln!(std::io::stderr(), $($arg)*).is_err() {
            STDERR_FAILED.store(true, Ordering::Relaxed);
        }
    }};
}

/// coplan's exit statuses (docs/formats.md, "Command line").
#[derive(Clone, Copy, Debug)]
enum Exit {
    /// Secure and every constraint met; or the command did its job.
    Success = 0,
    /// A bug in coplan (e.g. a generated scenario that does not load).
    Internal = 1,
    /// Bad input: one message naming the file, the field and the problem; nothing written.
    BadInput = 2,
    /// No secure plan, an attack or a violated constraint found, no schedule exists.
    NotSecure = 3,
}

impl From<Exit> for ExitCode {
    fn from(e: Exit) -> Self {
        ExitCode::from(e as u8)
    }
}

#[derive(Parser)]
#[command(
    name = "coplan",
    version,
    about = "Secure multi-robot trajectory planning with co-observations and reachability constraints (Yang & Tron)"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Optimize the trajectories of a scenario, verify them, write the plan.
    #[command(
        after_help = "Examples:\n  coplan plan scenarios/paper.toml -o plan.json --figure plan.svg\n  coplan plan scenarios/paper.toml --no-reachability -o attackable.json\n\nExit status: 0 secure and every constraint met; 3 no secure plan found (the plan is\nwritten anyway, its solver block says why); 2 bad input (nothing is written)."
    )]
    Plan(PlanArgs),
    /// Check every constraint of a plan and search for undetected attacks in three models.
    #[command(
        after_help = "Examples:\n  coplan verify scenarios/paper.toml plan.json\n  coplan verify scenarios/paper.toml plan.json --strict --attacks attacks.json\n\nThe verdict uses the free-space model (the paper's) and, with --strict, the strict sensing\nmodel too; the obstacle-aware model is reported (it can only be more permissive)."
    )]
    Verify(VerifyArgs),
    /// The grid co-observation schedule planner alone (SAT): paths and a secure schedule.
    #[command(
        after_help = "Examples:\n  coplan schedule scenarios/paper_unscheduled.toml -o schedule.json\n  coplan schedule scenarios/paper_unscheduled.toml --suggest-sensors\n  coplan plan scenarios/paper.toml --init schedule.json\n\nExit status: 0 a secure schedule was found, 3 none exists within the horizon (with\n--suggest-sensors the fewest extra sensor observations that would make one are printed), 2 bad input."
    )]
    Schedule(ScheduleArgs),
    /// Generate a scenario around a planted plan that meets every constraint (feasible by
    /// construction).
    #[command(
        after_help = "Families: corridor, lanes, patrol, sensors, passage, drones3d, exploration,\nfixed-windows, wide-windows, walls, floors. The same family and seed give the same scenario everywhere.\n\nExamples:\n  coplan generate lanes --seed 7 -o lanes7.toml --planted lanes7-planted.json\n  coplan verify lanes7.toml lanes7-planted.json\n  coplan plan lanes7.toml -o lanes7-plan.json"
    )]
    Generate(GenerateArgs),
    /// Export a plan for other tools: CSV rows, or ROS 2 nav_msgs/Path messages (JSON).
    #[command(
        after_help = "Examples:\n  coplan export scenarios/paper.toml plan.json --csv -o plan.csv\n  coplan export scenarios/paper.toml plan.json --ros-path --frame map -o paths.json\n\nExit status: 0 written, 2 bad input."
    )]
    Export(ExportArgs),
    /// Draw a plan: SVG, PNG (rasterized with an embedded font) or animated HTML.
    #[command(
        after_help = "Examples:\n  coplan render scenarios/paper.toml plan.json -o plan.svg\n  coplan render scenarios/paper.toml plan.json -o plan.png\n  coplan verify scenarios/paper.toml plan.json --attacks attacks.json; coplan render scenarios/paper.toml plan.json --attacks attacks.json -o attacks.html"
    )]
    Render(RenderArgs),
    /// Turn a ROS map (map.yaml + PGM occupancy image) into a boundary and convex obstacles.
    #[command(
        name = "import-map",
        after_help = "Examples:\n  coplan import-map map.yaml -o world.toml\n  coplan import-map map.yaml --into robots.toml -o scenario.toml\n  coplan import-map map.yaml --coarsen 4 --unknown free --into robots.toml -o scenario.toml\n\nOccupied cells become disjoint rectangles (their union is exactly the occupied cells;\n--coarsen K merges K x K blocks first, covering every occupied cell with fewer obstacles).\nUnknown cells are obstacles unless --unknown free. With --into, the map's obstacles are\nappended to the scenario's, its outline becomes the boundary unless the scenario has one,\nand the result is checked by loading it. Exit status: 0 written, 2 bad input."
    )]
    ImportMap(ImportMapArgs),
    /// Watch a running fleet: read sighting reports and raise an alarm as soon as a scheduled
    /// observation is missed or a forbidden zone was within an agent's reach unnoticed.
    #[command(
        after_help = "Reports: CSV with the header `t,observer,agent,x,y` (`,z` in 3-D), one row per sighting\n(observer: an agent, sensor:K, a sensor's name, or base), in time order; `-` reads standard\ninput line by line as it arrives. Alarms go to standard output as they become known, one\nline each starting with ALARM; a summary line ends the run (docs/monitor.md).\n\nExamples:\n  coplan export scenarios/paper.toml plan.json --reports -o reports.csv\n  coplan monitor scenarios/paper.toml plan.json reports.csv\n  fleet-manager | coplan monitor scenarios/paper.toml plan.json - --deviation 0.5\n\nExit status: 0 no alarm, 3 an alarm was raised, 2 bad input (the line and field named)."
    )]
    Monitor(MonitorArgs),
}

/// The arguments of `coplan monitor`.
#[derive(clap::Args)]
struct MonitorArgs {
    /// The scenario file (TOML, or JSON by its `.json` extension).
    scenario: PathBuf,
    /// The plan file (JSON) the fleet follows.
    plan: PathBuf,
    /// The sighting reports (CSV), or `-` for standard input.
    reports: String,
    /// Also raise an alarm for a sighting farther than this from the plan, metres.
    #[arg(long, value_name = "M")]
    deviation: Option<f64>,
}

/// The arguments of `coplan import-map`.
#[derive(clap::Args)]
struct ImportMapArgs {
    /// The map's YAML file (map_server's format: image, resolution, origin, negate,
    /// occupied_thresh, free_thresh, mode).
    map: PathBuf,
    /// A scenario (TOML) to add the map to; without it only the `[world]` table is written.
    #[arg(long, value_name = "SCENARIO")]
    into: Option<PathBuf>,
    /// Where to write the TOML; standard output when absent.
    #[arg(short, long)]
    output: Option<PathBuf>,
    /// What unknown cells (neither occupied nor free) are.
    #[arg(long, value_enum, default_value = "obstacle")]
    unknown: UnknownArg,
    /// Merge K x K blocks of cells first (a block is occupied when any of its cells is).
    #[arg(long, default_value_t = 1, value_name = "K")]
    coarsen: usize,
    /// The obstacles' names: PREFIX-1, PREFIX-2, ...
    #[arg(long, default_value = "map")]
    prefix: String,
}

/// `--unknown`: unknown map cells.
#[derive(Clone, Copy, clap::ValueEnum)]
enum UnknownArg {
    /// Unknown cells are obstacles (nobody has seen that space).
    Obstacle,
    /// Unknown cells are free.
    Free,
}

/// `--formulation`: the reachability constraints' formulation.
#[derive(Clone, Copy, clap::ValueEnum)]
enum FormulationArg {
    /// The paper's ellipse maps (Householder rotation, point-to-ellipse projections).
    Paper,
    /// The exact focal-sum map (coplan's default).
    Focal,
}

/// `--decomposition`: how ADMM's x-update treats the agents.
#[derive(Clone, Copy, clap::ValueEnum)]
enum DecompositionArg {
    /// Per agent when there are at least 8,000 free variables (agents × (steps − 1) × dim)
    /// and, for ADMM, no separation couples the agents; else coupled.
    Auto,
    /// One factorization of the whole system.
    Coupled,
    /// One factorization per agent, the co-observations split (in parallel).
    PerAgent,
}

/// The arguments of `coplan plan`.
#[derive(clap::Args)]
struct PlanArgs {
    /// The scenario file (TOML, or JSON by its `.json` extension).
    scenario: PathBuf,
    /// Where to write the plan (JSON); `-` for standard output.
    #[arg(short, long, default_value = "plan.json")]
    output: String,
    /// Also write a figure of the plan (.svg, .png or .html).
    #[arg(long)]
    figure: Option<PathBuf>,
    /// Start from this plan's (or schedule's) trajectories instead of straight lines. A
    /// re-plan after a small change (a moved goal, a new zone): the refinement runs from it,
    /// first moving only the agents whose start or goal moved or whose constraints it breaks
    /// (and their schedule partners), then every agent, and ADMM only when that does not reach
    /// the tolerance. A plan that meets every constraint with the same starts and goals is
    /// kept as it is.
    #[arg(long)]
    init: Option<PathBuf>,
    /// Drop the reachability constraints (for comparison).
    #[arg(long)]
    no_reachability: bool,
    /// Override `[security] formulation`.
    #[arg(long, value_enum)]
    formulation: Option<FormulationArg>,
    /// How ADMM's x-update and the refinement's SOCPs treat the agents: solved whole, or one
    /// block per agent with the co-observations split, in parallel (the plan's
    /// `solver.decomposition` and `solver.refinement_decomposition` say which ran).
    #[arg(long, value_enum, default_value = "auto")]
    decomposition: DecompositionArg,
    /// Constraint tolerance of the final audit, metres.
    #[arg(long, default_value_t = 1e-4)]
    tol: f64,
    /// Wall-clock limit of the optimizer, seconds.
    #[arg(long)]
    time_limit: Option<f64>,
    /// ADMM iteration limit.
    #[arg(long, default_value_t = 2000)]
    max_iterations: usize,
    /// ADMM carries an obstacle or reachability constraint only where the trajectories come
    /// within this many metres of it (the refinement and the audit check every one); `inf`
    /// carries all. Default: ten steps at the fastest agent's top speed.
    #[arg(long, value_name = "METRES")]
    screening: Option<f64>,
    /// Print nothing but the summary.
    #[arg(short, long)]
    quiet: bool,
    /// Print the residuals of every iteration, and at the end where the optimizer's time went
    /// (to standard error).
    #[arg(short, long)]
    verbose: bool,
}

/// The arguments of `coplan verify`.
#[derive(clap::Args)]
struct VerifyArgs {
    /// The scenario file (TOML, or JSON by its `.json` extension).
    scenario: PathBuf,
    /// The plan file (JSON): `coplan plan`'s, or trajectories from another planner.
    plan: PathBuf,
    /// Tolerance of every constraint check, metres.
    #[arg(long, default_value_t = 1e-4)]
    tol: f64,
    /// Machine-readable report on standard output.
    #[arg(long)]
    json: bool,
    /// Also require security when an observation only proves the agent within the
    /// observer's radius.
    #[arg(long)]
    strict: bool,
    /// Straight segments between steps that cut an obstacle are errors (the default; kept
    /// for scripts that pass it).
    #[arg(long, conflicts_with = "allow_segments")]
    segments: bool,
    /// Report straight segments through obstacles as warnings only (check the steps alone).
    #[arg(long)]
    allow_segments: bool,
    /// Every check and every interval (default: a summary per kind, every failure, every
    /// attack).
    #[arg(short, long)]
    verbose: bool,
    /// Write every attack found, with its witness path, to this JSON file.
    #[arg(long)]
    attacks: Option<PathBuf>,
}

/// The arguments of `coplan schedule`.
#[derive(clap::Args)]
struct ScheduleArgs {
    /// The scenario file (TOML, or JSON by its `.json` extension).
    scenario: PathBuf,
    /// Where to write the schedule (JSON); standard output when absent.
    #[arg(short, long)]
    output: Option<PathBuf>,
    /// When no secure schedule exists, search for the fewest extra sensor observations.
    #[arg(long)]
    suggest_sensors: bool,
    /// Stop the search after this many seconds (exit 3, no schedule and no proof).
    #[arg(long)]
    time_limit: Option<f64>,
}

/// The arguments of `coplan generate`.
#[derive(clap::Args)]
struct GenerateArgs {
    /// The family of scenarios.
    family: String,
    /// The seed (any unsigned integer).
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Where to write the scenario (TOML); standard output when absent.
    #[arg(short, long)]
    output: Option<PathBuf>,
    /// Also write the planted plan (trajectories only) to this file.
    #[arg(long)]
    planted: Option<PathBuf>,
}

/// The arguments of `coplan export`.
#[derive(clap::Args)]
struct ExportArgs {
    /// The scenario file (TOML, or JSON by its `.json` extension).
    scenario: PathBuf,
    /// The plan file (JSON): `coplan plan`'s, or trajectories from another planner.
    plan: PathBuf,
    /// CSV: `agent,t,x,y[,z]`, one row per agent and step.
    #[arg(
        long,
        conflicts_with_all = ["ros_path", "reports"],
        required_unless_present_any = ["ros_path", "reports"]
    )]
    csv: bool,
    /// One nav_msgs/Path per agent (JSON object keyed by agent name), stamped at every step.
    #[arg(long, conflicts_with = "reports")]
    ros_path: bool,
    /// The honest sighting reports of the plan (CSV for `coplan monitor`): every observation
    /// the verifier counts, at the planned position, in time order.
    #[arg(long)]
    reports: bool,
    /// The frame_id of the ROS messages.
    #[arg(long, default_value = "map")]
    frame: String,
    /// Where to write; standard output when absent.
    #[arg(short, long)]
    output: Option<PathBuf>,
}

/// The arguments of `coplan render`.
#[derive(clap::Args)]
struct RenderArgs {
    /// The scenario file (TOML, or JSON by its `.json` extension).
    scenario: PathBuf,
    /// The plan file (JSON): `coplan plan`'s, or trajectories from another planner.
    plan: PathBuf,
    /// The figure: .svg, .png or .html.
    #[arg(short, long)]
    output: PathBuf,
    /// Draw the witness paths of this attacks file (from `coplan verify --attacks`).
    #[arg(long)]
    attacks: Option<PathBuf>,
    /// Width of a PNG in pixels (default: twice the SVG's width).
    #[arg(long)]
    width: Option<u32>,
}

/// Witness paths of an attacks file (`docs/formats.md`).
fn read_attacks(path: &Path, dim: usize) -> Result<Vec<Witness>, InputError> {
    let file = path.display().to_string();
    let text = std::fs::read_to_string(path)
        .map_err(|e| InputError::new(&file, "-", format!("cannot read the file: {e}")))?;
    let v: serde_json::Value = serde_json::from_str(&text)
        .map_err(|e| InputError::new(&file, "-", format!("JSON syntax error: {e}")))?;
    let list = v["attacks"]
        .as_array()
        .ok_or_else(|| InputError::new(&file, "attacks", "missing list"))?;
    let mut out = Vec::new();
    for (i, a) in list.iter().enumerate() {
        let w = a["witness"].as_array().ok_or_else(|| {
            InputError::new(&file, format!("attacks[{i}].witness"), "missing list")
        })?;
        let mut pts = Vec::new();
        for (k, p) in w.iter().enumerate() {
            let c: Vec<f64> = p["position"]
                .as_array()
                .map(|c| c.iter().filter_map(|x| x.as_f64()).collect())
                .unwrap_or_default();
            if c.len() != dim {
                return Err(InputError::new(
                    &file,
                    format!("attacks[{i}].witness[{k}].position"),
                    format!("needs {dim} numbers"),
                ));
            }
            let t = p["t"].as_f64().filter(|t| t.is_finite()).ok_or_else(|| {
                InputError::new(
                    &file,
                    format!("attacks[{i}].witness[{k}].t"),
                    "needs a finite time",
                )
            })?;
            let q = coplan::geometry::Vec3::new(c[0], c[1], c.get(2).copied().unwrap_or(0.0));
            pts.push((t, q));
        }
        out.push(pts);
    }
    Ok(out)
}

fn input_error(e: &InputError) -> ExitCode {
    eprintln!("error: {e}");
    Exit::BadInput.into()
}

fn load(path: &Path) -> Result<Scenario, ExitCode> {
    let s = Scenario::from_file(path).map_err(|e| input_error(&e))?;
    for w in s.warnings() {
        eprintln!("warning: {}: {w}", path.display());
    }
    Ok(s)
}

/// The default report of `coplan verify`: per constraint kind the count, the failures and the
/// worst margin; the same for the reachability intervals in each model.
fn summarize(out: &mut String, report: &coplan::verify::Report, strict: bool) {
    let mut kinds: Vec<&str> = Vec::new();
    for c in &report.checks {
        if !kinds.contains(&c.kind) {
            kinds.push(c.kind);
        }
    }
    for k in kinds {
        let of_kind: Vec<&coplan::verify::Check> =
            report.checks.iter().filter(|c| c.kind == k).collect();
        let failed = of_kind.iter().filter(|c| !c.ok).count();
        let worst = of_kind
            .iter()
            .map(|c| c.margin)
            .fold(f64::INFINITY, f64::min);
        let _ = writeln!(
            out,
            "{} {k:<20} {:>6} checked, {failed} failed, worst margin {:+.3e} m",
            if failed == 0 { "ok  " } else { "FAIL" },
            of_kind.len(),
            worst + 0.0
        );
    }
    let n = report.intervals.len();
    let bad = |m: fn(&coplan::verify::Interval) -> f64| {
        report.intervals.iter().filter(|i| m(i) <= 0.0).count()
    };
    let (free, obst, strict_bad) = (
        bad(|i| i.focal_margin),
        bad(|i| i.obstacle_margin),
        bad(|i| i.strict_margin),
    );
    let _ = writeln!(
        out,
        "{} reachability         {n:>6} intervals: free {free} reachable (worst {:+.4} m), obstacles {obst} (worst {:+.4} m), strict {strict_bad} (worst {:+.4} m{})",
        if free == 0 && (!strict || strict_bad == 0) { "ok  " } else { "FAIL" },
        report.worst_margin() + 0.0,
        report.worst_obstacle_margin() + 0.0,
        report.worst_strict_margin() + 0.0,
        if strict { "" } else { ", not part of the verdict without --strict" }
    );
}

/// Refuses two outputs of one command that are the same file (one would be lost).
fn refuse_same_output(flags: [&str; 2], a: &Path, b: &Path) -> Result<(), ExitCode> {
    if same_file(a, b) {
        eprintln!(
            "error: {}: {} and {} name the same file; one of the two outputs would be lost",
            b.display(),
            flags[0],
            flags[1]
        );
        return Err(Exit::BadInput.into());
    }
    Ok(())
}

/// Refuses an output path that would overwrite one of the inputs.
fn refuse_overwrite(flag: &str, out: &Path, inputs: &[&Path]) -> Result<(), ExitCode> {
    match inputs.iter().find(|i| same_file(out, i)) {
        Some(i) => {
            eprintln!(
                "error: {}: {flag}: would overwrite the input {}; choose another output file",
                out.display(),
                i.display()
            );
            Err(Exit::BadInput.into())
        }
        None => Ok(()),
    }
}

/// Checks a figure path's extension before any work is done.
fn figure_extension(flag: &str, path: &Path) -> Result<String, ExitCode> {
    let ext = path
        .extension()
        .and_then(|e| e.to_str())
        .unwrap_or("")
        .to_ascii_lowercase();
    if ext == "png" && !cfg!(feature = "png") {
        eprintln!(
            "error: {}: {flag}: {}",
            path.display(),
            coplan::render::RenderError::NoPng
        );
        Err(Exit::BadInput.into())
    } else if ["svg", "png", "html"].contains(&ext.as_str()) {
        Ok(ext)
    } else {
        eprintln!(
            "error: {}: {flag}: unsupported figure type {:?} (expected .svg, .png or .html)",
            path.display(),
            ext
        );
        Err(Exit::BadInput.into())
    }
}

/// Writes to standard output; a closed or full output is an error (exit 2), not a panic.
fn emit(text: &str) -> Result<(), ExitCode> {
    use std::io::Write;
    let mut out = std::io::stdout().lock();
    out.write_all(text.as_bytes())
        .and_then(|_| out.flush())
        .map_err(|e| {
            eprintln!("error: standard output: cannot write: {e}");
            Exit::BadInput.into()
        })
}

/// `--tol` when the audit accepts it for `s` ([`coplan::verify::checked_tolerance`]).
fn checked_tolerance(s: &Scenario, tol: f64) -> Result<f64, ExitCode> {
    coplan::verify::checked_tolerance(s, tol).map_err(|e| {
        eprintln!("error: --tol: {e}");
        Exit::BadInput.into()
    })
}

/// Writes every output or none ([`write_atomic_all`]); the error names the one that failed.
fn write_outputs(outputs: &[(&Path, &[u8])]) -> Result<(), ExitCode> {
    write_atomic_all(outputs).map_err(|(path, e)| {
        eprintln!("error: {}: cannot write: {e}", path.display());
        Exit::BadInput.into()
    })
}

fn write_output(path: &Path, data: &[u8]) -> Result<(), ExitCode> {
    write_atomic(path, data).map_err(|e| {
        eprintln!("error: {}: cannot write: {e}", path.display());
        Exit::BadInput.into()
    })
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let code = match cli.command {
        Command::Plan(args) => plan_command(args),
        Command::Verify(args) => verify_command(args),
        Command::Schedule(args) => schedule_command(args),
        Command::Generate(args) => generate_command(args),
        Command::Export(args) => export_command(args),
        Command::Render(args) => render_command(args),
        Command::ImportMap(args) => import_map_command(args),
        Command::Monitor(args) => monitor_command(args),
    };
    // a verdict or an error the user could not read is not a success
    if STDERR_FAILED.load(Ordering::Relaxed) {
        return Exit::BadInput.into();
    }
    code
}

/// `coplan plan`: check the outputs, load, schedule, optimize, write, summarize.
fn plan_command(args: PlanArgs) -> ExitCode {
    match run_plan(&args) {
        Ok(code) | Err(code) => code,
    }
}

fn run_plan(args: &PlanArgs) -> Result<ExitCode, ExitCode> {
    check_plan_outputs(args)?;
    let mut s = load(&args.scenario)?;
    checked_tolerance(&s, args.tol)?;
    let settings = plan_settings(&s, args)?;
    let init = match &args.init {
        Some(p) => Some(
            PlanFile::load(p, &s)
                .map_err(|e| input_error(&e))?
                .trajectories
                .concat(),
        ),
        None => None,
    };
    let planned = plan_with_progress(&mut s, &settings, init.as_deref(), args)?;
    let file = &planned.file;
    let json = file.to_json();
    // the plan and its figure are written together or not at all
    let figure = match &args.figure {
        Some(fig) => Some((
            fig.as_path(),
            coplan::render::figure(&s, file, &[], &lowercase_extension(fig)).map_err(|e| {
                eprintln!("error: {}: {e}", fig.display());
                Exit::BadInput
            })?,
        )),
        None => None,
    };
    let mut outputs: Vec<(&Path, &[u8])> = figure.iter().map(|(p, b)| (*p, &b[..])).collect();
    if args.output != "-" {
        outputs.insert(0, (Path::new(&args.output), json.as_bytes()));
    }
    write_outputs(&outputs)?;
    if args.output == "-" {
        emit(&json)?;
    }
    let block = file.solver.as_ref().expect("written above");
    eprintln!("{}", plan_summary(&s, block, &planned.report, args));
    if args.verbose {
        // how each phase of each start ended (the plan's `solver.phases`)
        for p in &block.phases {
            eprintln!("  phase: {}", phase_line(p));
        }
    }
    if let (true, Some(t)) = (args.verbose, &block.phase_seconds) {
        // where the optimizer's time went (the plan's `solver.phase_seconds`)
        eprintln!(
            "  time: initial guess {:.3} s, ADMM {:.3} s, refinement {:.3} s, dropped starts and setup {:.3} s",
            t.initial_guess, t.admm, t.refinement, t.other_starts
        );
    }
    if !planned.secure() {
        // `--quiet` is the summary line alone (the reasons are in the plan's solver block)
        if !args.quiet {
            for line in &block.diagnosis {
                eprintln!("  why: {line}");
            }
        }
        return Ok(Exit::NotSecure.into());
    }
    Ok(Exit::Success.into())
}

/// One line of `coplan plan -v` per phase: `timed admm stalled at iteration 350, violation
/// 4.9e-4 m (velocity 4.9e-4)`.
fn phase_line(p: &coplan::plan::PhaseEntry) -> String {
    let at = match (p.iteration, p.rounds) {
        (Some(i), _) => format!(" at iteration {i}"),
        (None, Some(r)) => format!(" after {r} round(s)"),
        (None, None) => String::new(),
    };
    let mut kinds: Vec<(&String, &f64)> = p.violation_by_kind.iter().collect();
    kinds.sort_by(|a, b| b.1.total_cmp(a.1));
    let kinds: Vec<String> = kinds.iter().map(|(k, v)| format!("{k} {v:.1e}")).collect();
    let kinds = if kinds.is_empty() {
        String::new()
    } else {
        format!(" ({})", kinds.join(", "))
    };
    let attempt = match p.attempt.as_str() {
        "" | "optimizer" => String::new(),
        a => format!("[{a}] "),
    };
    format!(
        "{attempt}{} {} {}{at}, violation {:.1e} m{kinds}",
        p.start, p.phase, p.stopped, p.violation
    )
}

/// Every output path is checked before the optimization, not after.
fn check_plan_outputs(args: &PlanArgs) -> Result<(), ExitCode> {
    if let Some(fig) = &args.figure {
        figure_extension("--figure", fig)?;
        let mut inputs = vec![args.scenario.as_path()];
        if args.output != "-" {
            inputs.push(Path::new(&args.output));
        }
        refuse_overwrite("--figure", fig, &inputs)?;
    }
    if args.output != "-" {
        let mut inputs = vec![args.scenario.as_path()];
        if let Some(i) = &args.init {
            inputs.push(i.as_path());
        }
        refuse_overwrite("--output", Path::new(&args.output), &inputs)?;
        if let Some(fig) = &args.figure {
            refuse_same_output(["--output", "--figure"], Path::new(&args.output), fig)?;
        }
    }
    Ok(())
}

/// The optimizer's settings: the scenario's defaults, then the command line's overrides.
fn plan_settings(s: &Scenario, args: &PlanArgs) -> Result<Settings, ExitCode> {
    let options = coplan::pipeline::PlanOptions {
        reachability: Some(!args.no_reachability),
        formulation: args.formulation.map(|f| match f {
            FormulationArg::Paper => Formulation::Paper,
            FormulationArg::Focal => Formulation::Focal,
        }),
        time_limit: args.time_limit,
        max_iterations: Some(args.max_iterations),
        screening: args.screening,
        tolerance: Some(args.tol),
        decomposition: Some(match args.decomposition {
            DecompositionArg::Auto => Decomposition::Auto,
            DecompositionArg::Coupled => Decomposition::Coupled,
            DecompositionArg::PerAgent => Decomposition::PerAgent,
        }),
    };
    options.settings(s).map_err(|e| {
        eprintln!("error: {e}");
        ExitCode::from(Exit::BadInput)
    })
}

/// Ticks as ranges: `[3, 4, 5, 9]` is `3-5, 9`.
fn tick_list(ticks: &[usize]) -> String {
    let mut parts: Vec<String> = Vec::new();
    let mut i = 0;
    while i < ticks.len() {
        let mut j = i;
        while j + 1 < ticks.len() && ticks[j + 1] == ticks[j] + 1 {
            j += 1;
        }
        parts.push(if j > i {
            format!("{}-{}", ticks[i], ticks[j])
        } else {
            ticks[i].to_string()
        });
        i = j + 1;
    }
    if parts.is_empty() {
        return "none".into();
    }
    parts.join(", ")
}

/// Reports what the schedule step did.
fn report_schedule_step(step: &ScheduleStep, s: &Scenario, args: &PlanArgs) {
    let quiet = args.quiet;
    match step {
        ScheduleStep::Planned(gp) => {
            if !quiet {
                eprintln!("note: no [[schedule]] in {}: the grid planner found one ({} co-observations, {} sensor observations, {} x {} grid, cell {} m) in {:.3} s", args.scenario.display(), gp.co_observations.len(), gp.sensor_observations.len(), gp.grid.nx, gp.grid.ny, gp.grid.cell, gp.seconds);
            }
        }
        ScheduleStep::Infeasible(_) if quiet => {}
        ScheduleStep::Infeasible(inf) => {
            // a proof about the grid (cell centres, whole ticks), not about the scenario: the
            // optimizer still plans with the agents observed at start and goal only, and the
            // verifier's verdict on that plan is the answer
            eprintln!("note: no [[schedule]] in {}, and the grid planner proves that none exists on its grid ({} x {} cells of {:.3} m, arrival ticks {} infeasible); the agents are observed only at start and goal, and the verifier judges that plan; `coplan schedule {} --suggest-sensors` proposes extra sensors", args.scenario.display(), inf.grid.nx, inf.grid.ny, inf.grid.cell, tick_list(&inf.infeasible), args.scenario.display());
            for coplan::schedule::Culprit { agent: a, .. } in &inf.culprits {
                eprintln!("  on the grid, {} cannot be secured", s.agents[*a].name);
            }
        }
        ScheduleStep::Unavailable(e) => {
            if !quiet {
                eprintln!("note: no [[schedule]] and no grid plan ({}: {e}); the agents are observed only at start and goal", e.field());
            }
        }
        ScheduleStep::Stopped(stop) => {
            if !quiet {
                eprintln!("note: no [[schedule]], and the grid planner stopped at its time limit after {:.3} s without a schedule; the agents are observed only at start and goal", stop.seconds);
            }
        }
        ScheduleStep::Given => {}
    }
}

/// The library's plan pipeline, reported: the schedule step, then a progress bar on a terminal
/// (phase, iteration, residuals, elapsed time; nothing when standard error is not a terminal),
/// or every iteration with `--verbose`.
fn plan_with_progress(
    s: &mut Scenario,
    settings: &Settings,
    init: Option<&[coplan::geometry::Vec3]>,
    args: &PlanArgs,
) -> Result<coplan::pipeline::Planned, ExitCode> {
    let show = !args.quiet && !args.verbose && std::io::stderr().is_terminal();
    let bar = if show {
        let total = (settings.admm.max_iterations + settings.admm.max_polish_iterations) as u64;
        let bar = indicatif::ProgressBar::new(total);
        bar.set_style(
            indicatif::ProgressStyle::with_template(
                "{spinner} {prefix:>6} [{bar:30}] {pos:>5}/{len} {msg} {elapsed_precise}",
            )
            .expect("a valid template")
            .progress_chars("=> "),
        );
        bar.enable_steady_tick(std::time::Duration::from_millis(120));
        bar
    } else {
        indicatif::ProgressBar::hidden()
    };
    let planned = coplan::pipeline::plan(s, settings, init, args.tol, |event| {
        let p = match event {
            PlanEvent::Scheduled(step, s) => return report_schedule_step(step, s, args),
            PlanEvent::Iteration(p) => p,
        };
        if args.verbose {
            eprintln!(
                "{:>6} {:>5} primal {:.2e} dual {:.2e} violation {:.2e} rho {:.1e} objective {:.4}",
                p.phase, p.iteration, p.primal, p.dual, p.violation, p.rho, p.objective
            );
        } else if show && p.iteration % 10 == 0 {
            bar.set_prefix(p.phase);
            bar.set_position(p.iteration as u64);
            bar.set_message(format!(
                "primal {:.1e} dual {:.1e} violation {:.1e} objective {:.4}",
                p.primal, p.dual, p.violation, p.objective
            ));
        }
    });
    bar.finish_and_clear();
    planned.map_err(|e| {
        eprintln!("error: the optimizer failed: {e}");
        Exit::NotSecure.into()
    })
}

/// The one-line summary of `coplan plan`.
fn plan_summary(
    s: &Scenario,
    block: &coplan::plan::SolverBlock,
    report: &coplan::verify::Report,
    args: &PlanArgs,
) -> String {
    // the violation of the scenario as written (what the verdict judges); the optimizer's own
    // figure, of its tightened limits, only when it fell short of them
    let tightened = if block.converged {
        String::new()
    } else {
        format!(
            " ({:.1e} m of the optimizer's tightened limits)",
            block.max_violation
        )
    };
    let reduced = match block.security_margin {
        Some(m) if m < s.security.margin => {
            format!(
                ", security margin reduced to {m:.1e} m (no plan met {:.1e} m)",
                s.security.margin
            )
        }
        _ => String::new(),
    };
    format!(
        "{}: {} ({}), objective {:.4}, {} iterations ({} polishing, {} refinement rounds), {:.3} s, max violation {:.1e} m{tightened}{reduced}, worst reachability margin {}{}{}",
        s.name, block.verdict, block.status, block.objective, block.iterations, block.polish_iterations, block.refine_rounds, block.seconds, report.max_violation(),
        match report.worst_margin() {
            m if m.is_finite() => format!("{m:.4} m"),
            _ => "n/a (no forbidden zone)".to_string(),
        },
        if args.output == "-" { String::new() } else { format!(", plan: {}", args.output) },
        args.figure.as_ref().map(|f| format!(", figure: {}", f.display())).unwrap_or_default(),
    )
}

/// A path's extension in lower case (`""` when it has none).
fn lowercase_extension(path: &Path) -> String {
    path.extension()
        .and_then(|e| e.to_str())
        .unwrap_or("")
        .to_ascii_lowercase()
}

/// `coplan verify`.
fn verify_command(args: VerifyArgs) -> ExitCode {
    match run_verify(args) {
        Ok(code) | Err(code) => code,
    }
}

fn run_verify(args: VerifyArgs) -> Result<ExitCode, ExitCode> {
    let VerifyArgs {
        scenario,
        plan,
        tol,
        json,
        strict,
        segments: _,
        allow_segments,
        verbose,
        attacks,
    } = args;
    if let Some(a) = &attacks {
        refuse_overwrite("--attacks", a, &[scenario.as_path(), plan.as_path()])?;
    }
    let mut s = load(&scenario)?;
    checked_tolerance(&s, tol)?;
    // a scenario without [[schedule]]: the same grid planner run as `coplan plan`
    // (deterministic) reconstructs the schedule, so the verdict stays derived from the
    // scenario alone
    if let ScheduleResult {
        step: ScheduleStep::Planned(gp),
        ..
    } = coplan::pipeline::schedule_if_needed(&mut s)
    {
        eprintln!(
            "note: no [[schedule]] in {}: verifying against the grid planner's schedule ({} co-observations, {} sensor observations), as `coplan plan` uses it",
            scenario.display(),
            gp.co_observations.len(),
            gp.sensor_observations.len()
        );
    }
    let loaded = PlanFile::load(&plan, &s).map_err(|e| input_error(&e))?;
    let report = coplan::verify::audit(&s, &loaded, tol);
    if let Some(path) = &attacks {
        let body = coplan::verify::json::AttacksFile::new(&s, &report);
        let text = serde_json::to_string_pretty(&body).expect("serializes") + "\n";
        write_output(path, text.as_bytes())?;
    }
    let constraints_ok = if allow_segments {
        report.constraints_ok_at_steps()
    } else {
        report.constraints_ok()
    };
    let secure = report.secure() && (!strict || report.secure_strict());
    let out = if json {
        let body = coplan::verify::json::ReportJson::new(&s, &report, constraints_ok, secure);
        serde_json::to_string_pretty(&body).expect("serializes") + "\n"
    } else {
        let mut out = String::new();
        if !verbose {
            summarize(&mut out, &report, strict);
        }
        write_checks_and_intervals(&mut out, &s, &report, verbose, strict);
        write_attacks(&mut out, &s, &report, strict, verbose);
        if allow_segments {
            for c in &report.segment_crossings {
                let _ = writeln!(out, "warn {} (allowed by --allow-segments)", c.describe(&s));
            }
        }
        out
    };
    emit(&out)?;
    Ok(verdict(
        &report,
        constraints_ok && secure,
        strict,
        allow_segments,
        attacks.is_some(),
    ))
}

/// Every failed check and insecure interval (with `--verbose`, every one).
fn write_checks_and_intervals(
    out: &mut String,
    s: &Scenario,
    report: &coplan::verify::Report,
    verbose: bool,
    strict: bool,
) {
    for c in report.checks.iter().filter(|c| verbose || !c.ok) {
        let _ = writeln!(
            out,
            "{} {:<16} {:<50} margin {:+.3e}",
            if c.ok { "ok  " } else { "FAIL" },
            c.kind,
            c.label,
            c.margin + 0.0 // never `-0.000e0`
        );
    }
    for i in report
        .intervals
        .iter()
        .filter(|i| verbose || i.focal_margin <= 0.0 || (strict && i.strict_margin <= 0.0))
    {
        let note = if i.focal_margin <= 0.0 && i.obstacle_margin > 0.0 && i.obstacle_proven {
            "  (safe only thanks to obstacles)"
        } else {
            ""
        };
        let _ = writeln!(
    out,
                   "{} reachability     {} steps {}-{}  margin free {:+.4}  obstacles {:+.4}{}  strict {:+.4}{}",
                   if i.focal_margin > 0.0 && (!strict || i.strict_margin > 0.0) { "ok  " } else { "FAIL" },
                   s.agents[i.agent].name, i.from_step, i.to_step, i.focal_margin, i.obstacle_margin,
                   if i.obstacle_proven { "" } else { " (unproven)" }, i.strict_margin, note
               );
    }
}

/// The attacks found: the verdict's models first, the others under their own heading.
fn write_attacks(
    out: &mut String,
    s: &Scenario,
    report: &coplan::verify::Report,
    strict: bool,
    verbose: bool,
) {
    use coplan::verify::attack::Model;
    // the verdict's models in full; the others summarized (each listed with --verbose)
    let in_verdict = |m: Model| m == Model::Free || (strict && m == Model::Strict);
    for a in report.attacks.iter().filter(|a| in_verdict(a.model)) {
        write_attack(out, s, a, "ATTACK");
    }
    let others: Vec<&coplan::verify::Attack> = report
        .attacks
        .iter()
        .filter(|a| !in_verdict(a.model))
        .collect();
    if others.is_empty() {
        return;
    }
    let _ = writeln!(
        out,
        "other models (not part of the verdict; --strict adds the strict one):"
    );
    if verbose {
        for a in others {
            write_attack(out, s, a, "  possible");
        }
        return;
    }
    for model in [Model::Obstacles, Model::Strict] {
        let of: Vec<_> = others.iter().filter(|a| a.model == model).collect();
        if of.is_empty() {
            continue;
        }
        let mut agents: Vec<&str> = Vec::new();
        for a in &of {
            let name = s.agents[a.agent].name.as_str();
            if !agents.contains(&name) {
                agents.push(name);
            }
        }
        let more = agents.len().saturating_sub(10);
        agents.truncate(10);
        let by = if more > 0 {
            format!("{} and {more} more", agents.join(", "))
        } else {
            agents.join(", ")
        };
        let _ = writeln!(
            out,
            "  [{}] {} possible attack(s) by {by} (--verbose lists each with its witness path)",
            model.as_str(),
            of.len()
        );
    }
}

/// One attack line: who reaches which zone between which observations, and the witness path.
fn write_attack(out: &mut String, s: &Scenario, a: &coplan::verify::Attack, tag: &str) {
    let pts: Vec<String> = a
        .witness
        .iter()
        .map(|(t, p)| {
            let z = if s.dim == 3 {
                format!(", {:.3}", p.z)
            } else {
                String::new()
            };
            format!("t={t:.2} ({:.3}, {:.3}{z})", p.x, p.y)
        })
        .collect();
    let _ = writeln!(
        out,
        "{tag} [{}] {} reaches {} between steps {} and {}: {}",
        a.model.as_str(),
        s.agents[a.agent].name,
        s.forbidden[a.zone].name,
        a.from_step,
        a.to_step,
        pts.join(" -> ")
    );
}

/// The verdict line on standard error and the exit status.
fn verdict(
    report: &coplan::verify::Report,
    ok: bool,
    strict: bool,
    allow_segments: bool,
    attacks_written: bool,
) -> ExitCode {
    if ok {
        eprintln!(
            "secure: every constraint holds, no undetected attack in free space{} (worst margins: free {:.4} m, obstacles {:.4} m, strict {:.4} m)",
            if strict { " nor in the strict model" } else { "" },
            report.worst_margin(), report.worst_obstacle_margin(), report.worst_strict_margin()
        );
        Exit::Success.into()
    } else {
        eprintln!(
            "not secure: {} constraint(s) violated, {} attack(s) found{}",
            report
                .failures()
                .filter(|c| !allow_segments || c.kind != "segment")
                .count(),
            report
                .attacks
                .iter()
                .filter(|a| a.model == coplan::verify::attack::Model::Free
                    || (strict && a.model == coplan::verify::attack::Model::Strict))
                .count(),
            if attacks_written {
                ""
            } else {
                " (--attacks FILE writes the witnesses)"
            }
        );
        Exit::NotSecure.into()
    }
}

/// `coplan schedule`.
fn schedule_command(args: ScheduleArgs) -> ExitCode {
    let ScheduleArgs {
        scenario,
        output,
        suggest_sensors,
        time_limit,
    } = args;
    if let Some(t) = time_limit.filter(|t| !(t.is_finite() && *t > 0.0)) {
        eprintln!("error: --time-limit: {t} is not a positive number of seconds");
        return Exit::BadInput.into();
    }
    if let Some(o) = &output {
        if let Err(c) = refuse_overwrite("--output", o, &[scenario.as_path()]) {
            return c;
        }
    }
    let s = match load(&scenario) {
        Ok(s) => s,
        Err(c) => return c,
    };
    if !s.schedule.is_empty() {
        eprintln!(
            "note: {} has {} [[schedule]] entries; `coplan schedule` plans its own schedule on the grid and does not use them (`coplan plan` keeps them)",
            scenario.display(),
            s.schedule.len()
        );
    }
    let options = coplan::schedule::PlannerOptions {
        suggest_sensors,
        time_limit,
        ..Default::default()
    };
    match coplan::schedule::plan_schedule(&s, &options) {
        Ok(coplan::schedule::ScheduleOutcome::Stopped(stop)) => {
            eprintln!("no schedule found: the search stopped at the time limit after {:.3} s ({} SAT calls; arrival ticks {} proven infeasible); this is not a proof that none exists", stop.seconds, stop.statistics.sat_calls, tick_list(&stop.infeasible));
            Exit::NotSecure.into()
        }
        Err(e) => {
            // `FIELD: what`, as every input error
            eprintln!("error: {}: {}: {e}", scenario.display(), e.field());
            Exit::BadInput.into()
        }
        Ok(coplan::schedule::ScheduleOutcome::Infeasible(inf)) => {
            eprintln!("no secure schedule exists on the {} x {} grid (cell {} m, one move per {} s tick, observations between cell centres within {} m), proven for every arrival tick {:?} of the {}-tick horizon by the exact focal test at the cell centres ({:.3} s)", inf.grid.nx, inf.grid.ny, inf.grid.cell, inf.grid.tick, s.observation_radius, inf.infeasible, inf.grid.ticks, inf.seconds);
            eprintln!("  the proof is for this grid and horizon: a smaller [grid] cell or a longer [time] horizon is another model and may have one");
            for coplan::schedule::Culprit {
                agent: a,
                interval: iv,
            } in &inf.culprits
            {
                match iv {
                    Some((k1, k2)) => eprintln!("  {} cannot be secured: e.g. between ticks {k1} and {k2} ({} s to {} s) it could reach a forbidden zone", s.agents[*a].name, *k1 as f64 * inf.grid.tick, *k2 as f64 * inf.grid.tick),
                    None => eprintln!("  {} cannot be secured", s.agents[*a].name),
                }
            }
            if !suggest_sensors {
                eprintln!("hint: --suggest-sensors searches for the fewest extra sensor observations that make it secure");
            }
            Exit::NotSecure.into()
        }
        Ok(coplan::schedule::ScheduleOutcome::Found(plan)) => {
            write_schedule(&s, &plan, output.as_deref())
        }
    }
}

/// A found schedule: the schedule file (or standard output) and the verdict line; exit 3 when
/// it needed extra sensors (`--suggest-sensors`).
fn write_schedule(
    s: &Scenario,
    plan: &coplan::schedule::GridPlan,
    output: Option<&Path>,
) -> ExitCode {
    let text = serde_json::to_string_pretty(&coplan::schedule::schedule_json(s, plan))
        .expect("serializes")
        + "\n";
    match output {
        Some(p) => {
            if let Err(c) = write_output(p, text.as_bytes()) {
                return c;
            }
        }
        None => {
            if let Err(c) = emit(&text) {
                return c;
            }
        }
    }
    if plan.extra_sensors.is_empty() {
        eprintln!("secure schedule: {} co-observation(s), {} sensor observation(s), all at goal by tick {} of {} ({} x {} grid, cell {} m, tick {} s; arrival ticks {:?} proven infeasible) in {:.3} s", plan.co_observations.len(), plan.sensor_observations.len(), plan.arrival, plan.grid.ticks, plan.grid.nx, plan.grid.ny, plan.grid.cell, plan.grid.tick, plan.infeasible, plan.seconds);
        Exit::Success.into()
    } else {
        eprintln!("no secure schedule exists as given; it becomes secure with {} extra sensor observation(s):", plan.extra_sensors.len());
        for &coplan::schedule::ExtraSensor { cell: c, tick: k } in &plan.extra_sensors {
            let p = plan.grid.centre(c);
            eprintln!(
                "  a sensor observing cell ({:.2}, {:.2}) (radius {:.2} m) at t = {} s",
                p.x,
                p.y,
                plan.grid.cell / 2.0,
                plan.time(k)
            );
        }
        Exit::NotSecure.into()
    }
}

/// `coplan generate`.
fn generate_command(args: GenerateArgs) -> ExitCode {
    let GenerateArgs {
        family,
        seed,
        output,
        planted,
    } = args;
    let Some(f) = coplan::generate::Family::from_name(&family) else {
        let names: Vec<&str> = coplan::generate::Family::ALL
            .iter()
            .map(|f| f.name())
            .collect();
        eprintln!(
            "error: FAMILY: unknown family {family:?} (expected one of {})",
            names.join(", ")
        );
        return Exit::BadInput.into();
    };
    if let (Some(o), Some(p)) = (&output, &planted) {
        if let Err(c) = refuse_same_output(["--output", "--planted"], o, p) {
            return c;
        }
    }
    let g = coplan::generate::generate(f, seed);
    let s = match Scenario::from_str(&g.toml, "generated", false) {
        Ok(s) => s,
        Err(e) => {
            eprintln!("error: the generated scenario does not load (a generator bug): {e}");
            return Exit::Internal.into();
        }
    };
    // the scenario and its planted plan are written together or not at all
    let plan_json = g.planted_plan_json(s.dt);
    let outputs: Vec<(&Path, &[u8])> = output
        .iter()
        .map(|p| (p.as_path(), g.toml.as_bytes()))
        .chain(planted.iter().map(|p| (p.as_path(), plan_json.as_bytes())))
        .collect();
    if let Err(c) = write_outputs(&outputs) {
        return c;
    }
    if output.is_none() {
        if let Err(c) = emit(&g.toml) {
            return c;
        }
    }
    Exit::Success.into()
}

/// `coplan render`.
fn render_command(args: RenderArgs) -> ExitCode {
    let RenderArgs {
        scenario,
        plan,
        output,
        attacks,
        width,
    } = args;
    let mut inputs = vec![scenario.as_path(), plan.as_path()];
    if let Some(a) = &attacks {
        inputs.push(a.as_path());
    }
    if let Err(c) = refuse_overwrite("--output", &output, &inputs) {
        return c;
    }
    if let Err(c) = figure_extension("--output", &output) {
        return c;
    }
    if width.is_some_and(|w| !(16..=8192).contains(&w)) {
        eprintln!(
            "error: {}: --width: {} px is outside 16..=8192",
            output.display(),
            width.unwrap_or(0)
        );
        return Exit::BadInput.into();
    }
    let mut s = match load(&scenario) {
        Ok(s) => s,
        Err(c) => return c,
    };
    coplan::pipeline::schedule_if_needed(&mut s);
    let loaded = match PlanFile::load(&plan, &s) {
        Ok(l) => l,
        Err(e) => return input_error(&e),
    };
    let witnesses = match &attacks {
        Some(p) => match read_attacks(p, s.dim) {
            Ok(w) => w,
            Err(e) => return input_error(&e),
        },
        None => Vec::new(),
    };
    let ext = output
        .extension()
        .and_then(|e| e.to_str())
        .unwrap_or("")
        .to_ascii_lowercase();
    // draw what the verifier computes now, never the file's own blocks
    let (drawn, _) = coplan::pipeline::verified_plan(&s, &loaded, 1e-4);
    match coplan::render::figure_sized(&s, &drawn, &witnesses, &ext, width) {
        Ok(bytes) => match write_output(&output, &bytes) {
            Ok(()) => {
                eprintln!("wrote {}", output.display());
                Exit::Success.into()
            }
            Err(c) => c,
        },
        Err(e) => {
            eprintln!("error: {}: {e}", output.display());
            Exit::BadInput.into()
        }
    }
}

/// `coplan export`.
fn export_command(args: ExportArgs) -> ExitCode {
    let run = || -> Result<(), ExitCode> {
        if let Some(o) = &args.output {
            refuse_overwrite(
                "--output",
                o,
                &[args.scenario.as_path(), args.plan.as_path()],
            )?;
        }
        let s = load(&args.scenario)?;
        let plan = PlanFile::load(&args.plan, &s).map_err(|e| input_error(&e))?;
        let text = if args.csv {
            coplan::export::csv(&s, &plan)
        } else if args.reports {
            coplan::monitor::honest_reports(&s, &plan)
        } else {
            let paths = coplan::export::ros_paths(&s, &plan, &args.frame);
            serde_json::to_string_pretty(&paths).expect("serializes") + "\n"
        };
        match &args.output {
            Some(p) => write_output(p, text.as_bytes()),
            None => emit(&text),
        }
    };
    match run() {
        Ok(()) => Exit::Success.into(),
        Err(code) => code,
    }
}

/// `coplan monitor`.
fn monitor_command(args: MonitorArgs) -> ExitCode {
    match run_monitor(args) {
        Ok(code) | Err(code) => code,
    }
}

fn run_monitor(args: MonitorArgs) -> Result<ExitCode, ExitCode> {
    use std::io::BufRead;
    if let Some(d) = args.deviation {
        if !(d.is_finite() && d >= 0.0) {
            eprintln!("error: --deviation: {d} is not a finite distance ≥ 0");
            return Err(Exit::BadInput.into());
        }
    }
    let mut s = load(&args.scenario)?;
    coplan::pipeline::schedule_if_needed(&mut s);
    let plan = PlanFile::load(&args.plan, &s).map_err(|e| input_error(&e))?;
    let (name, reader): (String, Box<dyn BufRead>) = if args.reports == "-" {
        ("standard input".into(), Box::new(std::io::stdin().lock()))
    } else {
        let f = std::fs::File::open(&args.reports).map_err(|e| {
            eprintln!("error: {}: -: cannot read the file: {e}", args.reports);
            ExitCode::from(Exit::BadInput)
        })?;
        (args.reports.clone(), Box::new(std::io::BufReader::new(f)))
    };
    let mut monitor = coplan::monitor::Monitor::new(&s, Some(&plan.trajectories), args.deviation);
    let bad = |e: &dyn std::fmt::Display| {
        eprintln!("error: {name}: {e}");
        ExitCode::from(Exit::BadInput)
    };
    let mut last_t = 0.0f64;
    for (i, line) in reader.lines().enumerate() {
        let line = line.map_err(|e| bad(&format!("line {}: cannot read: {e}", i + 1)))?;
        if i == 0 {
            coplan::monitor::check_header(&line, &s).map_err(|e| bad(&e))?;
            continue;
        }
        if line.trim().is_empty() {
            continue;
        }
        let sighting = coplan::monitor::parse_sighting(&line, i + 1, &s).map_err(|e| bad(&e))?;
        let alarms = monitor
            .report(&sighting)
            .map_err(|e| bad(&format!("line {}: {e}", i + 1)))?;
        last_t = sighting.t;
        print_alarms(&s, &alarms)?;
    }
    let horizon = s.steps as f64 * s.dt;
    print_alarms(&s, &monitor.finish(last_t.min(horizon)))?;
    let (confirmed, scheduled, alarms) = monitor.summary();
    emit(&format!(
        "monitor: {confirmed} of {scheduled} scheduled observations confirmed by t = {last_t}, {alarms} alarm(s)\n"
    ))?;
    Ok(if alarms == 0 {
        Exit::Success.into()
    } else {
        Exit::NotSecure.into()
    })
}

/// Each alarm as one `ALARM` line on standard output, flushed at once (a live stream's
/// operator reads it as it happens).
fn print_alarms(s: &Scenario, alarms: &[coplan::monitor::Alarm]) -> Result<(), ExitCode> {
    for a in alarms {
        emit(&(coplan::monitor::alarm_line(s, a) + "\n"))?;
    }
    Ok(())
}

/// `coplan import-map`.
fn import_map_command(args: ImportMapArgs) -> ExitCode {
    let run = || -> Result<(), ExitCode> {
        if let Some(o) = &args.output {
            let mut inputs = vec![args.map.as_path()];
            if let Some(i) = &args.into {
                inputs.push(i.as_path());
            }
            refuse_overwrite("--output", o, &inputs)?;
        }
        if args.coarsen == 0 {
            eprintln!("error: --coarsen: must be at least 1");
            return Err(Exit::BadInput.into());
        }
        let unknown = match args.unknown {
            UnknownArg::Obstacle => coplan::ros_map::UnknownCells::Obstacle,
            UnknownArg::Free => coplan::ros_map::UnknownCells::Free,
        };
        let base = match &args.into {
            Some(path) => {
                let file = path.display().to_string();
                let body = std::fs::read_to_string(path).map_err(|e| {
                    input_error(&coplan::scenario::InputError::new(
                        &file,
                        "-",
                        format!("cannot read the file: {e}"),
                    ))
                })?;
                Some((body, file))
            }
            None => None,
        };
        let into = base.as_ref().map(|(b, f)| (b.as_str(), f.as_str()));
        let imported =
            coplan::ros_map::import(&args.map, unknown, args.coarsen, &args.prefix, into)
                .map_err(|e| input_error(&e))?;
        let map = &imported.map;
        if let Some(o) = &args.output {
            refuse_overwrite("--output", o, &[map.image_path.as_path()])?;
        }
        let text = imported.text.clone();
        let occupied = map.grid.occupied.iter().filter(|&&o| o).count();
        eprintln!(
            "{}: {} x {} cells of {} m, {occupied} of them obstacle cells: {} obstacles",
            args.map.display(),
            map.grid.width,
            map.grid.height,
            map.info.resolution,
            imported.obstacles
        );
        match &args.output {
            Some(p) => write_output(p, text.as_bytes()),
            None => emit(&text),
        }
    };
    match run() {
        Ok(()) => Exit::Success.into(),
        Err(code) => code,
    }
}
