//! Scenario files (`docs/formats.md`, TOML or JSON): serde types of the file and their validation into
//! a [`Scenario`], with one error naming the file, the field and the problem.

use crate::geometry::{polygon::PolygonError, ConvexPolygon, Vec3, Zone};
use serde::Deserialize;
use std::path::Path;

/// A problem with an input file: which file, which field, what is wrong.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[error("{file}: {field}: {message}")]
pub struct InputError {
    /// The file's path as given.
    pub file: String,
    /// The field path, e.g. `agents[2].start` (`-` when the problem is the file as a whole).
    pub field: String,
    /// What is wrong.
    pub message: String,
}

impl InputError {
    /// A one-line error: control characters (a newline in an agent's name) are escaped.
    pub fn new(file: &str, field: impl Into<String>, message: impl Into<String>) -> Self {
        Self {
            file: one_line(file),
            field: one_line(&field.into()),
            message: one_line(&message.into()),
        }
    }
}

/// `text` with its control characters escaped (`\n`, `\t`, `\u{1b}`), so that a message is
/// one line whatever the input holds.
fn one_line(text: &str) -> String {
    text.chars()
        .flat_map(|c| {
            if c.is_control() {
                c.escape_default().collect::<Vec<_>>()
            } else {
                vec![c]
            }
        })
        .collect()
}

/// `line L, column C` of a byte offset.
fn line_column(text: &str, offset: usize) -> String {
    let before = &text[..offset.min(text.len())];
    let line = before.matches('\n').count() + 1;
    let column = before
        .rsplit('\n')
        .next()
        .map(|l| l.chars().count())
        .unwrap_or(0)
        + 1;
    format!("line {line}, column {column}")
}

// ------------------------------------------------------------------ the file, as written

#[derive(Deserialize, Debug)]
#[serde(deny_unknown_fields)]
struct RawScenario {
    name: String,
    #[serde(default)]
    description: Option<String>,
    time: RawTime,
    motion: RawMotion,
    #[serde(default)]
    sensing: Option<RawSensing>,
    world: RawWorld,
    agents: Vec<RawAgent>,
    #[serde(default)]
    waypoints: Vec<RawWaypoint>,
    #[serde(default)]
    schedule: Vec<RawSchedule>,
    #[serde(default)]
    sensors: Vec<RawSensor>,
    #[serde(default)]
    objective: Option<RawObjective>,
    #[serde(default)]
    security: Option<RawSecurity>,
    #[serde(default)]
    grid: Option<RawGrid>,
}

#[derive(Deserialize, Debug)]
#[serde(deny_unknown_fields)]
struct RawTime {
    horizon: f64,
    steps: i64,
}

#[derive(Deserialize, Debug)]
#[serde(deny_unknown_fields)]
struct RawMotion {
    vmax: f64,
    #[serde(default)]
    radius: Option<f64>,
    #[serde(default)]
    separation: Option<f64>,
}

#[derive(Deserialize, Debug)]
#[serde(deny_unknown_fields)]
struct RawSensing {
    observation_radius: f64,
}

#[derive(Deserialize, Debug)]
#[serde(deny_unknown_fields)]
struct RawBox {
    min: Vec<f64>,
    max: Vec<f64>,
}

#[derive(Deserialize, Debug)]
#[serde(deny_unknown_fields)]
struct RawWorld {
    #[serde(default)]
    boundary: Option<Vec<Vec<f64>>>,
    #[serde(default)]
    boundary_box: Option<RawBox>,
    #[serde(default)]
    obstacles: Vec<RawZone>,
    #[serde(default)]
    forbidden: Vec<RawZone>,
}

#[derive(Deserialize, Debug)]
#[serde(deny_unknown_fields)]
struct RawHalfspace {
    normal: Vec<f64>,
    offset: f64,
}

#[derive(Deserialize, Debug)]
#[serde(deny_unknown_fields)]
struct RawZone {
    name: String,
    #[serde(default)]
    polygon: Option<Vec<Vec<f64>>>,
    /// (added) a simple polygon, convex or not, split into convex parts
    #[serde(default)]
    outline: Option<Vec<Vec<f64>>>,
    #[serde(default)]
    point: Option<Vec<f64>>,
    #[serde(default)]
    halfspace: Option<RawHalfspace>,
    #[serde(rename = "box", default)]
    box_: Option<RawBox>,
}

/// `[world]` validated: non-convex polygons are split into their convex parts.
struct World {
    boundary: Boundary,
    obstacles: Vec<NamedZone>,
    forbidden: Vec<NamedZone>,
    footprint: Option<Footprint>,
}

#[derive(Deserialize, Debug)]
#[serde(deny_unknown_fields)]
struct RawAgent {
    name: String,
    start: Vec<f64>,
    goal: Vec<f64>,
    #[serde(default)]
    vmax: Option<f64>,
}

#[derive(Deserialize, Debug)]
#[serde(deny_unknown_fields)]
struct RawWaypoint {
    agent: String,
    position: Vec<f64>,
    window: [f64; 2],
    #[serde(default)]
    radius: Option<f64>,
}

#[derive(Deserialize, Debug)]
#[serde(deny_unknown_fields)]
struct RawSchedule {
    agents: [String; 2],
    window: [f64; 2],
}

#[derive(Deserialize, Debug)]
#[serde(deny_unknown_fields)]
struct RawSensor {
    #[serde(default)]
    name: Option<String>,
    position: Vec<f64>,
    radius: f64,
    window: [f64; 2],
    #[serde(default)]
    agents: Option<Vec<String>>,
}

#[derive(Deserialize, Debug, Default)]
#[serde(deny_unknown_fields)]
struct RawObjective {
    #[serde(default)]
    kind: Option<String>,
    #[serde(default)]
    cell: Option<f64>,
    #[serde(default)]
    prior_variance: Option<f64>,
    #[serde(default)]
    process_noise: Option<f64>,
    #[serde(default)]
    noise_floor: Option<f64>,
    #[serde(default)]
    noise_growth: Option<f64>,
    #[serde(default)]
    cutoff: Option<f64>,
    #[serde(default)]
    length_weight: Option<f64>,
    #[serde(default)]
    altitude: Option<f64>,
}

#[derive(Deserialize, Debug, Default)]
#[serde(deny_unknown_fields)]
struct RawSecurity {
    #[serde(default)]
    reachability: Option<bool>,
    #[serde(default)]
    formulation: Option<String>,
    #[serde(default)]
    margin: Option<f64>,
}

#[derive(Deserialize, Debug, Default)]
#[serde(deny_unknown_fields)]
struct RawGrid {
    #[serde(default)]
    cell: Option<f64>,
    #[serde(default)]
    collisions: Option<bool>,
}

// ------------------------------------------------------------------ the validated scenario

/// Largest coordinate magnitude accepted, metres (the figures and the geometry's tolerances are
/// built for it).
pub const MAX_COORDINATE: f64 = 1e6;
/// Largest scenario file read, bytes.
pub const MAX_FILE_BYTES: u64 = 64 << 20;
/// Most vertices of one polygon.
pub const MAX_VERTICES: usize = 100_000;
/// Most steps of a horizon.
pub const MAX_STEPS: usize = 20_000;
/// Most agents of a scenario.
pub const MAX_AGENTS: usize = 10_000;
/// Most agent-steps (`agents × steps`) of a scenario: about 4 GB of optimizer workspace.
pub const MAX_AGENT_STEPS: usize = 2_000_000;

