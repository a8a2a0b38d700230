//! `coplan._coplan`: the thin native layer under the `coplan` Python package. Every function
//! hands its work to the coplan library (the same calls as the command line) and returns plain
//! values or JSON text; `coplan/__init__.py` turns them into numpy arrays and objects.
//!
//! Errors: a scenario, plan or option coplan refuses raises `InputError` (a `ValueError`) with the
//! command line's message (file, field, problem); an optimizer failure raises `SolveError` (a
//! `RuntimeError`). The solver runs with the GIL released.

use coplan::pipeline::{self, PlanEvent, PlanOptions, ScheduleStep};
use coplan::plan::{AgentTrajectory, LoadedPlan, PlanFile};
use coplan::scenario::{Boundary, Formulation, InputError as CoplanInputError, Scenario};
use coplan::solve::admm::Decomposition;
use coplan::verify::{self, Report};
use pyo3::create_exception;
use pyo3::exceptions::{PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::PyDict;

// named `coplan.InputError` (the package re-exports them), so that they pickle: a process
// pool or a Ray worker that raises one hands the caller the same class (issue 28)
create_exception!(
    coplan,
    InputError,
    PyValueError,
    "A scenario, plan or option coplan refuses; the message names the file, the field and the problem."
);
create_exception!(
    coplan,
    SolveError,
    PyRuntimeError,
    "The optimizer failed (a singular linear system, a refinement SOCP that could not be solved)."
);

/// `file: field: problem`, as the command line prints it.
fn input_error(e: CoplanInputError) -> PyErr {
    InputError::new_err(e.to_string())
}

/// A validated scenario (the library's `Scenario`) and the text it came from (what a pickle
/// carries: Ray and multiprocessing send scenarios as their source).
#[pyclass(module = "coplan._coplan", name = "NativeScenario", frozen)]
struct NativeScenario {
    inner: Scenario,
    text: String,
    file: String,
    json: bool,
}

#[pymethods]
impl NativeScenario {
    /// The scenario's name.
    #[getter]
    fn name(&self) -> String {
        self.inner.name.clone()
    }
    /// 2 or 3.
    #[getter]
    fn dim(&self) -> usize {
        self.inner.dim
    }
    /// The number of time steps (trajectories have `steps + 1` points).
    #[getter]
    fn steps(&self) -> usize {
        self.inner.steps
    }
    /// The time step, seconds.
    #[getter]
    fn dt(&self) -> f64 {
        self.inner.dt
    }
    /// The agents' names, in scenario order.
    #[getter]
    fn agent_names(&self) -> Vec<String> {
        self.inner.agents.iter().map(|a| a.name.clone()).collect()
    }
    /// Whether the scenario gives its own `[[schedule]]`.
    #[getter]
    fn has_schedule(&self) -> bool {
        !self.inner.schedule.is_empty()
    }
    /// `(text, file, json)`: what [`load_scenario`] takes to make this scenario again.
    #[getter]
    fn source(&self) -> (String, String, bool) {
        (self.text.clone(), self.file.clone(), self.json)
    }
    /// What the scenario allows but probably does not mean (the command line's warnings).
    fn warnings(&self) -> Vec<String> {
        self.inner.warnings()
    }
    /// The scenario's geometry as JSON, for plotting (see `coplan.Scenario.geometry`).
    fn geometry_json(&self) -> String {
        geometry_json(&self.inner).to_string()
    }
}

/// Parses and validates a scenario's text (`json`: JSON, else TOML); `file` names it in errors.
#[pyfunction]
fn load_scenario(text: &str, file: &str, json: bool) -> PyResult<NativeScenario> {
    let inner = Scenario::from_str(text, file, json).map_err(input_error)?;
    Ok(NativeScenario {
        inner,
        text: text.into(),
        file: file.into(),
        json,
    })
}

/// Reads a scenario file as `coplan plan` does (TOML, or JSON by a `.json` extension; other
/// extensions are refused).
#[pyfunction]
fn load_scenario_file(path: std::path::PathBuf) -> PyResult<NativeScenario> {
    let inner = Scenario::from_file(&path).map_err(input_error)?;
    let file = path.display().to_string();
    let text = std::fs::read_to_string(&path).map_err(|e| {
        input_error(CoplanInputError::new(
            &file,
            "-",
            format!("cannot read the file: {e}"),
        ))
    })?;
    let json = path
        .extension()
        .is_some_and(|e| e.eq_ignore_ascii_case("json"));
    Ok(NativeScenario {
        inner,
        text,
        file,
        json,
    })
}

/// `--formulation`'s values.
fn parse_formulation(name: Option<&str>) -> PyResult<Option<Formulation>> {
    match name {
        None => Ok(None),
        Some("focal") => Ok(Some(Formulation::Focal)),
        Some("paper") => Ok(Some(Formulation::Paper)),
        Some(other) => Err(InputError::new_err(format!(
            "formulation: is `{other}`, expected `focal` or `paper`"
        ))),
    }
}

fn parse_decomposition(name: Option<&str>) -> PyResult<Option<Decomposition>> {
    match name {
        None => Ok(None),
        Some("auto") => Ok(Some(Decomposition::Auto)),
        Some("coupled") => Ok(Some(Decomposition::Coupled)),
        Some("per_agent") => Ok(Some(Decomposition::PerAgent)),
        Some(other) => Err(InputError::new_err(format!(
            "decomposition: is `{other}`, expected `auto`, `coupled` or `per_agent`"
        ))),
    }
}

/// Trajectories (agents × points × dim, in scenario order) checked as a plan file's.
fn loaded_from_arrays(
    s: &Scenario,
    trajectories: Vec<Vec<Vec<f64>>>,
    file: &str,
) -> PyResult<LoadedPlan> {
    if trajectories.len() != s.agents.len() {
        return Err(InputError::new_err(format!(
            "{file}: -: has {} trajectories, the scenario has {} agents",
            trajectories.len(),
            s.agents.len()
        )));
    }
    let agents = s
        .agents
        .iter()
        .zip(trajectories)
        .map(|(a, t)| AgentTrajectory {
            name: a.name.clone(),
            trajectory: t,
        })
        .collect();
    PlanFile::from_trajectories(agents, file, s).map_err(input_error)
}

/// Calls the Python progress callback with one iteration's numbers; its first exception is
/// kept and raised after the solve (the solve itself cannot be interrupted from here).
/// A flag Python sets to stop a running `plan` (the package sets it on Ctrl-C: the solve runs
/// in a worker thread while the main thread waits, so that `KeyboardInterrupt` reaches it).
#[pyclass(module = "coplan._coplan", name = "StopFlag", frozen)]
#[derive(Default)]
struct StopFlag(std::sync::Arc<std::sync::atomic::AtomicBool>);

#[pymethods]
impl StopFlag {
    #[new]
    fn new() -> Self {
        Self::default()
    }

    /// Asks the solve to stop (ADMM at once, the refinement after its round, no retry).
    fn set(&self) {
        self.0.store(true, std::sync::atomic::Ordering::Relaxed);
    }

    /// Whether it was set.
    fn is_set(&self) -> bool {
        self.0.load(std::sync::atomic::Ordering::Relaxed)
    }
}

struct ProgressForwarder {
    callback: Option<Py<PyAny>>,
    error: Option<PyErr>,
    /// Set when Ctrl-C (a pending signal) or the callback raised: the solve stops early and
    /// `plan` raises that exception ([`coplan::solve::admm::Settings::stop`]).
    stop: std::sync::Arc<std::sync::atomic::AtomicBool>,
}

impl ProgressForwarder {
    /// Every 10 iterations: the pending signals (Ctrl-C raises `KeyboardInterrupt` there), then
    /// the callback; an exception from either stops the solve.
    fn forward(&mut self, p: &coplan::solve::admm::Progress) {
        if self.error.is_some() || p.iteration % 10 != 0 {
            return;
        }
        Python::attach(|py| {
            let call = || -> PyResult<()> {
                py.check_signals()?;
                let Some(cb) = &self.callback else {
                    return Ok(());
                };
                let d = PyDict::new(py);
                d.set_item("phase", p.phase)?;
                d.set_item("iteration", p.iteration)?;
                d.set_item("primal", p.primal)?;
                d.set_item("dual", p.dual)?;
                d.set_item("violation", p.violation)?;
                d.set_item("objective", p.objective)?;
                cb.call1(py, (d,))?;
                Ok(())
            };
            if let Err(e) = call() {
                self.error = Some(e);
                self.stop.store(true, std::sync::atomic::Ordering::Relaxed);
            }
        });
    }
}

/// The whole `coplan plan` pipeline. Returns `(plan_json, report_json, schedule_json,
/// schedule_step)`: the plan file's text, `verify --json`'s report, the grid planner's schedule
/// file when it made one (else `None`), and what the schedule step did.
#[pyfunction]
#[pyo3(signature = (scenario, *, reachability=None, formulation=None, time_limit=None,
    max_iterations=None, screening=None, tol=None, init=None, progress=None, stop=None,
    decomposition=None))]
