//! The plan file (`docs/formats.md`, `coplan-plan/1`): what `coplan plan` writes and `coplan verify`,
//! `coplan render` and `coplan plan --init` read.

use crate::geometry::Vec3;
use crate::scenario::{InputError, Scenario};
use serde::{Deserialize, Serialize};
use std::path::Path;

/// The `format` value of plan files this version writes and reads.
pub const PLAN_FORMAT: &str = "coplan-plan/1";

/// One agent's trajectory in a plan file.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct AgentTrajectory {
    /// The agent's name (as in the scenario).
    pub name: String,
    /// `steps + 1` points, point `j` at time `j dt`.
    pub trajectory: Vec<Vec<f64>>,
}

/// An observation a plan lists.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct RealizedObservation {
    /// The observed agent's name.
    pub agent: String,
    /// An agent name or `sensor:K`.
    pub by: String,
    /// The time step.
    pub step: usize,
}

/// A reachability interval as a plan file lists it (informative: the verifier recomputes it).
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct ReachabilityInterval {
    /// The agent's name.
    pub agent: String,
    /// The observation step the interval starts at.
    pub from_step: usize,
    /// The observation step the interval ends at.
    pub to_step: usize,
    /// The two observed positions (the ellipse's foci).
    pub foci: [Vec<f64>; 2],
    /// The semi-major axis `vmax (t2 − t1)/2`, metres.
    pub semi_major: f64,
    /// Distance from the ellipse to the nearest forbidden zone; negative on overlap (then
    /// `−(2a − φ)/2`, a lower bound on how far the zone reaches into the ellipse).
    pub min_clearance: f64,
    /// The zone that attains `min_clearance` (added field).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub nearest_zone: Option<String>,
}

/// The `solver` block coplan writes (informative: never trusted by the verifier).
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq, Default)]
pub struct SolverBlock {
    /// Whether the final plan meets every constraint of the optimizer (`status` is
    /// `converged`).
    pub converged: bool,
    /// ADMM's iterations, polishing included (0 when no ADMM ran).
    pub iterations: usize,
    /// Wall-clock seconds of the optimizer: from `coplan plan` (`pipeline::plan`), every
    /// attempt of its chain (a grid start, margin retries) included, the schedule step not.
    pub seconds: f64,
    /// The objective's value at the final plan.
    pub objective: f64,
    /// The largest violation of the optimizer's (tightened) constraints at the final plan,
    /// metres.
    pub max_violation: f64,
    /// How the final plan stands against the optimizer's (tightened) constraints:
    /// `converged`, `iteration_limit`, `time_limit` or `stalled` (added field).
    #[serde(default)]
    pub status: String,
    /// How the ADMM run the plan came from ended (same words); absent when no ADMM ran, as
    /// in a warm start the refinement finished (added field).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub admm_status: Option<String>,
    /// ADMM's last primal residual; absent (or `null`) when no ADMM ran.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub primal_residual: Option<f64>,
    /// ADMM's last dual residual; absent (or `null`) when no ADMM ran.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub dual_residual: Option<f64>,
    /// Iterations of ADMM's polishing phase, included in `iterations` (added field).
    #[serde(default)]
    pub polish_iterations: usize,
    /// `focal` or `paper`.
    #[serde(default)]
    pub formulation: String,
    /// Whether the reachability constraints were enforced.
    #[serde(default)]
    pub reachability: bool,
    /// `secure`, `attackable` or `violated` (added field: the verifier's verdict).
    #[serde(default)]
    pub verdict: String,
    /// Worst margin of the free-space model, metres (added field).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub margin_free: Option<f64>,
    /// Worst margin around obstacles (visibility-graph shortest paths), metres (added field).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub margin_obstacles: Option<f64>,
    /// Worst margin of the strict sensing model, metres (added field).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub margin_strict: Option<f64>,
    /// SOCP rounds of the convex-concave refinement after ADMM (added field).
    #[serde(default)]
    pub refine_rounds: usize,
    /// The objective where ADMM stopped, before the refinement (added field).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub objective_admm: Option<f64>,
    /// The security margin the optimizer tightened its constraints by, metres (added field):
    /// the scenario's `[security] margin`, or less when no plan met the constraints tightened
    /// by it ([`crate::pipeline::plan`] retries with smaller margins).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub security_margin: Option<f64>,
    /// When the plan falls short: what blocks it, where, and what would help (added field).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub diagnosis: Vec<String>,
    /// How ADMM's x-update was solved: `coupled` (one factorization) or `per_agent` (one per
    /// agent, in parallel); absent when no ADMM ran (added field).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub decomposition: Option<String>,
    /// How the refinement's SOCPs were solved (added field): `coupled` (whole), `per_agent`
    /// (split per agent and solved in parallel), or `mixed` (split, with some rounds solved
    /// whole); absent when no SOCP was solved.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub refinement_decomposition: Option<String>,
    /// Where the chain that gave the final plan started (added field): `optimizer` (the
    /// optimizer's own starts: the routes timed at balanced window steps, then the plain
    /// routes), `init` (`--init`), `grid_plan` (the grid planner's plan of an unscheduled
    /// scenario) or `grid_schedule` (grid paths that realize the scenario's own schedule,
    /// tried when the optimizer's own starts fall short). A margin retry keeps the start of
    /// the plan it re-plans.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub start: Option<String>,
    /// Where the optimizer's `seconds` went (added field): see [`PhaseSeconds`].
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub phase_seconds: Option<PhaseSeconds>,
    /// How each phase of each start the optimizer tried ended, in the order they ran, the
    /// dropped starts' included (added field): see [`PhaseEntry`].
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub phases: Vec<PhaseEntry>,
}