/// Most cells of the exploration objective's field (`[objective] cell`).
pub const MAX_FIELD_CELLS: f64 = 1e6;
/// Most cells of the schedule planner's grid (`[grid] cell`).
pub const MAX_GRID_CELLS: f64 = 2e5;
/// A point as the scenario writes it: `[x, y]` in 2-D, `[x, y, z]` in 3-D.
fn point_text(p: &Vec3, dim: usize) -> String {
    let c: Vec<String> = p.iter().take(dim).map(|v| v.to_string()).collect();
    format!("[{}]", c.join(", "))
}

/// The longest name (of the scenario, an agent, a zone or a sensor), in characters.
pub const MAX_NAME_CHARS: usize = 1000;
/// The default `[security] margin`, as a fraction of the world's diagonal. The margin is a
/// numerical device: the optimizer's constraints tightened by it hold at the final plan to the
/// SOCP's accuracy (about 1e-9 m), so it only needs to be well above that and well below any
/// distance that matters. It was 2e-3 until issue 24: 0.02-0.04 m on the generated scenarios,
/// which cost a median 1.8 % of the objective (p90 3.4 %) against an NLP solver on the scenario
/// as written; at 2e-5 the cost is a median 0.02 % (p90 0.04 %) and the corpus is as secure.
/// A margin a user wants for robots that track their plan inexactly is theirs to set.
pub const DEFAULT_MARGIN: f64 = 2e-5;

/// The workspace boundary (C2: every agent stays inside).
#[derive(Clone, Debug, PartialEq)]
pub enum Boundary {
    /// A convex polygon (2-D).
    Polygon(ConvexPolygon),
    /// An axis-aligned box (3-D).
    Box {
        /// The lower corner.
        min: Vec3,
        /// The upper corner.
        max: Vec3,
    },
}

impl Boundary {
    /// Whether `p` is inside (or on) the boundary.
    pub fn contains(&self, p: &Vec3) -> bool {
        match self {
            Boundary::Polygon(poly) => poly.contains(p),
            Boundary::Box { min, max } => (0..3).all(|k| p[k] >= min[k] && p[k] <= max[k]),
        }
    }

    /// Axis-aligned bounding box.
    pub fn bounding_box(&self) -> (Vec3, Vec3) {
        match self {
            Boundary::Polygon(poly) => poly.bounding_box(),
            Boundary::Box { min, max } => (*min, *max),
        }
    }

    /// Signed distance to the boundary's edge: negative inside.
    pub fn signed_distance(&self, p: &Vec3) -> f64 {
        match self {
            Boundary::Polygon(poly) => poly.signed_distance(p),
            Boundary::Box { min, max } => Zone::Box {
                min: *min,
                max: *max,
            }
            .signed_distance(p),
        }
    }
}

/// A named convex zone: an obstacle or a forbidden ("safe") zone.
#[derive(Clone, Debug, PartialEq)]
pub struct NamedZone {
    /// The zone's name (unique among obstacles and forbidden zones).
    pub name: String,
    /// Its shape.
    pub zone: Zone,
    /// The index of the file's entry it comes from (`world.obstacles[i]` or
    /// `world.forbidden[i]`): a non-convex polygon gives several convex parts, `NAME#1`, ...
    pub source: usize,
}

/// The world as written, before `[motion] radius` shrank the boundary and grew the obstacles.
#[derive(Clone, Debug, PartialEq)]
pub struct Footprint {
    /// The robots' radius, metres.
    pub radius: f64,
    /// The boundary as written.
    pub boundary: Boundary,
    /// The obstacles as written (convex parts, in the same order as `Scenario::obstacles`).
    pub obstacles: Vec<NamedZone>,
}

/// A robot: its name, start, goal and speed limit.
#[derive(Clone, Debug, PartialEq)]
pub struct Agent {
    /// The name (unique).
    pub name: String,
    /// The start, observed by the base at t = 0.
    pub start: Vec3,
    /// The goal, observed by the base at the horizon.
    pub goal: Vec3,
    /// The speed limit, m/s (default: `[motion] vmax`).
    pub vmax: f64,
}

/// C3: `agent` is within `radius` of `position` at some step of `steps`.
#[derive(Clone, Debug, PartialEq)]
pub struct Waypoint {
    /// The agent's index.
    pub agent: usize,
    /// The position to visit.
    pub position: Vec3,
    /// The time window `[t0, t1]`, seconds.
    pub window: [f64; 2],
    /// The window in steps (first and last).
    pub steps: (usize, usize),
    /// The visit radius, metres.
    pub radius: f64,
}

/// C4: the two agents are within the observation radius at some step of `steps`.
#[derive(Clone, Debug, PartialEq)]
pub struct ScheduledObservation {
    /// The two agents' indices.
    pub agents: [usize; 2],
    /// The time window `[t0, t1]`, seconds.
    pub window: [f64; 2],
    /// The window in steps (first and last).
    pub steps: (usize, usize),
}

/// A trusted static observer.
#[derive(Clone, Debug, PartialEq)]
pub struct Sensor {
    /// Its label in figures and messages (default `sensor:K`, K its index; plan files always
    /// say `sensor:K`).
    pub name: String,
    /// The sensor's position.
    pub position: Vec3,
    /// Its range, metres.
    pub radius: f64,
    /// The time window it works in, seconds.
    pub window: [f64; 2],
    /// The window in steps (first and last).
    pub steps: (usize, usize),
    /// The agents it is scheduled to observe (each must come within `radius` in the window).
    /// A sensor without a list observes opportunistically and constrains nothing.
    pub agents: Vec<usize>,
}

/// What the trajectories optimize.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ObjectiveKind {
    /// Field uncertainty after a Kalman filter per cell (the paper's task).
    Exploration,
    /// The sum of squared step lengths.
    Length,
}

/// The objective and the exploration model's parameters (documented in `docs/objective.md`).
#[derive(Clone, Debug, PartialEq)]
pub struct ObjectiveSettings {
    /// `exploration` or `length`.
    pub kind: ObjectiveKind,
    /// Edge of the field's cells, metres (default: world size / 16).
    pub cell: f64,
    /// Prior variance of every cell at t = 0.
    pub prior_variance: f64,
    /// Process noise variance added per second.
    pub process_noise: f64,
    /// Measurement noise variance at zero distance.
    pub noise_floor: f64,
    /// Growth of the measurement noise variance with squared distance (per m²).
    pub noise_growth: f64,
    /// Cut-off radius beyond which an agent measures nothing, metres.
    pub cutoff: f64,
    /// Weight of the smoothing `length` term added to `exploration`.
    pub length_weight: f64,
    /// The height of the field's plane, metres (3-D): the bottom of the world by default,
    /// where the field's pull keeps drones low; a survey altitude keeps them there.
    pub altitude: f64,
}