#[allow(clippy::too_many_arguments)]
fn plan(
    py: Python<'_>,
    scenario: &NativeScenario,
    reachability: Option<bool>,
    formulation: Option<&str>,
    time_limit: Option<f64>,
    max_iterations: Option<usize>,
    screening: Option<f64>,
    tol: Option<f64>,
    init: Option<Vec<Vec<Vec<f64>>>>,
    progress: Option<Py<PyAny>>,
    stop: Option<PyRef<'_, StopFlag>>,
    decomposition: Option<&str>,
) -> PyResult<(String, String, Option<String>, String)> {
    let options = PlanOptions {
        reachability,
        formulation: parse_formulation(formulation)?,
        time_limit,
        max_iterations,
        screening,
        tolerance: tol,
        decomposition: parse_decomposition(decomposition)?,
    };
    let mut s = scenario.inner.clone();
    let settings = options
        .settings(&s)
        .map_err(|e| InputError::new_err(e.to_string()))?;
    let init = match init {
        Some(t) => Some(loaded_from_arrays(&s, t, "init")?.trajectories.concat()),
        None => None,
    };
    let mut forwarder = ProgressForwarder {
        callback: progress,
        error: None,
        stop: stop.map(|f| f.0.clone()).unwrap_or_default(),
    };
    let mut settings = settings;
    settings.admm.stop = Some(forwarder.stop.clone());
    let tol = checked_tolerance(&s, options.audit_tolerance())?;
    let planned = py.detach(|| {
        pipeline::plan(&mut s, &settings, init.as_deref(), tol, |event| {
            if let PlanEvent::Iteration(p) = event {
                forwarder.forward(p);
            }
        })
    });
    if let Some(e) = forwarder.error {
        return Err(e);
    }
    let planned = planned.map_err(|e| SolveError::new_err(e.to_string()))?;
    let report = report_json(&s, &planned.report, false);
    let (schedule, step) = describe_schedule_step(&s, &planned.schedule);
    Ok((planned.file.to_json(), report, schedule, step))
}