/// One phase of one optimizer start (the solver block's `phases`).
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq, Default)]
pub struct PhaseEntry {
    /// The attempt of `coplan plan`'s chain it belongs to: `optimizer` (the optimizer's own
    /// starts), `init`, `grid_plan`, `grid_schedule` (the starts of
    /// [`SolverBlock::start`]), or `margin M` (a retry with the smaller margin `M` metres).
    #[serde(default)]
    pub attempt: String,
    /// The start: `timed` (the routes timed at balanced window steps), `routes` (the plain
    /// routes) or `given` (`--init`, a grid plan, or a retry's warm start).
    pub start: String,
    /// `admm`, `polish` (Gauss-Newton on the feasibility residual after ADMM) or
    /// `refinement` (the SOCP rounds and their window repair).
    pub phase: String,
    /// Why it stopped: `converged`, `stalled` (its violation did not fall by the fixed fraction
    /// over a window of iterations or rounds), `no_step` (polishing's step refused at every
    /// damping), `iteration_limit`, `time_limit`; the refinement also `certified` (the global
    /// optimum) and `round_limit`.
    pub stopped: String,
    /// ADMM and polishing: the run's iteration count when the phase stopped.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub iteration: Option<usize>,
    /// The refinement: its SOCP rounds.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub rounds: Option<usize>,
    /// The largest violation of the phase's constraints where it stopped, metres.
    pub violation: f64,
    /// ADMM and polishing: the largest violation of each violated constraint kind there
    /// (`velocity`, `boundary`, `obstacle`, `waypoints`, `schedule`, `sensors`, `separation`,
    /// `reachability`), metres.
    #[serde(default, skip_serializing_if = "std::collections::BTreeMap::is_empty")]
    pub violation_by_kind: std::collections::BTreeMap<String, f64>,
}

/// The optimizer's wall clock by phase, seconds (the solver block's `phase_seconds`): the
/// kept start's initial guess, ADMM run and refinement, and `other_starts`, the time outside
/// them (starts tried and dropped, such as a timed guess whose refinement fell short before
/// the plain routes converged, and the problem's setup). Independent sub-teams solved
/// concurrently add their phases, so the four can sum to more than `seconds`; a grid start or a
/// margin retry of `coplan plan` is in `seconds` and not here.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq, Default)]
pub struct PhaseSeconds {
    /// The kept start's initial guess (the timed guess solves an SOCP).
    pub initial_guess: f64,
    /// Its ADMM run (setup and iterations).
    pub admm: f64,
    /// Its refinement (the SOCP rounds, a window repair).
    pub refinement: f64,
    /// The rest of the optimizer's wall clock: dropped starts and the problem's setup.
    pub other_starts: f64,
}