/// Which reachability map the optimizer uses.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Formulation {
    /// The paper's projections (§IV).
    Paper,
    /// The exact focal-sum map (docs/paper-errata.md, "Beyond the paper").
    Focal,
}

/// `[security]`: the reachability constraints and their margin.
#[derive(Clone, Debug, PartialEq)]
pub struct Security {
    /// Enforce the reachability constraints (default true).
    pub reachability: bool,
    /// The reachability map (default `focal`).
    pub formulation: Formulation,
    /// Safety margin (metres) by which constraints are tightened inside the optimizer.
    pub margin: f64,
}

/// `[grid]`: the grid schedule planner's settings.
#[derive(Clone, Debug, PartialEq)]
pub struct GridSettings {
    /// The cell edge, metres (default: from the observation radius and the world size).
    pub cell: Option<f64>,
    /// Forbid two agents in one cell (default false).
    pub collisions: bool,
}

/// A validated scenario. Points are 3-D; `dim` says whether the file was 2-D (z = 0) or 3-D.
#[derive(Clone, Debug, PartialEq)]
pub struct Scenario {
    /// The scenario's name.
    pub name: String,
    /// A free-text description.
    pub description: Option<String>,
    /// The spatial dimension, 2 or 3.
    pub dim: usize,
    /// The horizon, seconds.
    pub horizon: f64,
    /// The number of time steps.
    pub steps: usize,
    /// The time step `horizon / steps`, seconds.
    pub dt: f64,
    /// The default speed limit, m/s.
    pub vmax: f64,
    /// `[motion] separation`: the least distance between any two agents, at every step and
    /// along the straight segments between steps, metres (0: none).
    pub separation: f64,
    /// The mutual observation radius, metres.
    pub observation_radius: f64,
    /// The workspace.
    pub boundary: Boundary,
    /// Obstacles (convex; grown by the robot radius when one is given).
    pub obstacles: Vec<NamedZone>,
    /// With `[motion] radius`, the boundary and obstacles as the file gives them (`boundary`
    /// and `obstacles` are then the limits of the robots' centres): what figures draw.
    pub footprint: Option<Footprint>,
    /// Forbidden (protected) zones.
    pub forbidden: Vec<NamedZone>,
    /// The agents.
    pub agents: Vec<Agent>,
    /// Waypoints with time windows.
    pub waypoints: Vec<Waypoint>,
    /// The co-observation schedule (empty: the grid planner makes one).
    pub schedule: Vec<ScheduledObservation>,
    /// Static sensors.
    pub sensors: Vec<Sensor>,
    /// The objective.
    pub objective: ObjectiveSettings,
    /// The security settings.
    pub security: Security,
    /// The grid planner's settings.
    pub grid: GridSettings,
    /// Sensor observations chosen by the grid planner for sensors that list no agents (not in
    /// the file; filled in by the pipeline).
    pub planned_sensor_observations: Vec<SensorObservationAt>,
}

/// Sensor `sensor` observes `agent` at `step`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct SensorObservationAt {
    /// The agent's index.
    pub agent: usize,
    /// The sensor's index.
    pub sensor: usize,
    /// The time step.
    pub step: usize,
}

impl Scenario {
    /// What the scenario allows but probably does not mean, one sentence each (the CLI prints
    /// them as warnings): forbidden zones that do not meet the workspace, so that they protect
    /// nothing.
    pub fn warnings(&self) -> Vec<String> {
        let workspace = match &self.boundary {
            Boundary::Polygon(p) => Zone::Polygon(p.clone()),
            Boundary::Box { min, max } => Zone::Box {
                min: *min,
                max: *max,
            },
        };
        let separation = (self.separation > 0.0
            && self.separation >= self.observation_radius
            && !self.schedule.is_empty())
        .then(|| {
            format!(
                "motion.separation ({} m) is not below sensing.observation_radius ({} m): no co-observation of the schedule can happen",
                self.separation, self.observation_radius
            )
        });
        separation
            .into_iter()
            .chain(self.forbidden.iter().filter_map(|z| {
                let i = z.source;
                let gap = convex_gap(&workspace, &z.zone);
                (gap > 1e-6).then(|| {
                    format!(
                        "world.forbidden[{i}] ({}): lies {gap:.3} m outside the workspace boundary, so it protects nothing",
                        z.name
                    )
                })
            }))
            .collect()
    }

    /// Reads and validates a scenario file (`.json` is JSON, anything else TOML).
    ///
    /// ```
    /// use coplan::scenario::Scenario;
    /// let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("scenarios/paper.toml");
    /// let s = Scenario::from_file(&path).unwrap();
    /// assert_eq!((s.agents.len(), s.dim), (3, 2));
    ///
    /// // bad input: one message naming the file, the field and the problem
    /// let text = std::fs::read_to_string(&path).unwrap().replace("horizon = 20.0", "horizon = -1");
    /// let e = Scenario::from_str(&text, "bad.toml", false).unwrap_err();
    /// assert_eq!((e.file.as_str(), e.field.as_str()), ("bad.toml", "time.horizon"));
    /// ```
    pub fn from_file(path: &Path) -> Result<Self, InputError> {
        let file = path.display().to_string();
        // refused before it is read: a scenario beyond the limits cannot be this large
        if let Ok(m) = std::fs::metadata(path) {
            if m.is_file() && m.len() > MAX_FILE_BYTES {
                return Err(InputError::new(
                    &file,
                    "-",
                    format!(
                        "{} bytes is more than a scenario within coplan's limits needs ({MAX_FILE_BYTES})",
                        m.len()
                    ),
                ));
            }
        }
        let text = std::fs::read_to_string(path)
            .map_err(|e| InputError::new(&file, "-", format!("cannot read the file: {e}")))?;
        let json = match path.extension().and_then(|e| e.to_str()) {
            Some(e) if e.eq_ignore_ascii_case("json") => true,
            None => false,
            Some(e) if e.eq_ignore_ascii_case("toml") => false,
            Some(e) => {
                return Err(InputError::new(
                    &file,
                    "-",
                    format!("unsupported scenario format `.{e}` (coplan reads TOML, or JSON by a `.json` extension)"),
                ))
            }
        };
        Self::from_str(&text, &file, json)
    }

    /// Parses and validates scenario text; `file` names it in errors.
    pub fn from_str(text: &str, file: &str, json: bool) -> Result<Self, InputError> {
        let value: serde_json::Value = if json {
            serde_json::from_str(text)
                .map_err(|e| InputError::new(file, "-", format!("JSON syntax error: {e}")))?
        } else {
            let table: toml::Table = toml::from_str(text).map_err(|e| {
                // one line: the message and where, not the multi-line excerpt
                let at = e
                    .span()
                    .map(|r| format!(" at {}", line_column(text, r.start)))
                    .unwrap_or_default();
                InputError::new(
                    file,
                    "-",
                    format!("TOML syntax error{at}: {}", e.message().trim_end()),
                )
            })?;
            let tv = toml::Value::Table(table);
            if let Some(path) = find_non_finite(&tv, String::new()) {
                return Err(InputError::new(
                    file,
                    path,
                    "must be a finite number (NaN or infinity given)",
                ));
            }
            serde_json::to_value(&tv)
                .map_err(|e| InputError::new(file, "-", format!("unsupported TOML value: {e}")))?
        };
        let raw: RawScenario = serde_path_to_error::deserialize(value).map_err(|e| {
            let path = e.path().to_string();
            let field = if path == "." { "-".to_string() } else { path };
            InputError::new(file, field, e.into_inner().to_string())
        })?;
        Validator { file }.validate(raw)
    }