/// The schedule file of a grid plan, and one line on what the schedule step did.
fn describe_schedule_step(s: &Scenario, step: &ScheduleStep) -> (Option<String>, String) {
    match step {
        ScheduleStep::Given => (None, "given".into()),
        ScheduleStep::Planned(gp) => (
            Some(
                serde_json::to_string_pretty(&coplan::schedule::schedule_json(s, gp))
                    .expect("serializes"),
            ),
            "planned".into(),
        ),
        ScheduleStep::Infeasible(_) => (None, "infeasible".into()),
        ScheduleStep::Unavailable(e) => (None, format!("unavailable: {e}")),
        ScheduleStep::Stopped(_) => (None, "stopped at the time limit".into()),
    }
}

/// `coplan verify --json`'s report, as text.
fn report_json(s: &Scenario, report: &Report, strict: bool) -> String {
    let secure = report.secure() && (!strict || report.secure_strict());
    let body = verify::json::ReportJson::new(s, report, report.constraints_ok(), secure);
    serde_json::to_string(&body).expect("serializes")
}

/// The scenario with the grid planner's schedule when it has none (as `coplan verify` does).
fn with_schedule(s: &Scenario) -> Scenario {
    let mut s = s.clone();
    pipeline::schedule_if_needed(&mut s);
    s
}