/// A plan file (docs/formats.md, `coplan-plan/1`).
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct PlanFile {
    /// `coplan-plan/1`.
    pub format: String,
    /// The scenario's name.
    pub scenario: String,
    /// The time step, seconds.
    pub dt: f64,
    /// Every agent's trajectory, in scenario order.
    pub agents: Vec<AgentTrajectory>,
    /// The observations the plan claims (checked, never trusted).
    #[serde(default)]
    pub observations: Vec<RealizedObservation>,
    /// The reachability intervals (informative).
    #[serde(default)]
    pub reachability: Vec<ReachabilityInterval>,
    /// The optimizer's summary, when coplan wrote the plan.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub solver: Option<SolverBlock>,
}

/// A plan read back and checked against its scenario: trajectories as 3-D points, in the
/// scenario's agent order.
#[derive(Clone, Debug)]
pub struct LoadedPlan {
    /// The file as parsed.
    pub file: PlanFile,
    /// Every agent's points, `steps + 1` each, in scenario order.
    pub trajectories: Vec<Vec<Vec3>>,
}

impl LoadedPlan {
    /// A plan of `s` with these trajectories (every agent's `steps + 1` points, in scenario
    /// order) and no claims (no observations, reachability or solver block): what the
    /// verifier audits when only the motion is known.
    pub fn of_trajectories(s: &Scenario, trajectories: Vec<Vec<Vec3>>) -> Self {
        Self {
            file: PlanFile {
                format: PLAN_FORMAT.into(),
                scenario: s.name.clone(),
                dt: s.dt,
                agents: Vec::new(),
                observations: Vec::new(),
                reachability: Vec::new(),
                solver: None,
            },
            trajectories,
        }
    }
}

/// The first `dim` coordinates of `p`.
pub fn point_to_vec(p: &Vec3, dim: usize) -> Vec<f64> {
    p.iter().take(dim).copied().collect()
}

impl PlanFile {
    /// Reads a plan (or a schedule file, which has the same `agents` block) and checks it against
    /// the scenario: every agent present once, `steps + 1` finite points of the right dimension.
    pub fn load(path: &Path, scenario: &Scenario) -> Result<LoadedPlan, InputError> {
        let file = path.display().to_string();
        let text = std::fs::read_to_string(path)
            .map_err(|e| InputError::new(&file, "-", format!("cannot read the file: {e}")))?;
        Self::parse(&text, &file, scenario)
    }

    /// Parses a plan file's text against its scenario (`file` names it in errors).
    pub fn parse(text: &str, file: &str, scenario: &Scenario) -> Result<LoadedPlan, InputError> {
        let value: serde_json::Value = serde_json::from_str(text)
            .map_err(|e| InputError::new(file, "-", format!("JSON syntax error: {e}")))?;
        let raw: Lenient = serde_path_to_error::deserialize(value).map_err(|e| {
            let p = e.path().to_string();
            InputError::new(
                file,
                if p == "." { "-".into() } else { p },
                e.into_inner().to_string(),
            )
        })?;
        if let Some(dt) = raw.dt {
            if (dt - scenario.dt).abs() > 1e-9 * scenario.dt {
                return Err(InputError::new(
                    file,
                    "dt",
                    format!("is {dt}, the scenario's dt is {}", scenario.dt),
                ));
            }
        }
        let trajectories = checked_trajectories(&raw.agents, file, scenario)?;
        check_observation_claims(&raw.observations, file, scenario)?;
        Ok(LoadedPlan {
            file: PlanFile {
                format: raw.format.unwrap_or_else(|| PLAN_FORMAT.into()),
                scenario: raw.scenario.unwrap_or_else(|| scenario.name.clone()),
                dt: scenario.dt,
                agents: raw.agents,
                observations: raw.observations,
                reachability: raw.reachability,
                solver: raw.solver,
            },
            trajectories,
        })
    }

    /// Trajectories given as numbers (the Python package's arrays), checked as a plan file's
    /// are; `file` names them in errors.
    pub fn from_trajectories(
        agents: Vec<AgentTrajectory>,
        file: &str,
        scenario: &Scenario,
    ) -> Result<LoadedPlan, InputError> {
        let trajectories = checked_trajectories(&agents, file, scenario)?;
        Ok(LoadedPlan {
            file: PlanFile {
                format: PLAN_FORMAT.into(),
                scenario: scenario.name.clone(),
                dt: scenario.dt,
                agents,
                observations: Vec::new(),
                reachability: Vec::new(),
                solver: None,
            },
            trajectories,
        })
    }