    /// The length of the world's bounding-box diagonal.
    pub fn world_size(&self) -> f64 {
        let (lo, hi) = self.boundary.bounding_box();
        (hi - lo).norm()
    }

    /// The index of the agent named `name`.
    pub fn agent_index(&self, name: &str) -> Option<usize> {
        self.agents.iter().position(|a| a.name == name)
    }

    /// The step range `[first, last]` whose times `j dt` lie in `window` (inclusive, with a
    /// tolerance of 1e-9 dt), or `None` when it holds none.
    pub fn window_steps(window: [f64; 2], dt: f64, steps: usize) -> Option<(usize, usize)> {
        let lo = (window[0] / dt - 1e-9).ceil().max(0.0) as usize;
        let hi_f = (window[1] / dt + 1e-9).floor();
        if hi_f < 0.0 {
            return None;
        }
        let hi = (hi_f as usize).min(steps);
        (lo <= hi).then_some((lo, hi))
    }
}

fn find_non_finite(v: &toml::Value, path: String) -> Option<String> {
    match v {
        toml::Value::Float(f) if !f.is_finite() => {
            Some(if path.is_empty() { "-".into() } else { path })
        }
        toml::Value::Array(a) => a
            .iter()
            .enumerate()
            .find_map(|(i, x)| find_non_finite(x, format!("{path}[{i}]"))),
        toml::Value::Table(t) => t.iter().find_map(|(k, x)| {
            let p = if path.is_empty() {
                k.clone()
            } else {
                format!("{path}.{k}")
            };
            find_non_finite(x, p)
        }),
        _ => None,
    }
}

struct Validator<'a> {
    file: &'a str,
}