/// `tol` when the audit accepts it for `s`, else `InputError` naming `tol`.
fn checked_tolerance(s: &Scenario, tol: f64) -> PyResult<f64> {
    verify::checked_tolerance(s, tol).map_err(|e| InputError::new_err(format!("tol: {e}")))
}

/// Audits trajectories (agents × points × dim) against the scenario: `verify --json`'s report.
#[pyfunction]
#[pyo3(signature = (scenario, trajectories, *, tol=1e-4, strict=false))]
fn verify_trajectories(
    py: Python<'_>,
    scenario: &NativeScenario,
    trajectories: Vec<Vec<Vec<f64>>>,
    tol: f64,
    strict: bool,
) -> PyResult<String> {
    let s = py.detach(|| with_schedule(&scenario.inner));
    let loaded = loaded_from_arrays(&s, trajectories, "trajectories")?;
    let tol = checked_tolerance(&s, tol)?;
    Ok(py.detach(|| report_json(&s, &verify::audit(&s, &loaded, tol), strict)))
}

/// Audits a plan file's text (`file` names it in errors): `verify --json`'s report.
#[pyfunction]
#[pyo3(signature = (scenario, text, file, *, tol=1e-4, strict=false))]
fn verify_plan_text(
    py: Python<'_>,
    scenario: &NativeScenario,
    text: &str,
    file: &str,
    tol: f64,
    strict: bool,
) -> PyResult<String> {
    let s = py.detach(|| with_schedule(&scenario.inner));
    let loaded = PlanFile::parse(text, file, &s).map_err(input_error)?;
    let tol = checked_tolerance(&s, tol)?;
    Ok(py.detach(|| report_json(&s, &verify::audit(&s, &loaded, tol), strict)))
}

/// The grid co-observation planner (`coplan schedule`). Returns `("found", schedule_json)` or
/// `("infeasible", details_json)`.
#[pyfunction]
#[pyo3(signature = (scenario, *, suggest_sensors=false, time_limit=None))]
fn schedule(
    py: Python<'_>,
    scenario: &NativeScenario,
    suggest_sensors: bool,
    time_limit: Option<f64>,
) -> PyResult<(String, String)> {
    let s = &scenario.inner;
    if time_limit.is_some_and(|t| t.is_nan() || t <= 0.0) {
        return Err(InputError::new_err(format!(
            "time_limit: {} is not a positive number of seconds",
            time_limit.unwrap_or_default()
        )));
    }
    let options = coplan::schedule::PlannerOptions {
        suggest_sensors,
        time_limit,
        ..Default::default()
    };
    let outcome = py.detach(|| coplan::schedule::plan_schedule(s, &options));
    match outcome {
        Err(e) => Err(InputError::new_err(format!(
            "<scenario>: {}: {e}",
            e.field()
        ))),
        Ok(coplan::schedule::ScheduleOutcome::Found(gp)) => Ok((
            "found".into(),
            serde_json::to_string(&coplan::schedule::schedule_json(s, &gp)).expect("serializes"),
        )),
        Ok(coplan::schedule::ScheduleOutcome::Infeasible(inf)) => {
            let culprits: Vec<serde_json::Value> = inf
                .culprits
                .iter()
                .map(|c| {
                    serde_json::json!({
                        "agent": s.agents[c.agent].name,
                        "ticks": c.interval.map(|(a, b)| [a, b]),
                    })
                })
                .collect();
            let body = serde_json::json!({
                "infeasible_arrival_ticks": inf.infeasible,
                "tick": inf.grid.tick,
                "cell": inf.grid.cell,
                "culprits": culprits,
            });
            Ok(("infeasible".into(), body.to_string()))
        }
        Ok(coplan::schedule::ScheduleOutcome::Stopped(stop)) => {
            let body = serde_json::json!({
                "infeasible_arrival_ticks": stop.infeasible,
                "tick": stop.grid.tick,
                "cell": stop.grid.cell,
                "seconds": stop.seconds,
            });
            Ok(("stopped".into(), body.to_string()))
        }
    }
}