    /// Serializes with a trailing newline.
    pub fn to_json(&self) -> String {
        let mut s = serde_json::to_string_pretty(self).expect("plan serializes");
        s.push('\n');
        s
    }
}

/// Whether two paths name the same file (after resolving both, when they exist): what the
/// command line checks before it writes, so that no output replaces an input or another output.
pub fn same_file(a: &Path, b: &Path) -> bool {
    resolved(a) == resolved(b)
}

/// `p` with its links and `..` resolved, also when the file does not exist yet (its folder is
/// resolved and its name appended).
fn resolved(p: &Path) -> std::path::PathBuf {
    if let Ok(c) = std::fs::canonicalize(p) {
        return c;
    }
    let parent = p
        .parent()
        .filter(|d| !d.as_os_str().is_empty())
        .unwrap_or(Path::new("."));
    match (std::fs::canonicalize(parent), p.file_name()) {
        (Ok(dir), Some(name)) => dir.join(name),
        _ => p.to_path_buf(),
    }
}

/// Writes `contents` to `path` atomically (temporary file in the same folder, then rename), so a
/// failed run never leaves a partial file.
pub fn write_atomic(path: &Path, contents: &[u8]) -> std::io::Result<()> {
    write_atomic_all(&[(path, contents)]).map_err(|(_, e)| e)
}

/// Writes every `(path, contents)` or none: each regular file goes to a temporary file in its
/// folder first, and only when all of them are written are they renamed over their targets (a
/// missing folder or a full disk for the last output leaves none of them behind). Anything that
/// exists and is not a regular file (a device, a pipe) is written in place, never replaced,
/// after the others are staged; a symlink is followed (its target is what gets written). The
/// error names the output that failed.
pub fn write_atomic_all<'a>(
    outputs: &[(&'a Path, &[u8])],
) -> Result<(), (&'a Path, std::io::Error)> {
    type Staged<'p> = (std::path::PathBuf, std::path::PathBuf, &'p Path);
    let mut staged: Vec<Staged<'a>> = Vec::new();
    let discard = |staged: &[Staged]| {
        for (tmp, _, _) in staged {
            let _ = std::fs::remove_file(tmp);
        }
    };
    let mut in_place = Vec::new();
    for &(path, contents) in outputs {
        match staged_file(path, contents) {
            Ok(Some((tmp, target))) => staged.push((tmp, target, path)),
            Ok(None) => in_place.push((path, contents)),
            Err(e) => {
                discard(&staged);
                return Err((path, e));
            }
        }
    }
    for (path, contents) in in_place {
        use std::io::Write;
        let written = std::fs::OpenOptions::new()
            .write(true)
            .open(path)
            .and_then(|mut f| f.write_all(contents).and_then(|_| f.flush()));
        if let Err(e) = written {
            discard(&staged);
            return Err((path, e));
        }
    }
    for (i, (tmp, target, path)) in staged.iter().enumerate() {
        if let Err(e) = std::fs::rename(tmp, target) {
            discard(&staged[i..]);
            return Err((path, e));
        }
    }
    Ok(())
}

/// `contents` in a temporary file next to `path`'s target: `(temporary, target)`, or `None`
/// when `path` exists and is not a regular file (written in place). Nothing is left on error.
fn staged_file(
    path: &Path,
    contents: &[u8],
) -> std::io::Result<Option<(std::path::PathBuf, std::path::PathBuf)>> {
    match std::fs::metadata(path) {
        Ok(m) if !m.is_file() => return Ok(None),
        _ => {}
    }
    let target = match std::fs::symlink_metadata(path) {
        Ok(m) if m.file_type().is_symlink() => std::fs::canonicalize(path)?,
        _ => path.to_path_buf(),
    };
    let dir = target
        .parent()
        .filter(|d| !d.as_os_str().is_empty())
        .unwrap_or(Path::new("."));
    let name = target
        .file_name()
        .map(|n| n.to_string_lossy().to_string())
        .unwrap_or_else(|| "out".into());
    let tmp = dir.join(format!(".{name}.tmp{}", std::process::id()));
    if let Err(e) = std::fs::write(&tmp, contents) {
        let _ = std::fs::remove_file(&tmp);
        return Err(e);
    }
    Ok(Some((tmp, target)))
}