impl Validator<'_> {
    fn err(&self, field: impl Into<String>, msg: impl Into<String>) -> InputError {
        InputError::new(self.file, field, msg)
    }

    fn nonnegative_number(&self, field: &str, v: f64) -> Result<f64, InputError> {
        if !v.is_finite() || v < 0.0 {
            Err(self.err(field, format!("must be a non-negative number, got {v}")))
        } else {
            Ok(v)
        }
    }

    fn positive(&self, field: &str, v: f64) -> Result<f64, InputError> {
        if !v.is_finite() {
            Err(self.err(field, "must be a finite number"))
        } else if v <= 0.0 {
            Err(self.err(field, format!("must be positive, got {v}")))
        } else {
            Ok(v)
        }
    }

    fn point(
        &self,
        field: &str,
        p: &[f64],
        dim: &mut Option<(usize, String)>,
    ) -> Result<Vec3, InputError> {
        if p.len() != 2 && p.len() != 3 {
            return Err(self.err(
                field,
                format!("a point has 2 or 3 coordinates, got {}", p.len()),
            ));
        }
        if let Some(i) = p.iter().position(|v| !v.is_finite()) {
            return Err(self.err(format!("{field}[{i}]"), "must be a finite number"));
        }
        if let Some(i) = p.iter().position(|v| v.abs() > MAX_COORDINATE) {
            return Err(self.err(
                format!("{field}[{i}]"),
                format!(
                    "{} m is beyond coplan's limit of {MAX_COORDINATE:e} m from the origin",
                    p[i]
                ),
            ));
        }
        match dim {
            None => *dim = Some((p.len(), field.to_string())),
            Some((d, first)) if *d != p.len() => {
                return Err(self.err(
                    field,
                    format!(
                    "is {}-D but `{first}` is {d}-D: every point of a file has the same dimension",
                    p.len()
                ),
                ))
            }
            _ => {}
        }
        Ok(Vec3::new(p[0], p[1], if p.len() == 3 { p[2] } else { 0.0 }))
    }

    /// `[motion] radius`: the robot footprint. Robots stay points (their centres) in every
    /// constraint; the boundary shrinks and every obstacle grows by the radius instead (a
    /// polygon's edges move out, a box's faces: a superset of the obstacle's neighbourhood, so
    /// conservative). Also the world as written, for figures, when a radius changed it.
    fn footprint(
        &self,
        motion: &RawMotion,
        boundary: Boundary,
        obstacles: Vec<NamedZone>,
    ) -> Result<(Boundary, Vec<NamedZone>, Option<Footprint>), InputError> {
        let r = match motion.radius {
            None => return Ok((boundary, obstacles, None)),
            Some(r) => self.nonnegative_number("motion.radius", r)?,
        };
        if r == 0.0 {
            return Ok((boundary, obstacles, None));
        }
        let written = Footprint {
            radius: r,
            boundary: boundary.clone(),
            obstacles: obstacles.clone(),
        };
        let grow = |min: &Vec3, max: &Vec3, by: f64| {
            let flat = min.z == max.z;
            let v = Vec3::new(by, by, if flat { 0.0 } else { by });
            (min - v, max + v)
        };
        let boundary = match boundary {
            Boundary::Polygon(p) => Boundary::Polygon(p.offset(-r).map_err(|_| {
                self.err(
                    "motion.radius",
                    format!("the boundary shrunk by the robot radius {r} m leaves no room"),
                )
            })?),
            Boundary::Box { min, max } => {
                let (lo, hi) = grow(&min, &max, -r);
                if (0..3).any(|k| lo[k] > hi[k]) {
                    return Err(self.err(
                        "motion.radius",
                        format!("the boundary box shrunk by the robot radius {r} m leaves no room"),
                    ));
                }
                Boundary::Box { min: lo, max: hi }
            }
        };
        let obstacles = obstacles
            .into_iter()
            .map(|o| {
                let zone = match o.zone {
                    // growing keeps a polygon convex; only rounding on a degenerate sliver fails
                    Zone::Polygon(p) => Zone::Polygon(p.offset(r).map_err(|e| {
                        self.err(
                            format!("world.obstacles[{}]", o.source),
                            format!("cannot grow `{}` by motion.radius = {r} m: {e}", o.name),
                        )
                    })?),
                    Zone::Box { min, max } => {
                        let (lo, hi) = grow(&min, &max, r);
                        Zone::Box { min: lo, max: hi }
                    }
                    other => other,
                };
                Ok(NamedZone { zone, ..o })
            })
            .collect::<Result<Vec<_>, InputError>>()?;
        Ok((boundary, obstacles, Some(written)))
    }

    fn polygon(
        &self,
        field: &str,
        pts: &[Vec<f64>],
        dim: &mut Option<(usize, String)>,
    ) -> Result<ConvexPolygon, InputError> {
        let v2 = self.polygon_points(field, pts, dim)?;
        ConvexPolygon::new(&v2).map_err(|e| self.polygon_error(field, e))
    }

    fn polygon_error(&self, field: &str, e: PolygonError) -> InputError {
        let msg = match e {
            PolygonError::RepeatedVertex(i, j) => {
                format!("degenerate polygon: vertices {i} and {j} coincide")
            }
            PolygonError::NotConvex(_) if !field.starts_with("world.boundary") => format!(
                "invalid polygon: {e} (give a non-convex zone as `outline`: it is split into convex parts)"
            ),
            other => format!("invalid polygon: {other}"),
        };
        self.err(field, msg)
    }

    /// An obstacle or forbidden zone: one zone, or the convex parts of a non-convex polygon
    /// (named `NAME#1`, `NAME#2`, ...; `geometry::decompose`).
    fn zone_parts(
        &self,
        field: &str,
        source: usize,
        z: &RawZone,
        dim: &mut Option<(usize, String)>,
        allow_open: bool,
    ) -> Result<Vec<NamedZone>, InputError> {
        self.one_shape(field, z, allow_open)?;
        if let Some(pts) = &z.outline {
            let f = format!("{field}.outline");
            let v2 = self.polygon_points(&f, pts, dim)?;
            let parts = crate::geometry::decompose::overlapping_convex_parts(&v2)
                .map_err(|e| self.err(&f, format!("invalid outline: {e}")))?;
            let named = |k: usize| match parts.len() {
                1 => z.name.clone(),
                _ => format!("{}#{}", z.name, k + 1),
            };
            return Ok(parts
                .iter()
                .enumerate()
                .map(|(k, p)| NamedZone {
                    name: named(k),
                    zone: Zone::Polygon(p.clone()),
                    source,
                })
                .collect());
        }
        Ok(vec![NamedZone {
            name: z.name.clone(),
            zone: self.zone(field, z, dim, allow_open)?,
            source,
        }])
    }

    /// A polygon's vertices (2-D, finite, within the limits).
    fn polygon_points(
        &self,
        field: &str,
        pts: &[Vec<f64>],
        dim: &mut Option<(usize, String)>,
    ) -> Result<Vec<[f64; 2]>, InputError> {
        if pts.len() > MAX_VERTICES {
            return Err(self.err(
                field,
                format!(
                    "{} vertices is more than coplan handles in one polygon ({MAX_VERTICES})",
                    pts.len()
                ),
            ));
        }
        let mut v2 = Vec::with_capacity(pts.len());
        for (i, p) in pts.iter().enumerate() {
            let q = self.point(&format!("{field}[{i}]"), p, dim)?;
            if p.len() != 2 {
                return Err(self.err(
                    format!("{field}[{i}]"),
                    "polygons are 2-D: use `box` in 3-D",
                ));
            }
            v2.push([q.x, q.y]);
        }
        Ok(v2)
    }

    fn boxed(
        &self,
        field: &str,
        b: &RawBox,
        dim: &mut Option<(usize, String)>,
    ) -> Result<(Vec3, Vec3), InputError> {
        let lo = self.point(&format!("{field}.min"), &b.min, dim)?;
        let hi = self.point(&format!("{field}.max"), &b.max, dim)?;
        for k in 0..b.min.len() {
            if lo[k] >= hi[k] {
                return Err(self.err(
                    field,
                    format!(
                        "empty box: min[{k}] = {} is not below max[{k}] = {}",
                        lo[k], hi[k]
                    ),
                ));
            }
        }
        Ok((lo, hi))
    }

    /// Exactly one shape field is given.
    fn one_shape(&self, field: &str, z: &RawZone, allow_open: bool) -> Result<(), InputError> {
        let count = [
            z.polygon.is_some(),
            z.outline.is_some(),
            z.point.is_some(),
            z.halfspace.is_some(),
            z.box_.is_some(),
        ]
        .iter()
        .filter(|b| **b)
        .count();
        if count != 1 {
            return Err(self.err(
                field,
                format!(
                    "needs exactly one of `polygon`, `outline`, `box`{}, got {count}",
                    if allow_open {
                        ", `point`, `halfspace`"
                    } else {
                        ""
                    }
                ),
            ));
        }
        Ok(())
    }

    /// A zone that is not an `outline` (checked by `one_shape` first).
    fn zone(
        &self,
        field: &str,
        z: &RawZone,
        dim: &mut Option<(usize, String)>,
        allow_open: bool,
    ) -> Result<Zone, InputError> {
        if let Some(p) = &z.polygon {
            return Ok(Zone::Polygon(self.polygon(
                &format!("{field}.polygon"),
                p,
                dim,
            )?));
        }
        if let Some(b) = &z.box_ {
            let (lo, hi) = self.boxed(&format!("{field}.box"), b, dim)?;
            return Ok(if b.min.len() == 2 {
                Zone::Polygon(
                    ConvexPolygon::rectangle([lo.x, lo.y], [hi.x, hi.y])
                        .map_err(|e| self.err(format!("{field}.box"), e.to_string()))?,
                )
            } else {
                Zone::Box { min: lo, max: hi }
            });
        }
        if !allow_open {
            return Err(self.err(field, "an obstacle is a `polygon`, an `outline` or a `box`"));
        }
        if let Some(p) = &z.point {
            return Ok(Zone::Point(self.point(
                &format!("{field}.point"),
                p,
                dim,
            )?));
        }
        let h = z.halfspace.as_ref().expect("one shape (one_shape)");
        let n = self.point(&format!("{field}.halfspace.normal"), &h.normal, dim)?;
        if !h.offset.is_finite() {
            return Err(self.err(
                format!("{field}.halfspace.offset"),
                "must be a finite number",
            ));
        }
        let len = n.norm();
        if len == 0.0 {
            return Err(self.err(
                format!("{field}.halfspace.normal"),
                "must not be the zero vector",
            ));
        }
        Ok(Zone::Halfspace {
            normal: n / len,
            offset: h.offset / len,
        })
    }

    fn window(
        &self,
        field: &str,
        w: [f64; 2],
        horizon: f64,
        dt: f64,
        steps: usize,
    ) -> Result<(usize, usize), InputError> {
        if !w[0].is_finite() || !w[1].is_finite() {
            return Err(self.err(field, "must be finite numbers"));
        }
        if w[0] > w[1] {
            return Err(self.err(field, format!("reversed window [{}, {}]", w[0], w[1])));
        }
        if w[0] < 0.0 || w[1] > horizon + 1e-9 * horizon {
            return Err(self.err(
                field,
                format!(
                    "window [{}, {}] is outside [0, horizon = {horizon}]",
                    w[0], w[1]
                ),
            ));
        }
        Scenario::window_steps(w, dt, steps).ok_or_else(|| {
            self.err(field, format!(
                "window [{}, {}] contains no step time j*dt (dt = {dt}); widen it or put it on the step grid",
                w[0], w[1]
            ))
        })
    }

    /// Every name at most [`MAX_NAME_CHARS`] characters: names are drawn
    /// into figures and printed in messages (a zone name of a million characters made a PNG
    /// figure run for over a minute).
    fn name_lengths(&self, raw: &RawScenario) -> Result<(), InputError> {
        let mut names: Vec<(String, &str)> = vec![("name".into(), raw.name.as_str())];
        names.extend(
            raw.description
                .iter()
                .map(|d| ("description".into(), d.as_str())),
        );
        for (i, a) in raw.agents.iter().enumerate() {
            names.push((format!("agents[{i}].name"), a.name.as_str()));
        }
        for (kind, zs) in [
            ("obstacles", &raw.world.obstacles),
            ("forbidden", &raw.world.forbidden),
        ] {
            for (i, z) in zs.iter().enumerate() {
                names.push((format!("world.{kind}[{i}].name"), z.name.as_str()));
            }
        }
        for (i, k) in raw.sensors.iter().enumerate() {
            if let Some(n) = &k.name {
                names.push((format!("sensors[{i}].name"), n.as_str()));
            }
        }
        for (field, text) in names {
            let n = text.chars().count();
            if n > MAX_NAME_CHARS {
                return Err(self.err(
                    field,
                    format!("{n} characters, more than the {MAX_NAME_CHARS} a name may have"),
                ));
            }
        }
        Ok(())
    }

    fn agent_ref(&self, field: &str, name: &str, agents: &[Agent]) -> Result<usize, InputError> {
        agents.iter().position(|a| a.name == name).ok_or_else(|| {
            let known: Vec<&str> = agents.iter().map(|a| a.name.as_str()).collect();
            self.err(
                field,
                format!("unknown agent `{name}` (agents: {})", known.join(", ")),
            )
        })
    }

    fn validate(&self, raw: RawScenario) -> Result<Scenario, InputError> {
        if raw.name.trim().is_empty() {
            return Err(self.err("name", "must not be empty"));
        }
        self.name_lengths(&raw)?;
        let (horizon, dt, steps) = self.time(&raw.time)?;
        let vmax = self.positive("motion.vmax", raw.motion.vmax)?;
        let observation_radius = match &raw.sensing {
            Some(s) => self.positive("sensing.observation_radius", s.observation_radius)?,
            None => 1.0,
        };
        let mut dim: Option<(usize, String)> = None;
        let world = self.world(&raw, &mut dim)?;
        self.agent_count(raw.agents.len(), steps)?;
        let agents = self.agents(
            &raw.agents,
            &world.boundary,
            &world.obstacles,
            vmax,
            horizon,
            &mut dim,
        )?;
        let time = (horizon, dt, steps);
        let mut waypoints = self.waypoints(&raw.waypoints, &agents, time, &mut dim)?;
        let schedule = self.schedule(&raw.schedule, &agents, time)?;
        let sensors = self.sensors(&raw.sensors, &agents, time, &mut dim)?;
        let dim = dim.map(|d| d.0).unwrap_or(2);
        if let (3, Boundary::Polygon(_)) = (dim, &world.boundary) {
            return Err(self.err("world.boundary", "a 3-D scenario needs `boundary_box`"));
        }
        let (lo, hi) = world.boundary.bounding_box();
        let world_size = (hi - lo).norm();
        // Default waypoint radius: 1e-3 of the world size.
        for (w, raw_w) in waypoints.iter_mut().zip(&raw.waypoints) {
            if raw_w.radius.is_none() {
                w.radius = 1e-3 * world_size;
            }
        }
        let objective = self.objective(raw.objective.unwrap_or_default(), lo, hi)?;
        let security = self.security(raw.security.unwrap_or_default(), world_size)?;
        let grid = self.grid_settings(raw.grid.unwrap_or_default(), lo, hi)?;
        self.forbidden_coverage(&world, &agents, &waypoints)?;
        let separation = match raw.motion.separation {
            Some(d) => self.nonnegative_number("motion.separation", d)?,
            None => 0.0,
        };
        self.separated_ends(&agents, separation)?;
        Ok(Scenario {
            name: raw.name,
            description: raw.description,
            dim,
            horizon,
            steps,
            dt,
            vmax,
            separation,
            observation_radius,
            boundary: world.boundary,
            obstacles: world.obstacles,
            forbidden: world.forbidden,
            footprint: world.footprint,
            agents,
            waypoints,
            schedule,
            sensors,
            objective,
            security,
            grid,
            planned_sensor_observations: Vec::new(),
        })
    }

    /// `[motion] separation` can be met at the fixed ends: every two starts and every two goals
    /// at least `separation` apart.
    fn separated_ends(&self, agents: &[Agent], separation: f64) -> Result<(), InputError> {
        for i in 0..agents.len() {
            for k in 0..i {
                for (what, p, q) in [
                    ("start", agents[i].start, agents[k].start),
                    ("goal", agents[i].goal, agents[k].goal),
                ] {
                    let d = (p - q).norm();
                    if d < separation {
                        return Err(self.err(
                            format!("agents[{i}].{what}"),
                            format!(
                                "is {d:.3} m from agents[{k}].{what} ({}), closer than motion.separation = {separation} m",
                                agents[k].name
                            ),
                        ));
                    }
                }
            }
        }
        Ok(())
    }

    /// `[time]`: the horizon, the step and the number of steps.
    fn time(&self, raw: &RawTime) -> Result<(f64, f64, usize), InputError> {
        let horizon = self.positive("time.horizon", raw.horizon)?;
        if raw.steps <= 0 {
            return Err(self.err(
                "time.steps",
                format!("must be a positive integer, got {}", raw.steps),
            ));
        }
        if raw.steps > MAX_STEPS as i64 {
            return Err(self.err(
                "time.steps",
                format!(
                    "{} steps is more than coplan plans ({MAX_STEPS})",
                    raw.steps
                ),
            ));
        }
        let steps = raw.steps as usize;
        Ok((horizon, horizon / steps as f64, steps))
    }

    /// `[world]`: the boundary, the obstacles (grown by the footprint) and the forbidden
    /// zones, with unique zone names.
    fn world(
        &self,
        raw: &RawScenario,
        dim: &mut Option<(usize, String)>,
    ) -> Result<World, InputError> {
        let boundary = match (&raw.world.boundary, &raw.world.boundary_box) {
            (Some(_), Some(_)) => {
                return Err(self.err("world", "give `boundary` or `boundary_box`, not both"))
            }
            (None, None) => {
                return Err(self.err(
                    "world",
                    "missing the workspace: `boundary` (polygon) or `boundary_box`",
                ))
            }
            (Some(p), None) => Boundary::Polygon(self.polygon("world.boundary", p, dim)?),
            (None, Some(b)) => {
                let (lo, hi) = self.boxed("world.boundary_box", b, dim)?;
                Boundary::Box { min: lo, max: hi }
            }
        };
        let mut obstacles = Vec::new();
        for (i, z) in raw.world.obstacles.iter().enumerate() {
            let f = format!("world.obstacles[{i}]");
            obstacles.extend(self.zone_parts(&f, i, z, dim, false)?);
        }
        let (boundary, obstacles, footprint) = self.footprint(&raw.motion, boundary, obstacles)?;
        let mut forbidden = Vec::new();
        for (i, z) in raw.world.forbidden.iter().enumerate() {
            let f = format!("world.forbidden[{i}]");
            forbidden.extend(self.zone_parts(&f, i, z, dim, true)?);
        }
        let world = World {
            boundary,
            obstacles,
            forbidden,
            footprint,
        };
        self.unique_zone_names(&world)?;
        Ok(world)
    }

    /// Obstacles and forbidden zones share one name space.
    fn unique_zone_names(&self, w: &World) -> Result<(), InputError> {
        let mut names = std::collections::HashMap::new();
        let all = (w.obstacles.iter().map(|z| ("obstacles", z.source, z)))
            .chain(w.forbidden.iter().map(|z| ("forbidden", z.source, z)));
        for (list, i, z) in all {
            if let Some(prev) = names.insert(z.name.clone(), format!("world.{list}[{i}]")) {
                return Err(self.err(
                    format!("world.{list}[{i}].name"),
                    format!("duplicate zone name `{}` (also {prev})", z.name),
                ));
            }
        }
        Ok(())
    }

    /// At least one agent, and no more agents or agent-steps than coplan plans.
    fn agent_count(&self, agents: usize, steps: usize) -> Result<(), InputError> {
        if agents == 0 {
            return Err(self.err("agents", "at least one agent is needed"));
        }
        if agents > MAX_AGENTS || agents * steps > MAX_AGENT_STEPS {
            return Err(self.err(
                "agents",
                format!(
                    "{agents} agents x {steps} steps is more than coplan plans ({MAX_AGENTS} agents, {MAX_AGENT_STEPS} agent-steps)"
                ),
            ));
        }
        Ok(())
    }

    /// A protected zone that covers a start, a goal or a whole waypoint: no plan can be
    /// secure (the agent is seen there by the base, or must go there).
    fn forbidden_coverage(
        &self,
        w: &World,
        agents: &[Agent],
        waypoints: &[Waypoint],
    ) -> Result<(), InputError> {
        for (z, i) in w.forbidden.iter().map(|z| (z, z.source)) {
            for ag in agents {
                for (what, p) in [("start", &ag.start), ("goal", &ag.goal)] {
                    if z.zone.contains(p) {
                        return Err(self.err(
                            format!("world.forbidden[{i}]"),
                            format!("zone {:?} covers the {what} of agent {:?}: no plan can keep it unreachable", z.name, ag.name),
                        ));
                    }
                }
            }
            for (k, w) in waypoints.iter().enumerate() {
                if z.zone.signed_distance(&w.position) < -w.radius
                    || (w.radius == 0.0 && z.zone.contains(&w.position))
                {
                    return Err(self.err(
                        format!("waypoints[{k}]"),
                        format!("the waypoint lies inside forbidden zone {:?}: no plan can keep that zone unreachable", z.name),
                    ));
                }
            }
        }
        Ok(())
    }

    /// `[[agents]]`: unique names, start and goal inside the boundary and outside every
    /// obstacle, the goal reachable within the horizon.
    fn agents(
        &self,
        raw: &[RawAgent],
        boundary: &Boundary,
        obstacles: &[NamedZone],
        vmax: f64,
        horizon: f64,
        dim: &mut Option<(usize, String)>,
    ) -> Result<Vec<Agent>, InputError> {
        let mut agents: Vec<Agent> = Vec::new();
        let mut agent_index: std::collections::HashMap<&str, usize> = Default::default();
        for (i, a) in raw.iter().enumerate() {
            let f = format!("agents[{i}]");
            if a.name.trim().is_empty() || a.name.starts_with("sensor:") {
                return Err(self.err(
                    format!("{f}.name"),
                    "must be a non-empty name not starting with `sensor:`",
                ));
            }
            // a hash map, not a scan: 10^4 agents load in linear time
            if let Some(j) = agent_index.insert(a.name.as_str(), i) {
                return Err(self.err(
                    format!("{f}.name"),
                    format!("duplicate agent name `{}` (also agents[{j}])", a.name),
                ));
            }
            let start = self.point(&format!("{f}.start"), &a.start, dim)?;
            let goal = self.point(&format!("{f}.goal"), &a.goal, dim)?;
            for (what, p) in [("start", start), ("goal", goal)] {
                if !boundary.contains(&p) {
                    return Err(self.err(
                        format!("{f}.{what}"),
                        format!(
                            "{} is outside the world boundary",
                            point_text(&p, dim.as_ref().map_or(3, |d| d.0))
                        ),
                    ));
                }
                for z in obstacles {
                    if z.zone.contains(&p) {
                        return Err(self.err(
                            format!("{f}.{what}"),
                            format!("is inside obstacle `{}`", z.name),
                        ));
                    }
                }
            }
            let v = match a.vmax {
                Some(v) => self.positive(&format!("{f}.vmax"), v)?,
                None => vmax,
            };
            let reach = v * horizon;
            if (goal - start).norm() > reach * (1.0 + 1e-12) {
                return Err(self.err(
                    format!("{f}.goal"),
                    format!(
                        "is {:.3} m from the start, more than vmax * horizon = {reach:.3} m",
                        (goal - start).norm()
                    ),
                ));
            }
            agents.push(Agent {
                name: a.name.clone(),
                start,
                goal,
                vmax: v,
            });
        }
        Ok(agents)
    }

    /// `[[waypoints]]`: a known agent, a point, a window of the horizon (`time`: horizon, dt,
    /// steps); radius 0 when absent (set once the world's size is known).
    fn waypoints(
        &self,
        raw: &[RawWaypoint],
        agents: &[Agent],
        (horizon, dt, steps): (f64, f64, usize),
        dim: &mut Option<(usize, String)>,
    ) -> Result<Vec<Waypoint>, InputError> {
        let mut waypoints = Vec::new();
        for (i, w) in raw.iter().enumerate() {
            let f = format!("waypoints[{i}]");
            let agent = self.agent_ref(&format!("{f}.agent"), &w.agent, agents)?;
            let position = self.point(&format!("{f}.position"), &w.position, dim)?;
            let steps_range = self.window(&format!("{f}.window"), w.window, horizon, dt, steps)?;
            let radius = match w.radius {
                Some(r) => self.positive(&format!("{f}.radius"), r)?,
                None => 0.0, // set below, once the world size is known
            };
            waypoints.push(Waypoint {
                agent,
                position,
                window: w.window,
                steps: steps_range,
                radius,
            });
        }
        Ok(waypoints)
    }

    /// `[[schedule]]`: two different known agents and a window of the horizon.
    fn schedule(
        &self,
        raw: &[RawSchedule],
        agents: &[Agent],
        (horizon, dt, steps): (f64, f64, usize),
    ) -> Result<Vec<ScheduledObservation>, InputError> {
        let mut schedule = Vec::new();
        for (i, s) in raw.iter().enumerate() {
            let f = format!("schedule[{i}]");
            let a0 = self.agent_ref(&format!("{f}.agents[0]"), &s.agents[0], agents)?;
            let a1 = self.agent_ref(&format!("{f}.agents[1]"), &s.agents[1], agents)?;
            if a0 == a1 {
                return Err(self.err(format!("{f}.agents"), "an agent cannot observe itself"));
            }
            let steps_range = self.window(&format!("{f}.window"), s.window, horizon, dt, steps)?;
            schedule.push(ScheduledObservation {
                agents: [a0, a1],
                window: s.window,
                steps: steps_range,
            });
        }
        Ok(schedule)
    }

    /// `[[sensors]]`: a point, a radius, a window, and the agents it must observe (each once).
    fn sensors(
        &self,
        raw: &[RawSensor],
        agents: &[Agent],
        (horizon, dt, steps): (f64, f64, usize),
        dim: &mut Option<(usize, String)>,
    ) -> Result<Vec<Sensor>, InputError> {
        let mut sensors = Vec::new();
        for (i, s) in raw.iter().enumerate() {
            let f = format!("sensors[{i}]");
            let position = self.point(&format!("{f}.position"), &s.position, dim)?;
            let radius = self.positive(&format!("{f}.radius"), s.radius)?;
            let steps_range = self.window(&format!("{f}.window"), s.window, horizon, dt, steps)?;
            let mut list = Vec::new();
            for (k, n) in s.agents.iter().flatten().enumerate() {
                let idx = self.agent_ref(&format!("{f}.agents[{k}]"), n, agents)?;
                if list.contains(&idx) {
                    return Err(self.err(
                        format!("{f}.agents[{k}]"),
                        format!("agent `{n}` is listed twice"),
                    ));
                }
                list.push(idx);
            }
            sensors.push(Sensor {
                name: s.name.clone().unwrap_or_else(|| format!("sensor:{i}")),
                position,
                radius,
                window: s.window,
                steps: steps_range,
                agents: list,
            });
        }
        Ok(sensors)
    }

    /// `[objective]`, with its defaults scaled to the world (`lo`, `hi`: its bounding box).
    fn objective(
        &self,
        ro: RawObjective,
        lo: Vec3,
        hi: Vec3,
    ) -> Result<ObjectiveSettings, InputError> {
        let kind = match ro.kind.as_deref() {
            None | Some("exploration") => ObjectiveKind::Exploration,
            Some("length") => ObjectiveKind::Length,
            Some(k) => {
                return Err(self.err(
                    "objective.kind",
                    format!("unknown objective `{k}` (expected `exploration` or `length`)"),
                ))
            }
        };
        let opt_pos = |field: &str, v: Option<f64>, default: f64| -> Result<f64, InputError> {
            match v {
                Some(v) => self.positive(field, v),
                None => Ok(default),
            }
        };
        let nonneg = |field: &str, v: Option<f64>, default: f64| -> Result<f64, InputError> {
            match v {
                Some(v) if !(v >= 0.0) || !v.is_finite() => {
                    Err(self.err(field, format!("must be a non-negative number, got {v}")))
                }
                Some(v) => Ok(v),
                None => Ok(default),
            }
        };
        let extent = (hi - lo).xy().amax();
        let objective = ObjectiveSettings {
            kind,
            cell: opt_pos("objective.cell", ro.cell, extent / 16.0)?,
            prior_variance: opt_pos("objective.prior_variance", ro.prior_variance, 1.0)?,
            process_noise: nonneg("objective.process_noise", ro.process_noise, 0.0)?,
            noise_floor: opt_pos("objective.noise_floor", ro.noise_floor, 0.1)?,
            noise_growth: opt_pos("objective.noise_growth", ro.noise_growth, 1.0)?,
            cutoff: opt_pos("objective.cutoff", ro.cutoff, extent / 4.0)?,
            length_weight: nonneg("objective.length_weight", ro.length_weight, 0.05)?,
            altitude: match ro.altitude {
                None => lo.z,
                Some(z) if z.is_finite() && (lo.z..=hi.z).contains(&z) => z,
                Some(z) => {
                    return Err(self.err(
                        "objective.altitude",
                        format!(
                            "{z} is not within the world's heights, {} to {} m (in 2-D the field is the plane z = 0)",
                            lo.z, hi.z
                        ),
                    ))
                }
            },
        };
        // the field's cells: a limit on their number, counted in floating point
        let field_cells =
            ((hi.x - lo.x) / objective.cell).ceil() * ((hi.y - lo.y) / objective.cell).ceil();
        if kind == ObjectiveKind::Exploration && !(field_cells <= MAX_FIELD_CELLS) {
            return Err(self.err(
                "objective.cell",
                format!(
                    "{} m cells make {field_cells:.3e} cells of the field, more than coplan handles ({MAX_FIELD_CELLS:e}); use a larger cell",
                    objective.cell
                ),
            ));
        }
        Ok(objective)
    }

    /// `[security]`; the default margin is [`DEFAULT_MARGIN`] of the world's size.
    fn security(&self, rs: RawSecurity, world_size: f64) -> Result<Security, InputError> {
        let nonneg = |field: &str, v: Option<f64>, default: f64| -> Result<f64, InputError> {
            match v {
                Some(v) if !(v >= 0.0) || !v.is_finite() => {
                    Err(self.err(field, format!("must be a non-negative number, got {v}")))
                }
                Some(v) => Ok(v),
                None => Ok(default),
            }
        };
        let formulation = match rs.formulation.as_deref() {
            None | Some("focal") => Formulation::Focal,
            Some("paper") => Formulation::Paper,
            Some(f) => {
                return Err(self.err(
                    "security.formulation",
                    format!("unknown formulation `{f}` (expected `paper` or `focal`)"),
                ))
            }
        };
        Ok(Security {
            reachability: rs.reachability.unwrap_or(true),
            formulation,
            margin: nonneg("security.margin", rs.margin, DEFAULT_MARGIN * world_size)?,
        })
    }

    /// `[grid]`: the cell (bounded in number over the world's box) and collisions.
    fn grid_settings(&self, rg: RawGrid, lo: Vec3, hi: Vec3) -> Result<GridSettings, InputError> {
        Ok(GridSettings {
            cell: match rg.cell {
                Some(c) => {
                    let c = self.positive("grid.cell", c)?;
                    let n = ((hi.x - lo.x) / c).ceil() * ((hi.y - lo.y) / c).ceil();
                    if !(n <= MAX_GRID_CELLS) {
                        return Err(self.err(
                            "grid.cell",
                            format!("{c} m cells make {n:.3e} grid cells, more than the schedule planner handles ({MAX_GRID_CELLS:e}); use a larger cell"),
                        ));
                    }
                    Some(c)
                }
                None => None,
            },
            collisions: rg.collisions.unwrap_or(true),
        })
    }
}

/// The distance between two closed convex sets by alternating projections (von Neumann): the
/// iterates `p ← Π_A(Π_B(p))` converge to a pair of nearest points when the sets are disjoint
/// and into their intersection when they meet (gap → 0).
fn convex_gap(a: &Zone, b: &Zone) -> f64 {
    let mut p = a.nearest_point(&b.nearest_point(&Vec3::zeros()));
    let mut gap = f64::INFINITY;
    for _ in 0..500 {
        let q = b.nearest_point(&p);
        let next = a.nearest_point(&q);
        gap = (next - q).norm();
        if (next - p).norm() <= 1e-12 * (1.0 + gap) {
            break;
        }
        p = next;
    }
    gap
}