/// A figure of a plan (`svg` or `html`, as `coplan render`), from the plan file's text.
#[pyfunction]
fn render(scenario: &NativeScenario, plan_text: &str, extension: &str) -> PyResult<Vec<u8>> {
    let s = with_schedule(&scenario.inner);
    let loaded = PlanFile::parse(plan_text, "<plan>", &s).map_err(input_error)?;
    coplan::render::figure(&s, &loaded.file, &[], extension)
        .map_err(|e| InputError::new_err(e.to_string()))
}

/// A plan exported for other tools (as `coplan export`): `csv` gives the CSV rows, `ros_path`
/// the JSON of one `nav_msgs/Path` per agent in frame `frame`.
#[pyfunction]
fn export_plan(
    scenario: &NativeScenario,
    plan_text: &str,
    kind: &str,
    frame: &str,
) -> PyResult<String> {
    let s = with_schedule(&scenario.inner);
    let plan = PlanFile::parse(plan_text, "<plan>", &s).map_err(input_error)?;
    match kind {
        "csv" => Ok(coplan::export::csv(&s, &plan)),
        "ros_path" => {
            let paths = coplan::export::ros_paths(&s, &plan, frame);
            Ok(serde_json::to_string(&paths).expect("serializes"))
        }
        other => Err(InputError::new_err(format!(
            "export: kind: is `{other}`, expected `csv` or `ros_path`"
        ))),
    }
}

/// A generated scenario (as `coplan generate`): `(scenario TOML, planted plan JSON)`.
#[pyfunction]
fn generate_scenario(family: &str, seed: u64) -> PyResult<(String, String)> {
    let Some(f) = coplan::generate::Family::from_name(family) else {
        let names: Vec<&str> = coplan::generate::Family::ALL
            .iter()
            .map(|f| f.name())
            .collect();
        return Err(InputError::new_err(format!(
            "generate: family: is `{family}`, expected one of {}",
            names.join(", ")
        )));
    };
    let g = coplan::generate::generate(f, seed);
    let s = Scenario::from_str(&g.toml, "generated.toml", false).map_err(input_error)?;
    Ok((g.toml.clone(), g.planted_plan_json(s.dt)))
}

/// A ROS map as scenario TOML (as `coplan import-map`), merged into `into` (the scenario's
/// text and its file name) when given.
#[pyfunction]
#[pyo3(signature = (map, *, into=None, unknown="obstacle", coarsen=1, prefix="map"))]
fn import_map(
    py: Python<'_>,
    map: std::path::PathBuf,
    into: Option<(String, String)>,
    unknown: &str,
    coarsen: usize,
    prefix: &str,
) -> PyResult<String> {
    use coplan::ros_map::UnknownCells;
    let unknown = match unknown {
        "obstacle" => UnknownCells::Obstacle,
        "free" => UnknownCells::Free,
        other => {
            return Err(InputError::new_err(format!(
                "import_map: unknown: is `{other}`, expected `obstacle` or `free`"
            )))
        }
    };
    let base = into.as_ref().map(|(b, f)| (b.as_str(), f.as_str()));
    py.detach(|| coplan::ros_map::import(&map, unknown, coarsen, prefix, base))
        .map(|imported| imported.text)
        .map_err(input_error)
}

/// The runtime monitor (`coplan monitor`): sightings in, alarms out.
#[pyclass(module = "coplan._coplan", name = "NativeMonitor")]
struct NativeMonitor {
    inner: coplan::monitor::Monitor,
}