#[derive(Deserialize)]
/// A plan file as another planner may write it: only `agents` is required.
struct Lenient {
    #[serde(default)]
    format: Option<String>,
    #[serde(default)]
    scenario: Option<String>,
    #[serde(default)]
    dt: Option<f64>,
    agents: Vec<AgentTrajectory>,
    #[serde(default)]
    observations: Vec<RealizedObservation>,
    #[serde(default)]
    reachability: Vec<ReachabilityInterval>,
    #[serde(default)]
    solver: Option<SolverBlock>,
}

/// The trajectories of `agents` in the scenario's agent order, checked: every agent once,
/// `steps + 1` finite points of the scenario's dimension.
fn checked_trajectories(
    agents: &[AgentTrajectory],
    file: &str,
    scenario: &Scenario,
) -> Result<Vec<Vec<Vec3>>, InputError> {
    let mut trajectories = vec![Vec::new(); scenario.agents.len()];
    let mut seen = vec![false; scenario.agents.len()];
    for (i, a) in agents.iter().enumerate() {
        let Some(k) = scenario.agent_index(&a.name) else {
            return Err(InputError::new(
                file,
                format!("agents[{i}].name"),
                format!("unknown agent `{}`", a.name),
            ));
        };
        if seen[k] {
            return Err(InputError::new(
                file,
                format!("agents[{i}].name"),
                format!("agent `{}` appears twice", a.name),
            ));
        }
        seen[k] = true;
        if a.trajectory.len() != scenario.steps + 1 {
            return Err(InputError::new(
                file,
                format!("agents[{i}].trajectory"),
                format!(
                    "has {} points, the scenario needs steps + 1 = {}",
                    a.trajectory.len(),
                    scenario.steps + 1
                ),
            ));
        }
        for (j, p) in a.trajectory.iter().enumerate() {
            if p.len() != scenario.dim {
                return Err(InputError::new(
                    file,
                    format!("agents[{i}].trajectory[{j}]"),
                    format!(
                        "has {} coordinates, the scenario is {}-D",
                        p.len(),
                        scenario.dim
                    ),
                ));
            }
            if p.iter().any(|v| !v.is_finite()) {
                return Err(InputError::new(
                    file,
                    format!("agents[{i}].trajectory[{j}]"),
                    "must be finite numbers",
                ));
            }
            trajectories[k].push(Vec3::new(p[0], p[1], if p.len() == 3 { p[2] } else { 0.0 }));
        }
    }
    if let Some(k) = seen.iter().position(|s| !s) {
        return Err(InputError::new(
            file,
            "agents",
            format!("agent `{}` is missing", scenario.agents[k].name),
        ));
    }
    Ok(trajectories)
}

/// The plan's observation claims name known agents, steps and observers (whether they are
/// backed is the verifier's question, not the reader's).
fn check_observation_claims(
    observations: &[RealizedObservation],
    file: &str,
    scenario: &Scenario,
) -> Result<(), InputError> {
    for (i, o) in observations.iter().enumerate() {
        if scenario.agent_index(&o.agent).is_none() {
            return Err(InputError::new(
                file,
                format!("observations[{i}].agent"),
                format!("unknown agent `{}`", o.agent),
            ));
        }
        if o.step > scenario.steps {
            return Err(InputError::new(
                file,
                format!("observations[{i}].step"),
                format!("step {} is past the last step {}", o.step, scenario.steps),
            ));
        }
        let by_ok = match o.by.strip_prefix("sensor:") {
            Some(k) => k
                .parse::<usize>()
                .map(|k| k < scenario.sensors.len())
                .unwrap_or(false),
            None => scenario.agent_index(&o.by).is_some(),
        };
        if !by_ok {
            return Err(InputError::new(
                file,
                format!("observations[{i}].by"),
                format!("unknown observer `{}`", o.by),
            ));
        }
    }
    Ok(())
}
