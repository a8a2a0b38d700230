//! The constraints of one solve and their ADMM variables `D`, `z`, `u`, built at a point and
//! rebuilt (screened again) when the window choices change or the points move far.

use super::screening;
use super::workspace::Workspace;
use super::{lap, project_all, PhaseTimes, Settings, SolveError};
use crate::geometry::Vec3;
use crate::objective::Objective;
use crate::scenario::{Scenario, SensorObservationAt};
use crate::solve::choices::{observations_of, Choices, Observation};
use crate::solve::constraints::{
    obstacle::{self, ObstacleKey},
    reachability::{self, ReachabilityKey},
    separation::{self, SeparationKey},
    Constraint, Realizes,
};
use crate::solve::problem::Problem;
use std::time::Instant;

/// The constraints of a solve and their ADMM variables. `constraints` holds the base
/// constraints, then the screened obstacle constraints (`obstacles`, in key order), the
/// screened separation constraints (`separations`) and the screened reachability constraints
/// (`zones`).
pub(super) struct State {
    pub constraints: Vec<Constraint>,
    pub n_base: usize,
    pub obstacles: Vec<ObstacleKey>,
    pub separations: Vec<SeparationKey>,
    pub zones: Vec<ReachabilityKey>,
    /// The points where the screened lists were made.
    pub screened_at: Vec<Vec3>,
    pub ws: Workspace,
    pub d: Vec<f64>,
    pub z: Vec<f64>,
    pub u: Vec<f64>,
}

/// A carried constraint's `z` and `u` rows.
type Rows = (Vec<f64>, Vec<f64>);

/// What a rebuild carries over: the base constraints and the screened ones (with their chosen
/// faces, windows and directions) and their `z` and `u` rows. Reachability constraints are
/// written anew, their rows carried.
#[derive(Default)]
pub(super) struct Carried {
    pub base: Vec<Constraint>,
    base_rows: Rows,
    obstacles: Vec<(ObstacleKey, Constraint, Rows)>,
    separations: Vec<(SeparationKey, Constraint, Rows)>,
    zones: Vec<(ReachabilityKey, Rows)>,
}

impl Carried {
    /// Only base constraints (a first build).
    pub fn base(base: Vec<Constraint>) -> Self {
        Self {
            base,
            ..Default::default()
        }
    }
}

impl State {
    /// The `z` and `u` rows of constraint `i`.
    fn rows(&self, i: usize) -> Rows {
        let a = self.ws.slots[i].offset;
        let b = a + self.constraints[i].map.rows();
        (self.z[a..b].to_vec(), self.u[a..b].to_vec())
    }

    /// Takes the state apart for [`build`].
    pub fn carry(&mut self) -> Carried {
        let n_obst = self.obstacles.len();
        let n_sep = self.separations.len();
        let base_end = self
            .ws
            .slots
            .get(self.n_base)
            .map_or(self.z.len(), |sl| sl.offset);
        let base_rows = (self.z[..base_end].to_vec(), self.u[..base_end].to_vec());
        let first_sep = self.n_base + n_obst;
        let first_zone = first_sep + n_sep;
        let rows: Vec<Rows> = (self.n_base..self.constraints.len())
            .map(|i| self.rows(i))
            .collect();
        let mut rows = rows.into_iter();
        self.constraints.truncate(first_zone);
        let seps: Vec<Constraint> = self.constraints.drain(first_sep..).collect();
        let obst: Vec<Constraint> = self.constraints.drain(self.n_base..).collect();
        let obstacles = std::mem::take(&mut self.obstacles)
            .into_iter()
            .zip(obst)
            .zip(rows.by_ref().take(n_obst))
            .map(|((k, c), r)| (k, c, r))
            .collect();
        let separations = std::mem::take(&mut self.separations)
            .into_iter()
            .zip(seps)
            .zip(rows.by_ref().take(n_sep))
            .map(|((k, c), r)| (k, c, r))
            .collect();
        let zones = std::mem::take(&mut self.zones)
            .into_iter()
            .zip(rows)
            .collect();
        Carried {
            base: self.constraints.drain(..).collect(),
            base_rows,
            obstacles,
            separations,
            zones,
        }
    }

    /// Drops what [`State::carry`] leaves behind, the workspace and the iterates: a rebuild
    /// then builds the next workspace in their place instead of beside them (two workspaces
    /// at once were the peak of large fleets: the hall at 1000 × 400 reached 4.5 GB).
    pub fn release(&mut self) {
        self.ws.release();
        self.d = Vec::new();
        self.z = Vec::new();
        self.u = Vec::new();
        self.screened_at = Vec::new();
        self.constraints = Vec::new();
    }
}

/// For each of `keys` (sorted), the carried entry with the same key if there is one (`carried`
/// sorted too): a merge join.
fn match_carried<K: Ord, T>(keys: &[K], carried: Vec<(K, T)>) -> Vec<Option<T>> {
    let mut old = carried.into_iter().peekable();
    keys.iter()
        .map(|key| {
            while old.next_if(|o| o.0 < *key).is_some() {}
            old.next_if(|o| o.0 == *key).map(|o| o.1)
        })
        .collect()
}