/// An alarm as a dict: `t`, `agent`, `kind`, the kind's fields, `last_confirmed`,
/// `earliest_reach` and `line` (what `coplan monitor` prints).
fn alarm_json(s: &Scenario, a: &coplan::monitor::Alarm) -> serde_json::Value {
    use coplan::monitor::AlarmKind;
    let mut v = match &a.kind {
        AlarmKind::Missed {
            entry,
            observer,
            window_end,
        } => {
            serde_json::json!({"kind": "missed", "entry": entry, "observer": observer, "window_end": window_end})
        }
        AlarmKind::Reachable {
            zone,
            from,
            to,
            depth,
        } => {
            serde_json::json!({"kind": "reachable", "zone": zone, "from": from, "to": to, "depth": depth})
        }
        AlarmKind::Deviation { distance, allowed } => {
            serde_json::json!({"kind": "deviation", "distance": distance, "allowed": allowed})
        }
    };
    v["t"] = a.t.into();
    v["agent"] = s.agents[a.agent].name.clone().into();
    v["last_confirmed"] =
        serde_json::json!({"t": a.last_confirmed.0, "position": point(&a.last_confirmed.1, s.dim)});
    v["earliest_reach"] = a
        .earliest_reach
        .iter()
        .map(|(z, t)| (z.clone(), serde_json::Value::from(*t)))
        .collect::<serde_json::Map<_, _>>()
        .into();
    v["line"] = coplan::monitor::alarm_line(s, a).into();
    v
}

#[pymethods]
impl NativeMonitor {
    #[new]
    #[pyo3(signature = (scenario, plan_text=None, deviation=None))]
    fn new(
        scenario: &NativeScenario,
        plan_text: Option<&str>,
        deviation: Option<f64>,
    ) -> PyResult<Self> {
        if let Some(d) = deviation {
            if !(d.is_finite() && d >= 0.0) {
                return Err(InputError::new_err(format!(
                    "monitor: deviation: {d} is not a finite distance >= 0"
                )));
            }
        }
        let s = with_schedule(&scenario.inner);
        let plan = match plan_text {
            Some(text) => Some(
                PlanFile::parse(text, "<plan>", &s)
                    .map_err(input_error)?
                    .trajectories,
            ),
            None => None,
        };
        if deviation.is_some() && plan.is_none() {
            return Err(InputError::new_err("monitor: deviation: needs the plan"));
        }
        Ok(Self {
            inner: coplan::monitor::Monitor::new(&s, plan.as_deref(), deviation),
        })
    }

    /// One sighting; the alarms it makes known, as JSON.
    fn report(
        &mut self,
        t: f64,
        observer: &str,
        agent: &str,
        position: Vec<f64>,
    ) -> PyResult<String> {
        let s = self.inner.scenario();
        // the fields as given (a name may hold a comma), checked as a report row's
        let (t, coordinates) = (
            t.to_string(),
            position.iter().map(|v| v.to_string()).collect::<Vec<_>>(),
        );
        let coordinates: Vec<&str> = coordinates.iter().map(String::as_str).collect();
        let sighting =
            coplan::monitor::sighting_from_fields(&t, observer, agent, &coordinates, 0, s)
                .map_err(|e| InputError::new_err(format!("monitor: {e}")))?;
        let alarms = self
            .inner
            .report(&sighting)
            .map_err(|e| InputError::new_err(format!("monitor: {e}")))?;
        let s = self.inner.scenario();
        Ok(
            serde_json::Value::from(alarms.iter().map(|a| alarm_json(s, a)).collect::<Vec<_>>())
                .to_string(),
        )
    }

    /// The end of the sightings at `t`: the windows that ended unconfirmed, as JSON.
    fn finish(&mut self, t: f64) -> String {
        let alarms = self.inner.finish(t);
        let s = self.inner.scenario();
        serde_json::Value::from(alarms.iter().map(|a| alarm_json(s, a)).collect::<Vec<_>>())
            .to_string()
    }

    /// `(confirmed, scheduled, alarms)`.
    fn summary(&self) -> (usize, usize, usize) {
        self.inner.summary()
    }
}

/// A point's first `dim` coordinates.
fn point(p: &coplan::geometry::Vec3, dim: usize) -> serde_json::Value {
    serde_json::json!(coplan::plan::point_to_vec(p, dim))
}

/// One zone's shape.
fn zone_json(z: &coplan::geometry::Zone, dim: usize) -> serde_json::Value {
    use coplan::geometry::Zone;
    match z {
        Zone::Point(q) => serde_json::json!({"kind": "point", "point": point(q, dim)}),
        Zone::Halfspace { normal, offset } => {
            serde_json::json!({"kind": "halfspace", "normal": point(normal, dim), "offset": offset})
        }
        Zone::Polygon(poly) => serde_json::json!({
            "kind": "polygon",
            "vertices": poly.vertices().iter().map(|v| point(v, 2)).collect::<Vec<_>>(),
        }),
        Zone::Box { min, max } => {
            serde_json::json!({"kind": "box", "min": point(min, dim), "max": point(max, dim)})
        }
    }
}

/// What a plot needs: boundary, obstacles, forbidden zones, agents, waypoints, sensors.
fn geometry_json(s: &Scenario) -> serde_json::Value {
    let d = s.dim;
    let boundary_json = |b: &Boundary| match b {
        Boundary::Polygon(poly) => zone_json(&coplan::geometry::Zone::Polygon(poly.clone()), d),
        Boundary::Box { min, max } => {
            serde_json::json!({"kind": "box", "min": point(min, d), "max": point(max, d)})
        }
    };
    let named = |zones: &[coplan::scenario::NamedZone]| -> Vec<serde_json::Value> {
        zones
            .iter()
            .map(|z| serde_json::json!({"name": z.name, "zone": zone_json(&z.zone, d)}))
            .collect()
    };
    // the world as written; with `[motion] radius`, the limits of the robots' centres too
    let (boundary, obstacles) = match &s.footprint {
        Some(f) => (&f.boundary, &f.obstacles),
        None => (&s.boundary, &s.obstacles),
    };
    let centre_limits = s.footprint.as_ref().map(|f| {
        serde_json::json!({
            "radius": f.radius,
            "boundary": boundary_json(&s.boundary),
            "obstacles": named(&s.obstacles),
        })
    });
    serde_json::json!({
        "dim": d,
        "boundary": boundary_json(boundary),
        "obstacles": named(obstacles),
        "centre_limits": centre_limits,
        "forbidden": named(&s.forbidden),
        "agents": s.agents.iter().map(|a| serde_json::json!({
            "name": a.name, "start": point(&a.start, d), "goal": point(&a.goal, d), "vmax": a.vmax,
        })).collect::<Vec<_>>(),
        "waypoints": s.waypoints.iter().map(|w| serde_json::json!({
            "agent": s.agents[w.agent].name, "position": point(&w.position, d),
            "window": w.window, "radius": w.radius,
        })).collect::<Vec<_>>(),
        "sensors": s.sensors.iter().map(|x| serde_json::json!({
            "name": x.name, "position": point(&x.position, d), "radius": x.radius,
            "window": x.window,
        })).collect::<Vec<_>>(),
        "observation_radius": s.observation_radius,
        "separation": s.separation,
    })
}

/// The module.
#[pymodule]
fn _coplan(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<NativeScenario>()?;
    m.add_class::<StopFlag>()?;
    m.add_class::<NativeMonitor>()?;
    m.add_function(wrap_pyfunction!(load_scenario, m)?)?;
    m.add_function(wrap_pyfunction!(load_scenario_file, m)?)?;
    m.add_function(wrap_pyfunction!(plan, m)?)?;
    m.add_function(wrap_pyfunction!(verify_trajectories, m)?)?;
    m.add_function(wrap_pyfunction!(verify_plan_text, m)?)?;
    m.add_function(wrap_pyfunction!(schedule, m)?)?;
    m.add_function(wrap_pyfunction!(render, m)?)?;
    m.add_function(wrap_pyfunction!(export_plan, m)?)?;
    m.add_function(wrap_pyfunction!(generate_scenario, m)?)?;
    m.add_function(wrap_pyfunction!(import_map, m)?)?;
    m.add("InputError", m.py().get_type::<InputError>())?;
    m.add("SolveError", m.py().get_type::<SolveError>())?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    Ok(())
}