/// The screened constraints of `keys` (in order): carried ones kept, with their rows and their
/// index in `keys`; new ones written by `make`.
fn screen<K: Ord + Copy>(
    keys: &[K],
    carried: Vec<(K, Constraint, Rows)>,
    make: impl Fn(K) -> Constraint,
) -> (Vec<Constraint>, Vec<(usize, Rows)>) {
    let carried = carried.into_iter().map(|(k, c, r)| (k, (c, r))).collect();
    let (mut constraints, mut kept) = (Vec::with_capacity(keys.len()), Vec::new());
    for (key, old) in keys.iter().zip(match_carried(keys, carried)) {
        match old {
            Some((c, rows)) => {
                kept.push((constraints.len(), rows));
                constraints.push(c);
            }
            None => constraints.push(make(*key)),
        }
    }
    (constraints, kept)
}

/// The carried rows of the keys still in `keys`, with their index in `keys`.
fn keep_rows<K: Ord>(keys: &[K], carried: Vec<(K, Rows)>) -> Vec<(usize, Rows)> {
    match_carried(keys, carried)
        .into_iter()
        .enumerate()
        .filter_map(|(i, rows)| rows.map(|r| (i, r)))
        .collect()
}

/// The constraints at `positions` and a workspace for them: the carried base constraints, the
/// screened obstacles and separations, the screened reachability constraints of the realized
/// intervals; `z` the projection of `D(x)` and `u` zero, except for carried constraints, which
/// keep theirs.
pub(super) fn build(
    problem: &Problem,
    settings: &Settings,
    carried: Carried,
    objective: &dyn Objective,
    positions: &[Vec3],
    times: &mut PhaseTimes,
) -> Result<State, SolveError> {
    let t = Instant::now();
    let s = problem.scenario;
    let r = settings.screening;
    let n_base = carried.base.len();
    let mut constraints = carried.base;
    let obstacles = screening::near_obstacles(problem, positions, r);
    let (obstacle_constraints, kept_obstacles) = screen(&obstacles, carried.obstacles, |k| {
        obstacle::admm_constraint(problem, k, positions)
    });
    constraints.extend(obstacle_constraints);
    let separations = screening::near_pairs(s, positions, r);
    let (separation_constraints, kept_separations) =
        screen(&separations, carried.separations, |k| {
            separation::admm_constraint(problem, k, positions)
        });
    constraints.extend(separation_constraints);
    let intervals = if settings.reachability {
        screening::intervals(problem, &choices(s, &constraints))
    } else {
        Vec::new()
    };
    let zones = screening::near_zones(problem, &intervals, positions, r);
    constraints.extend(reachability::admm_constraints(
        problem,
        &zones,
        settings.formulation,
    ));
    let ws = Workspace::new(
        problem.points.clone(),
        &constraints,
        &objective.hessian_model(),
    )?;
    let rows = ws.total_rows;
    let mut st = State {
        constraints,
        n_base,
        obstacles,
        separations,
        zones: Vec::new(),
        screened_at: positions.to_vec(),
        ws,
        d: vec![0.0; rows],
        z: vec![0.0; rows],
        u: vec![0.0; rows],
    };
    st.ws.evaluate(&st.constraints, positions, &mut st.d);
    st.z.copy_from_slice(&st.d);
    project_all(&mut st);
    let (zb, ub) = carried.base_rows;
    st.z[..zb.len()].copy_from_slice(&zb);
    st.u[..ub.len()].copy_from_slice(&ub);
    let first_sep = n_base + st.obstacles.len();
    let first_zone = first_sep + st.separations.len();
    let kept_zones = keep_rows(&zones, carried.zones);
    let placed = |first: usize, kept: Vec<(usize, Rows)>| {
        kept.into_iter().map(move |(i, rows)| (first + i, rows))
    };
    for (i, (z, u)) in placed(n_base, kept_obstacles)
        .chain(placed(first_sep, kept_separations))
        .chain(placed(first_zone, kept_zones))
    {
        let at = st.ws.slots[i].offset;
        st.z[at..at + z.len()].copy_from_slice(&z);
        st.u[at..at + u.len()].copy_from_slice(&u);
    }
    st.zones = zones;
    lap(&mut times.setup, t);
    Ok(st)
}

/// The step chosen by every windowed constraint, for the refinement (which keeps them): each
/// constraint reports what it realizes ([`Constraint::realized`]).
pub(crate) fn choices(s: &Scenario, constraints: &[Constraint]) -> Choices {
    let mut out = Choices {
        waypoints: vec![0; s.waypoints.len()],
        schedule: vec![0; s.schedule.len()],
        sensors: Vec::new(),
    };
    for r in constraints.iter().filter_map(Constraint::realized) {
        match r.what {
            Realizes::Waypoint { index } => out.waypoints[index] = r.step,
            Realizes::CoObservation { index } => out.schedule[index] = r.step,
            Realizes::Sensor { agent, sensor } => out.sensors.push(SensorObservationAt {
                agent,
                sensor,
                step: r.step,
            }),
        }
    }
    out
}

/// The observations realized by the windowed constraints' current choices.
pub(crate) fn realized_observations(s: &Scenario, constraints: &[Constraint]) -> Vec<Observation> {
    observations_of(s, &choices(s, constraints))
}
