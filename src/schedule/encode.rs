//! The SAT encoding of the grid planner (see the module docs of [`super`]): the grid model's
//! clauses ([`build`]) and the lazily added security cuts ([`solve_secure`]).

use super::security::FocalTest;
use super::{
    check, grid::Grid, Culprit, ExtraSensor, GridCoObservation, GridPlan, GridSensorObservation,
    Infeasible, PlannerOptions, ScheduleError, ScheduleOutcome, SearchStatistics, Stopped,
};
use crate::scenario::Scenario;
use rustsat::solvers::{Solve, SolveIncremental, SolverResult};
use rustsat::types::{Clause, Lit, TernaryVal};
use rustsat_batsat::BasicSolver;
use std::collections::HashSet;

const NONE: u32 = u32::MAX;

/// How many literals of a positive cut clause one negative clause is worth (see [`add_cuts`]).
const NEGATIVE_FORM_COST: usize = 1;

struct Encoder {
    solver: BasicSolver,
    next: u32,
    /// What the calls did so far.
    stats: SearchStatistics,
}

/// What the search looks for.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Mode {
    /// A schedule: any two agents in range observe each other, the planner picks which
    /// meetings the security needs.
    Plan,
    /// Paths that realize the scenario's own `[[schedule]]`: every entry's two agents in range
    /// at a tick of its window, and only those meetings (and the sensors) count as
    /// observations. With `secure`, the security cuts hold over those observations; without,
    /// none is added (paths that only keep the schedule, the waypoints and the sensors).
    Realize {
        /// Add the security cuts.
        secure: bool,
    },
}

/// Why a search ended without an answer.
pub(crate) enum Halt {
    /// [`PlannerOptions::time_limit`] or [`PlannerOptions::decision_limit`] came first.
    TimeLimit,
    /// The encoding or the solver failed.
    Failed(ScheduleError),
}

impl From<ScheduleError> for Halt {
    fn from(e: ScheduleError) -> Self {
        Self::Failed(e)
    }
}

impl Encoder {
    fn var(&mut self) -> Lit {
        self.var_preferring(None)
    }
    /// A new variable that the solver first tries as `phase` (when given).
    fn var_preferring(&mut self, phase: Option<bool>) -> Lit {
        use batsat::SolverInterface;
        let pol = match phase {
            Some(true) => batsat::lbool::TRUE,
            Some(false) => batsat::lbool::FALSE,
            None => batsat::lbool::UNDEF,
        };
        // created in order, so the solver's index is ours (rustsat maps indices one to one)
        let v = self.solver.batsat_mut().new_var(pol, true);
        debug_assert_eq!(v.idx(), self.next);
        let l = Lit::positive(self.next);
        self.next += 1;
        l
    }
    fn clause(&mut self, lits: &[Lit]) -> Result<(), ScheduleError> {
        self.solver
            .add_clause(Clause::from(lits))
            .map_err(|e| ScheduleError::Solver(e.to_string()))
    }
    /// At most one of `lits` (sequential counter, Sinz 2005; pairwise for small sets).
    fn at_most_one(&mut self, lits: &[Lit]) -> Result<(), ScheduleError> {
        if lits.len() <= 5 {
            for i in 0..lits.len() {
                for j in i + 1..lits.len() {
                    self.clause(&[!lits[i], !lits[j]])?;
                }
            }
            return Ok(());
        }
        let mut prev: Option<Lit> = None;
        for (i, &x) in lits.iter().enumerate() {
            let r = self.var();
            self.clause(&[!x, r])?;
            if let Some(p) = prev {
                self.clause(&[!p, r])?;
                self.clause(&[!x, !p])?;
            }
            if i + 1 < lits.len() {
                prev = Some(r);
            }
        }
        Ok(())
    }
    /// Sequential counter over `lits` up to `bound + 1`: returns `c` with `c[j]` implied by
    /// "at least `j + 1` of `lits` are true" (assume `!c[m]` for "at most m").
    fn counter(&mut self, lits: &[Lit], bound: usize) -> Result<Vec<Lit>, ScheduleError> {
        let width = bound + 1;
        let mut prev: Vec<Lit> = Vec::new();
        for &x in lits {
            let cur: Vec<Lit> = (0..width).map(|_| self.var()).collect();
            self.clause(&[!x, cur[0]])?;
            for j in 0..width {
                if let Some(&p) = prev.get(j) {
                    self.clause(&[!p, cur[j]])?;
                }
                if j > 0 {
                    if let Some(&p) = prev.get(j - 1) {
                        self.clause(&[!x, !p, cur[j]])?;
                    }
                }
            }
            prev = cur;
        }
        Ok(prev)
    }
    /// Stops every later call at `deadline`, or once `decisions` (shared by every instance of
    /// a search) passes its limit: batsat asks its callback before each decision, so the
    /// count is the same on every machine.
    fn stop_at(
        &mut self,
        deadline: Option<std::time::Instant>,
        decisions: Option<(std::sync::Arc<std::sync::atomic::AtomicU64>, u64)>,
    ) {
        use std::sync::atomic::Ordering;
        self.solver.batsat_mut().cb_mut().set_stop(move || {
            let over_work = decisions
                .as_ref()
                .is_some_and(|(n, limit)| n.fetch_add(1, Ordering::Relaxed) >= *limit);
            over_work || deadline.is_some_and(|d| std::time::Instant::now() >= d)
        });
    }
    /// One SAT call under `assumptions`: satisfiable or not, or [`Halt::TimeLimit`].
    fn solve(&mut self, assumptions: &[Lit]) -> Result<bool, Halt> {
        use batsat::SolverInterface;
        let t = std::time::Instant::now();
        let result = self
            .solver
            .solve_assumps(assumptions)
            .map_err(|e| ScheduleError::Solver(e.to_string()))?;
        let seconds = t.elapsed().as_secs_f64();
        let st = &mut self.stats;
        st.sat_calls += 1;
        st.sat_seconds += seconds;
        st.hardest_call = st.hardest_call.max(seconds);
        let b = self.solver.batsat_ref();
        st.conflicts = b.num_conflicts();
        st.decisions = b.num_decisions();
        st.clauses = b.num_clauses() as usize;
        st.variables = b.num_vars() as usize;
        match result {
            SolverResult::Sat => Ok(true),
            SolverResult::Unsat => Ok(false),
            SolverResult::Interrupted => Err(Halt::TimeLimit),
        }
    }
}

/// The built instance and what is needed to read a model back.
struct Instance {
    enc: Encoder,
    n_agents: usize,
    ticks: usize,
    /// x[(a * (ticks + 1) + k) * cells + c]: agent `a` is in cell `c` at tick `k`.
    x: Vec<u32>,
    cells: usize,
    /// `observed[a][k]`: agent `a` counts as observed at tick `k` (true at 0 and at the end).
    observed: Vec<Vec<Lit>>,
    meet: Vec<(usize, usize, usize, Lit)>,
    sensed: Vec<(usize, usize, usize, Lit)>,
    virtual_sensors: Vec<(usize, usize, Lit)>,
    virtual_count: Vec<Lit>,
    /// One selector per agent guarding its security cuts (assumed true, false to drop them).
    security: Vec<Lit>,
    start_cells: Vec<usize>,
    goal_cells: Vec<usize>,
    /// The cut families already added.
    cuts: HashSet<CutKey>,
    /// Cut clauses added so far (for the statistics).
    cut_clauses: usize,
}

impl Instance {
    fn x(&self, a: usize, k: usize, c: usize) -> Option<Lit> {
        let v = self.x[(a * (self.ticks + 1) + k) * self.cells + c];
        (v != NONE).then(|| Lit::positive(v))
    }

    fn value(&self, l: Lit) -> bool {
        matches!(self.enc.solver.lit_val(l), Ok(TernaryVal::True))
    }

    /// The cell of every agent at every tick in the current model.
    fn paths(&self) -> Vec<Vec<usize>> {
        (0..self.n_agents)
            .map(|a| {
                (0..=self.ticks)
                    .map(|k| {
                        (0..self.cells)
                            .find(|&c| self.x(a, k, c).is_some_and(|l| self.value(l)))
                            .expect("one cell per tick")
                    })
                    .collect()
            })
            .collect()
    }

    /// What the search did so far.
    fn statistics(&self) -> SearchStatistics {
        SearchStatistics {
            cut_families: self.cuts.len(),
            cut_clauses: self.cut_clauses,
            ..self.enc.stats
        }
    }

    /// The ticks at which agent `a` is observed in the current model.
    fn observation_ticks(&self, a: usize) -> Vec<usize> {
        (0..=self.ticks)
            .filter(|&k| self.value(self.observed[a][k]))
            .collect()
    }
}

/// The grid model without security: positions, moves, collisions, observations, waypoints,
/// with every agent at its goal from tick `arrival` on.
fn build(
    s: &Scenario,
    g: &Grid,
    options: &PlannerOptions,
    mode: Mode,
    arrival: usize,
) -> Result<Instance, ScheduleError> {
    let (with_virtual, max_virtual) = (options.suggest_sensors, options.max_extra_sensors);
    let n = s.agents.len();
    let mut inst = positions(s, g, arrival)?;
    moves(&mut inst, g)?;
    if s.grid.collisions {
        collisions(&mut inst)?;
    }
    let mut justifications: Vec<Vec<Vec<Lit>>> = vec![vec![Vec::new(); g.ticks + 1]; n];
    match mode {
        Mode::Plan => co_observations(&mut inst, s, g, &mut justifications)?,
        Mode::Realize { .. } => scheduled_meetings(&mut inst, s, g, &mut justifications)?,
    }
    sensor_observations(&mut inst, s, g, &mut justifications)?;
    if with_virtual {
        virtual_sensors(&mut inst, g, max_virtual, &mut justifications)?;
    }
    for a in 0..n {
        let mut obs = Vec::with_capacity(g.ticks + 1);
        for k in 0..=g.ticks {
            let o = inst.enc.var_preferring(Some(true));
            if k == 0 || k == g.ticks {
                inst.enc.clause(&[o])?;
            } else {
                let mut cl = vec![!o];
                cl.extend(justifications[a][k].iter().copied());
                inst.enc.clause(&cl)?;
                // an observation that happens counts (more never hurt, see `security`): the
                // solver cannot hide one to dodge a cut, which prunes its search
                for &j in &justifications[a][k] {
                    inst.enc.clause(&[!j, o])?;
                }
            }
            obs.push(o);
        }
        inst.observed.push(obs);
        let sel = inst.enc.var();
        inst.security.push(sel);
    }
    waypoints(&mut inst, s, g)?;
    Ok(inst)
}

/// One-hot cell literals for the cells each agent can be in at each tick: reachable from its
/// start by then, and able to reach its goal by `arrival` (only the goal from then on). The
/// arrival is built into the domains rather than assumed: an instance for the shortest
/// arrival is smaller than the whole horizon's (the outer robots' domains about a third), and
/// the cuts carry over (BENCHMARKS.md, "Grid schedule planner over five layouts").
fn positions(s: &Scenario, g: &Grid, arrival: usize) -> Result<Instance, ScheduleError> {
    let (n, ticks, cells) = (s.agents.len(), g.ticks, g.len());
    let mut enc = Encoder {
        solver: BasicSolver::default(),
        next: 0,
        stats: SearchStatistics::default(),
    };
    let starts: Vec<usize> = s.agents.iter().map(|a| g.cell_of(&a.start)).collect();
    let goals: Vec<usize> = s.agents.iter().map(|a| g.cell_of(&a.goal)).collect();
    for (a, ag) in s.agents.iter().enumerate() {
        for (what, c) in [("start", starts[a]), ("goal", goals[a])] {
            if !g.free[c] {
                let p = g.centre(c);
                return Err(ScheduleError::BlockedCell {
                    agent: a,
                    name: ag.name.clone(),
                    what,
                    x: p.x,
                    y: p.y,
                    cell: g.cell,
                });
            }
        }
    }
    let from_start: Vec<Vec<usize>> = starts.iter().map(|&c| g.distances(c)).collect();
    let to_goal: Vec<Vec<usize>> = goals.iter().map(|&c| g.distances(c)).collect();
    let mut x = vec![NONE; n * (ticks + 1) * cells];
    for a in 0..n {
        for k in 0..=ticks {
            let mut lits = Vec::new();
            let left = arrival.min(ticks).saturating_sub(k);
            for c in 0..cells {
                if g.free[c] && from_start[a][c] <= k && to_goal[a][c] <= left {
                    let l = enc.var();
                    x[(a * (ticks + 1) + k) * cells + c] = l.vidx32();
                    lits.push(l);
                }
            }
            if lits.is_empty() {
                return Err(ScheduleError::GoalUnreachable {
                    agent: a,
                    name: s.agents[a].name.clone(),
                });
            }
            enc.clause(&lits)?;
            enc.at_most_one(&lits)?;
        }
    }
    Ok(Instance {
        enc,
        n_agents: n,
        ticks,
        x,
        cells,
        observed: Vec::new(),
        meet: Vec::new(),
        sensed: Vec::new(),
        virtual_sensors: Vec::new(),
        virtual_count: Vec::new(),
        security: Vec::new(),
        start_cells: starts,
        goal_cells: goals,
        cuts: HashSet::new(),
        cut_clauses: 0,
    })
}

/// Each tick an agent waits or moves to an allowed neighbour.
fn moves(inst: &mut Instance, g: &Grid) -> Result<(), ScheduleError> {
    for a in 0..inst.n_agents {
        for k in 0..inst.ticks {
            for c in 0..inst.cells {
                let Some(xc) = inst.x(a, k, c) else { continue };
                let mut cl = vec![!xc];
                for &d in std::iter::once(&c).chain(g.neighbours(c)) {
                    if let Some(l) = inst.x(a, k + 1, d) {
                        cl.push(l);
                    }
                }
                inst.enc.clause(&cl)?;
            }
        }
    }
    Ok(())
}

/// No two agents in one cell at one tick (`[grid] collisions`).
fn collisions(inst: &mut Instance) -> Result<(), ScheduleError> {
    for k in 0..=inst.ticks {
        for c in 0..inst.cells {
            let lits: Vec<Lit> = (0..inst.n_agents).filter_map(|a| inst.x(a, k, c)).collect();
            for i in 0..lits.len() {
                for j in i + 1..lits.len() {
                    inst.enc.clause(&[!lits[i], !lits[j]])?;
                }
            }
        }
    }
    Ok(())
}

/// `meet(a, b, k)` ⇒ the two agents' cell centres are within the observation radius.
fn co_observations(
    inst: &mut Instance,
    s: &Scenario,
    g: &Grid,
    justifications: &mut [Vec<Vec<Lit>>],
) -> Result<(), ScheduleError> {
    let near = near_cells(s, g);
    let n = inst.n_agents;
    for k in 1..inst.ticks {
        for a in 0..n {
            for b in a + 1..n {
                if let Some(m) = meet_literal(inst, &near, a, b, k)? {
                    justifications[a][k].push(m);
                    justifications[b][k].push(m);
                }
            }
        }
    }
    Ok(())
}

/// A literal `meet(a, b, k)` ⇒ "the two agents' cells at tick `k` are within the observation
/// radius" (`near`: each cell's neighbours in range), recorded in `inst.meet`; `None` (and the
/// literal forced false) when no two cells of their domains are in range.
fn meet_literal(
    inst: &mut Instance,
    near: &[Vec<usize>],
    a: usize,
    b: usize,
    k: usize,
) -> Result<Option<Lit>, ScheduleError> {
    let m = inst.enc.var_preferring(Some(true));
    let mut any = false;
    for c in 0..inst.cells {
        let Some(xa) = inst.x(a, k, c) else { continue };
        let mut cl = vec![!m, !xa];
        for &d in &near[c] {
            if let Some(xb) = inst.x(b, k, d) {
                cl.push(xb);
                any = true;
            }
        }
        inst.enc.clause(&cl)?;
    }
    if !any {
        inst.enc.clause(&[!m])?;
        return Ok(None);
    }
    inst.meet.push((a, b, k, m));
    Ok(Some(m))
}

/// [`Mode::Realize`]: `meet(a, b, k)` for the two agents of every `[[schedule]]` entry at each
/// tick of its window (the nearest tick when the window holds none), each entry met at one of
/// them at least; no other meeting is an observation.
fn scheduled_meetings(
    inst: &mut Instance,
    s: &Scenario,
    g: &Grid,
    justifications: &mut [Vec<Vec<Lit>>],
) -> Result<(), ScheduleError> {
    let near = near_cells(s, g);
    let mut meet: std::collections::HashMap<(usize, usize, usize), Lit> = Default::default();
    for (i, entry) in s.schedule.iter().enumerate() {
        let [a, b] = entry.agents;
        let (a, b) = (a.min(b), a.max(b));
        let mut options = Vec::new();
        for k in ticks_in_window(entry.window, g, inst.ticks) {
            if let Some(&m) = meet.get(&(a, b, k)) {
                options.push(m);
                continue;
            }
            let Some(m) = meet_literal(inst, &near, a, b, k)? else {
                continue;
            };
            meet.insert((a, b, k), m);
            if 0 < k && k < inst.ticks {
                justifications[a][k].push(m);
                justifications[b][k].push(m);
            }
            options.push(m);
        }
        if options.is_empty() {
            return Err(ScheduleError::MeetingOutOfReach {
                entry: i,
                names: [s.agents[a].name.clone(), s.agents[b].name.clone()],
            });
        }
        inst.enc.clause(&options)?;
    }
    Ok(())
}

/// The ticks of a window `[t0, t1]` seconds (the nearest tick when it holds none).
fn ticks_in_window(window: [f64; 2], g: &Grid, ticks: usize) -> Vec<usize> {
    let inside: Vec<usize> = (0..=ticks)
        .filter(|&k| {
            let t = k as f64 * g.tick;
            t >= window[0] - 1e-9 && t <= window[1] + 1e-9
        })
        .collect();
    if inside.is_empty() {
        let mid = 0.5 * (window[0] + window[1]);
        vec![((mid / g.tick).round() as usize).min(ticks)]
    } else {
        inside
    }
}

/// For every cell, the free cells whose centres are within the observation radius of its own.
fn near_cells(s: &Scenario, g: &Grid) -> Vec<Vec<usize>> {
    (0..g.len())
        .map(|c| {
            (0..g.len())
                .filter(|&d| {
                    g.free[d] && (g.centre(c) - g.centre(d)).norm() <= s.observation_radius + 1e-9
                })
                .collect()
        })
        .collect()
}

/// Sensor observations: an agent in a sensor's range during its window; a sensor with an
/// `agents` list must observe each of them at least once.
fn sensor_observations(
    inst: &mut Instance,
    s: &Scenario,
    g: &Grid,
    justifications: &mut [Vec<Vec<Lit>>],
) -> Result<(), ScheduleError> {
    for (si, sensor) in s.sensors.iter().enumerate() {
        let cover: Vec<usize> = (0..g.len())
            .filter(|&c| (g.centre(c) - sensor.position).norm() <= sensor.radius + 1e-9)
            .collect();
        let agents: Vec<usize> = if sensor.agents.is_empty() {
            (0..inst.n_agents).collect()
        } else {
            sensor.agents.clone()
        };
        for &a in &agents {
            let mut options = Vec::new();
            for k in 0..=inst.ticks {
                let t = k as f64 * g.tick;
                if t < sensor.window[0] - 1e-9 || t > sensor.window[1] + 1e-9 {
                    continue;
                }
                let lits: Vec<Lit> = cover.iter().filter_map(|&c| inst.x(a, k, c)).collect();
                if lits.is_empty() {
                    continue;
                }
                let o = inst.enc.var_preferring(Some(true));
                let mut cl = vec![!o];
                cl.extend(lits);
                inst.enc.clause(&cl)?;
                justifications[a][k].push(o);
                inst.sensed.push((a, si, k, o));
                options.push(o);
            }
            if !sensor.agents.is_empty() {
                if options.is_empty() {
                    return Err(ScheduleError::SensorOutOfReach {
                        sensor: si,
                        name: s.agents[a].name.clone(),
                        tick: g.tick,
                    });
                }
                inst.enc.clause(&options)?;
            }
        }
    }
    Ok(())
}

/// `--suggest-sensors`: a virtual sensor per free cell and interior tick, counted.
fn virtual_sensors(
    inst: &mut Instance,
    g: &Grid,
    max_virtual: usize,
    justifications: &mut [Vec<Vec<Lit>>],
) -> Result<(), ScheduleError> {
    let mut all = Vec::new();
    for k in 1..inst.ticks {
        for c in 0..inst.cells {
            if !g.free[c] {
                continue;
            }
            let v = inst.enc.var();
            inst.virtual_sensors.push((c, k, v));
            all.push(v);
            for a in 0..inst.n_agents {
                if let Some(xa) = inst.x(a, k, c) {
                    let w = inst.enc.var();
                    inst.enc.clause(&[!w, xa])?;
                    inst.enc.clause(&[!w, v])?;
                    justifications[a][k].push(w);
                }
            }
        }
    }
    inst.virtual_count = inst.enc.counter(&all, max_virtual)?;
    Ok(())
}

/// Each waypoint's agent is in its cell at a tick of its window (the nearest tick when the
/// window holds none).
fn waypoints(inst: &mut Instance, s: &Scenario, g: &Grid) -> Result<(), ScheduleError> {
    for (i, w) in s.waypoints.iter().enumerate() {
        let c = g.cell_of(&w.position);
        let ticks_in = ticks_in_window(w.window, g, inst.ticks);
        let lits: Vec<Lit> = ticks_in
            .iter()
            .filter_map(|&k| inst.x(w.agent, k, c))
            .collect();
        if lits.is_empty() {
            return Err(ScheduleError::WaypointOutOfReach {
                waypoint: i,
                name: s.agents[w.agent].name.clone(),
            });
        }
        inst.enc.clause(&lits)?;
    }
    Ok(())
}

/// A family of security cuts, each implied by the exact focal test (see [`add_cuts`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
enum CutKey {
    /// Interior intervals of agents of one speed: observed in `c1`, next observed `delta` later.
    Forward { speed: u64, c1: usize, delta: usize },
    /// The mirror image: next observed in `c2`, observed `delta` earlier.
    Backward { speed: u64, c2: usize, delta: usize },
    /// Agent `agent` from its start (tick 0) to its next observation at `k2`.
    FromStart { agent: usize, k2: usize },
    /// Agent `agent` from an observation at `k1` to its goal (the last tick).
    ToGoal { agent: usize, k1: usize },
}

/// The cut families that forbid the insecure interval `(k1, c1) → (k2, c2)` of agent `a`.
fn cut_keys(
    s: &Scenario,
    ticks: usize,
    a: usize,
    (k1, c1): (usize, usize),
    (k2, c2): (usize, usize),
) -> Vec<CutKey> {
    let speed = s.agents[a].vmax.to_bits();
    let delta = k2 - k1;
    if k1 == 0 {
        // a later first observation is insecure for at least the same cells (monotonicity)
        (k2..=ticks)
            .map(|k2| CutKey::FromStart { agent: a, k2 })
            .collect()
    } else if k2 == ticks {
        (1..=k1).map(|k1| CutKey::ToGoal { agent: a, k1 }).collect()
    } else {
        // longer gaps from the same cell are insecure for at least the same cells (the test's
        // monotonicity, see `security`): cut them too, instead of one solver call each
        (delta..ticks - 1)
            .flat_map(|d| {
                [
                    CutKey::Forward {
                        speed,
                        c1,
                        delta: d,
                    },
                    CutKey::Backward {
                        speed,
                        c2,
                        delta: d,
                    },
                ]
            })
            .collect()
    }
}

/// Adds the clauses of one cut family. Each clause reads "if agent `b` is at the fixed end of
/// a window of `Δ` ticks and unobserved strictly inside it, the other end is a cell the exact
/// test calls secure", whether or not the window's ends are observations: the window lies in
/// an interval between two observations, and the window's ellipse lies inside that interval's
/// (the splitting argument of [`super::security`]: one grid move is at most `vmax τ`), so an
/// insecure window makes every interval around it insecure. Each clause is thus implied by the
/// exact test and no secure schedule is cut off. (Until issue 25 the clause also asked for
/// both ends to be observations, through an auxiliary `gap` literal: weaker, and no faster.)
/// The interior families hold for every agent of the speed and every shift in time: the test
/// there depends only on the two cells, the speed and `Δ`.
fn add_cuts(
    inst: &mut Instance,
    test: &FocalTest,
    s: &Scenario,
    key: CutKey,
) -> Result<(), ScheduleError> {
    let ticks = inst.ticks;
    let mut clauses: Vec<CutEnd> = Vec::new();
    match key {
        CutKey::Forward { speed, c1, delta }
        | CutKey::Backward {
            speed,
            c2: c1,
            delta,
        } => {
            let forward = matches!(key, CutKey::Forward { .. });
            for b in (0..inst.n_agents).filter(|&b| s.agents[b].vmax.to_bits() == speed) {
                for k1 in 1..ticks.saturating_sub(delta) {
                    let (fixed, free) = if forward {
                        (k1, k1 + delta)
                    } else {
                        (k1 + delta, k1)
                    };
                    if inst.x(b, fixed, c1).is_some() {
                        clauses.push(CutEnd {
                            agent: b,
                            fixed,
                            cell: Some(c1),
                            free,
                            fixed_first: forward,
                        });
                    }
                }
            }
        }
        CutKey::FromStart { agent, k2 } => clauses.push(CutEnd {
            agent,
            fixed: 0,
            cell: None,
            free: k2,
            fixed_first: true,
        }),
        CutKey::ToGoal { agent, k1 } => clauses.push(CutEnd {
            agent,
            fixed: ticks,
            cell: None,
            free: k1,
            fixed_first: false,
        }),
    }
    for end in clauses {
        add_cut_clause(inst, test, end)?;
    }
    Ok(())
}

/// One clause of a cut family: agent `agent` at the `fixed` tick (in `cell`, or at its start or
/// goal cell when `None`), the other end of the interval at tick `free`.
struct CutEnd {
    agent: usize,
    fixed: usize,
    cell: Option<usize>,
    free: usize,
    fixed_first: bool,
}

/// Adds the clause of one [`CutEnd`] (nothing when every reachable other end is secure).
fn add_cut_clause(inst: &mut Instance, test: &FocalTest, end: CutEnd) -> Result<(), ScheduleError> {
    let CutEnd {
        agent: b,
        fixed,
        cell,
        free,
        fixed_first,
    } = end;
    let (k1, k2) = if fixed_first {
        (fixed, free)
    } else {
        (free, fixed)
    };
    let fixed_cell = match cell {
        Some(c) => c,
        None if fixed == 0 => inst.start_cells[b],
        None => inst.goal_cells[b],
    };
    // a window: unobserved strictly inside, whatever happens at its ends (see `add_cuts`)
    let mut cl = vec![!inst.security[b]];
    cl.extend((k1 + 1..k2).map(|k| inst.observed[b][k]));
    if let Some(c) = cell {
        cl.push(!inst.x(b, fixed, c).expect("checked above"));
    }
    // the other end is within k2 - k1 moves of the fixed one (the move clauses say so)
    let moves = test.moves_from(fixed_cell);
    let (mut secure, mut insecure) = (Vec::new(), Vec::new());
    for c in 0..inst.cells {
        if moves[c] > k2 - k1 {
            continue;
        }
        let Some(l) = inst.x(b, free, c) else {
            continue;
        };
        let ends = if fixed_first {
            (fixed_cell, c)
        } else {
            (c, fixed_cell)
        };
        if test.secure(b, (k1, ends.0), (k2, ends.1)) {
            secure.push(l);
        } else {
            insecure.push(l);
        }
    }
    if insecure.is_empty() {
        // every cell the agent can reach is secure: the move clauses already say it
        return Ok(());
    }
    // "one of the secure cells", or "none of the insecure ones" (stronger propagation,
    // more clauses): the shorter, counting a clause per insecure cell as NEGATIVE_FORM_COST
    if insecure.len() * NEGATIVE_FORM_COST <= secure.len() + NEGATIVE_FORM_COST {
        for l in insecure {
            let mut neg = cl.clone();
            neg.push(!l);
            inst.enc.clause(&neg)?;
            inst.cut_clauses += 1;
        }
    } else {
        cl.extend(secure);
        inst.enc.clause(&cl)?;
        inst.cut_clauses += 1;
    }
    Ok(())
}

/// Solves under `assumptions`, adding security cuts until the model is secure by the exact test
/// for every agent with `enforced[a]`, or the instance (with every cut so far) is unsatisfiable.
/// Returns whether a secure model was found; it stays in the solver for reading.
///
/// With `repair`, each call after a round of cuts is first a **local repair** of the last
/// model ([`repair_neighbourhoods`]): the same instance under more assumptions, so a model it
/// finds is a model of the instance, checked like any other; when it is unsatisfiable, which
/// proves nothing, the next wider neighbourhood is tried, and last the call under
/// `assumptions` alone. "Unsatisfiable" is only ever answered by that last call, so the
/// answers stay exact.
fn solve_secure(
    inst: &mut Instance,
    test: &FocalTest,
    s: &Scenario,
    assumptions: &[Lit],
    enforced: &[bool],
    repair: bool,
) -> Result<bool, Halt> {
    // the neighbourhoods still to try on the last model, the narrowest last
    let mut pending: Vec<Vec<Lit>> = Vec::new();
    loop {
        let t = std::time::Instant::now();
        let keep = pending.pop();
        let sat = match &keep {
            Some(keep) => {
                inst.enc.stats.repair_calls += 1;
                let all: Vec<Lit> = assumptions.iter().chain(keep).copied().collect();
                inst.enc.solve(&all)?
            }
            None => inst.enc.solve(assumptions)?,
        };
        trace_call(inst, sat, keep.is_some(), t);
        if !sat && keep.is_some() {
            inst.enc.stats.repair_failures += 1;
            continue;
        }
        if !sat {
            return Ok(false);
        }
        let paths = inst.paths();
        let mut new_keys = Vec::new();
        let mut insecure = Vec::new();
        for a in (0..inst.n_agents).filter(|&a| enforced[a]) {
            let obs = inst.observation_ticks(a);
            for (k1, k2) in test.insecure_intervals(a, &paths[a], &obs) {
                insecure.push((a, k1, k2));
                for key in cut_keys(s, inst.ticks, a, (k1, paths[a][k1]), (k2, paths[a][k2])) {
                    if inst.cuts.insert(key) {
                        new_keys.push(key);
                    }
                }
            }
        }
        if trace_on() {
            eprintln!(
                "schedule:   {} insecure intervals, {} new cut families",
                insecure.len(),
                new_keys.len()
            );
        }
        if insecure.is_empty() {
            return Ok(true);
        }
        inst.enc.stats.cut_rounds += 1;
        if new_keys.is_empty() {
            // every cut family of these intervals is in: the model cannot have violated them
            return Err(ScheduleError::Solver(
                "a model violates a security cut already added (an encoder bug)".into(),
            )
            .into());
        }
        for key in new_keys {
            add_cuts(inst, test, s, key)?;
        }
        if repair {
            pending = repair_neighbourhoods(inst, &paths, &insecure);
            pending.reverse();
        }
    }
}

/// How far, in ticks, around each insecure interval its agent may move in the first local
/// repairs, narrowest first (BENCHMARKS.md, "Local repair": single windows of 1-5 ticks,
/// (3, 9), (2, 6), (2, 6, 12, 24) measured; the third level lets 32 × 32 / 10 skip a plain-size
/// call of over 100 s).
const REPAIR_WINDOWS: [usize; 3] = [2, 6, 18];

/// The last repair before the plain call: besides the insecure agents, every agent may move
/// within this many ticks of an insecure interval (its partners may have to come and meet it).
/// Measured against none and against 6 (BENCHMARKS.md, "Local repair"): on held-out
/// 32 × 32 / 10 cases it turned a 60 s stop into 29,000 conflicts.
const REPAIR_EVERYONE_WINDOW: usize = 18;

/// The neighbourhoods of a local repair of the model `paths` with its `insecure` intervals
/// `(agent, k1, k2)`, narrowest first, each as the cell literals it keeps: every agent stays on
/// its path except within [`REPAIR_WINDOWS`] ticks of one of its own insecure intervals (each
/// width in turn); then the agents with an insecure interval move freely and the others stay;
/// then, besides them, every agent within [`REPAIR_EVERYONE_WINDOW`] ticks of an insecure
/// interval. A neighbourhood that keeps nothing, or the same as the one before, is left out
/// (the plain call follows anyway).
///
/// Why it pays: after a round of cuts the plain call searches every agent's path again, and
/// on crossings of 8-10 robots those calls grow to seconds each; most of the last model is
/// secure and stays a good start. On the layouts bench the repair cut the summed CPU time of
/// 20 × 20 / 8 from 78 s to 3 s.
fn repair_neighbourhoods(
    inst: &Instance,
    paths: &[Vec<usize>],
    insecure: &[(usize, usize, usize)],
) -> Vec<Vec<Lit>> {
    let (n, ticks) = (inst.n_agents, inst.ticks);
    let keep_outside = |free: &[Vec<bool>]| -> Vec<Lit> {
        let mut keep = Vec::new();
        for b in 0..n {
            for (k, &c) in paths[b].iter().enumerate() {
                if !free[b][k] {
                    keep.push(inst.x(b, k, c).expect("a model's cell is in its domain"));
                }
            }
        }
        keep
    };
    // frees the ticks within `w` of the interval `(k1, k2)` in one agent's row
    let widen = |row: &mut [bool], k1: usize, k2: usize, w: usize| {
        row[k1.saturating_sub(w)..=(k2 + w).min(ticks)].fill(true);
    };
    let mut out: Vec<Vec<Lit>> = Vec::new();
    for w in REPAIR_WINDOWS {
        let mut free = vec![vec![false; ticks + 1]; n];
        for &(a, k1, k2) in insecure {
            widen(&mut free[a], k1, k2, w);
        }
        out.push(keep_outside(&free));
    }
    let mut free = vec![vec![false; ticks + 1]; n];
    for &(a, _, _) in insecure {
        free[a].fill(true);
    }
    out.push(keep_outside(&free));
    // and every agent free near the intervals, for partners that must come to meet
    for &(_, k1, k2) in insecure {
        for row in free.iter_mut() {
            widen(row, k1, k2, REPAIR_EVERYONE_WINDOW);
        }
    }
    out.push(keep_outside(&free));
    out.dedup();
    out.retain(|keep| !keep.is_empty());
    out
}

fn trace_on() -> bool {
    std::env::var_os("COPLAN_TRACE_SCHEDULE").is_some()
}

/// `COPLAN_TRACE_SCHEDULE`: one line per SAT call.
fn trace_call(inst: &Instance, sat: bool, local: bool, t: std::time::Instant) {
    if !trace_on() {
        return;
    }
    use batsat::SolverInterface;
    let b = inst.enc.solver.batsat_ref();
    eprintln!(
        "schedule: SAT call{} {} in {:.3} s, {} cut families, {} cut clauses; solver so far: {} clauses, {} conflicts, {} decisions, {} propagations",
        if local { " (local repair)" } else { "" },
        if sat { "sat" } else { "unsat" },
        t.elapsed().as_secs_f64(),
        inst.cuts.len(),
        inst.cut_clauses,
        b.num_clauses(),
        b.num_conflicts(),
        b.num_decisions(),
        b.num_propagations()
    );
}

fn arrival_assumptions(inst: &Instance, arrival: usize) -> Vec<Lit> {
    let mut out = Vec::new();
    for a in 0..inst.n_agents {
        for k in arrival..=inst.ticks {
            if let Some(l) = inst.x(a, k, inst.goal_cells[a]) {
                out.push(l);
            }
        }
    }
    out
}

/// The horizon search: the shortest arrival with a secure schedule (with the fewest extra
/// sensors when suggesting), or the proof that none exists and which agents cause it.
pub(crate) fn solve(
    s: &Scenario,
    g: Grid,
    options: &PlannerOptions,
    mode: Mode,
    t0: std::time::Instant,
) -> Result<ScheduleOutcome, ScheduleError> {
    let test = FocalTest::new(s, &g);
    // a limit past what an Instant holds (or infinite) is no limit
    let deadline = options
        .time_limit
        .and_then(|l| std::time::Duration::try_from_secs_f64(l.max(0.0)).ok())
        .and_then(|d| t0.checked_add(d));
    let mut search = Search {
        s,
        options,
        mode,
        test: &test,
        deadline,
        decisions: Default::default(),
        t0,
        infeasible: Vec::new(),
        done: SearchStatistics::default(),
        cuts: HashSet::new(),
        last: None,
    };
    match search.run() {
        Ok(outcome) => Ok(outcome),
        Err(Halt::Failed(e)) => Err(e),
        Err(Halt::TimeLimit) => Ok(ScheduleOutcome::Stopped(Stopped {
            grid: g.clone(),
            statistics: search.statistics(),
            infeasible: search.infeasible,
            seconds: t0.elapsed().as_secs_f64(),
        })),
    }
}

/// The state of one horizon search: the refuted arrivals, the cut families found so far (they
/// hold on every instance) and what the finished instances' calls did.
struct Search<'a> {
    s: &'a Scenario,
    options: &'a PlannerOptions,
    mode: Mode,
    test: &'a FocalTest<'a>,
    deadline: Option<std::time::Instant>,
    /// Decisions so far over every instance (counted only under a decision limit).
    decisions: std::sync::Arc<std::sync::atomic::AtomicU64>,
    t0: std::time::Instant,
    infeasible: Vec<usize>,
    /// The statistics of the instances already dropped.
    done: SearchStatistics,
    cuts: HashSet<CutKey>,
    /// The statistics of the instance in use.
    last: Option<SearchStatistics>,
}

impl Search<'_> {
    /// An instance with every agent at its goal from `arrival` on, and every cut found so far.
    fn instance(&mut self, arrival: usize) -> Result<Instance, Halt> {
        let (s, g) = (self.s, self.test.grid());
        let mut inst = build(s, g, self.options, self.mode, arrival)?;
        if self.deadline.is_some() || self.options.decision_limit.is_some() {
            let decisions = self
                .options
                .decision_limit
                .map(|limit| (self.decisions.clone(), limit));
            inst.enc.stop_at(self.deadline, decisions);
        }
        for &key in &self.cuts {
            inst.cuts.insert(key);
            add_cuts(&mut inst, self.test, s, key)?;
        }
        if std::env::var_os("COPLAN_EAGER_CUTS").is_some() {
            add_every_cut_family(&mut inst, self.test, s, g, self.t0)?;
        }
        if std::env::var_os("COPLAN_TRACE_SCHEDULE").is_some() {
            eprintln!(
                "schedule: built {} variables for arrival {arrival} at {:.3} s",
                inst.enc.next,
                self.t0.elapsed().as_secs_f64()
            );
        }
        Ok(inst)
    }

    /// Keeps what an instance learnt (its cuts) and did (its statistics) before it is dropped.
    fn retire(&mut self, inst: &Instance) {
        self.done = self.done.followed_by(&inst.statistics());
        self.cuts.extend(inst.cuts.iter().copied());
        self.last = None;
    }

    /// Every instance's statistics summed; the size is the instance in use (or the last).
    fn statistics(&self) -> SearchStatistics {
        self.last
            .map_or(self.done, |last| self.done.followed_by(&last))
    }

    /// Solves `inst` under `assumptions` with the security loop, keeping its statistics current.
    fn secure(&mut self, inst: &mut Instance, assumptions: &[Lit]) -> Result<bool, Halt> {
        let secure = !matches!(self.mode, Mode::Realize { secure: false });
        let everyone = vec![secure; inst.n_agents];
        let repair = self.options.local_repair;
        let out = solve_secure(inst, self.test, self.s, assumptions, &everyone, repair);
        self.last = Some(inst.statistics());
        out
    }

    /// The lower bound on the arrival first, on its own instance (smaller: every agent is on a
    /// path that arrives in time), then every later arrival in order on the whole horizon's
    /// instance, incrementally; then extra sensors when suggesting; then the culprits.
    fn run(&mut self) -> Result<ScheduleOutcome, Halt> {
        let (s, g) = (self.s, self.test.grid());
        let lower = s
            .agents
            .iter()
            .map(|ag| g.distances(g.cell_of(&ag.start))[g.cell_of(&ag.goal)])
            .max()
            .unwrap_or(0)
            // an arrival past the horizon is impossible: that build fails naming the agent
            .min(g.ticks);
        let base = |inst: &Instance, extra: usize| {
            let mut b = inst.security.clone();
            if let Some(&c) = inst.virtual_count.get(extra) {
                b.push(!c);
            }
            b
        };
        let mut inst = if lower < g.ticks {
            match self.instance(lower) {
                Ok(mut tight) => {
                    let assumptions = base(&tight, 0);
                    if self.secure(&mut tight, &assumptions)? {
                        return Ok(self.found(&tight, lower));
                    }
                    self.retire(&tight);
                }
                // a waypoint or a scheduled sensor out of every path that arrives by `lower`:
                // that arrival is refuted as surely as by an unsatisfiable call
                Err(Halt::Failed(
                    ScheduleError::WaypointOutOfReach { .. }
                    | ScheduleError::SensorOutOfReach { .. }
                    | ScheduleError::MeetingOutOfReach { .. },
                )) => {}
                Err(e) => return Err(e),
            }
            self.infeasible.push(lower);
            self.instance(g.ticks)?
        } else {
            self.instance(g.ticks)?
        };
        let mut extra_allowed = 0;
        loop {
            let first = if extra_allowed == 0 && lower < g.ticks {
                lower + 1
            } else {
                lower
            };
            for arrival in first..=g.ticks {
                let mut assumptions = base(&inst, extra_allowed);
                assumptions.extend(arrival_assumptions(&inst, arrival));
                if self.secure(&mut inst, &assumptions)? {
                    return Ok(self.found(&inst, arrival));
                }
                if extra_allowed == 0 {
                    self.infeasible.push(arrival);
                }
            }
            // no secure schedule: try extra sensors, one more each round
            if extra_allowed < self.options.max_extra_sensors && !inst.virtual_count.is_empty() {
                extra_allowed += 1;
                continue;
            }
            break;
        }
        // which agents' security is to blame is a question about a schedule to plan
        let culprits = match self.mode {
            Mode::Plan => culprits(&mut inst, self.test, s, self.options.local_repair)?,
            Mode::Realize { .. } => Vec::new(),
        };
        self.last = Some(inst.statistics());
        Ok(ScheduleOutcome::Infeasible(Infeasible {
            grid: g.clone(),
            culprits,
            infeasible: std::mem::take(&mut self.infeasible),
            statistics: self.statistics(),
            seconds: self.t0.elapsed().as_secs_f64(),
        }))
    }

    fn found(&mut self, inst: &Instance, arrival: usize) -> ScheduleOutcome {
        self.last = Some(inst.statistics());
        let infeasible = std::mem::take(&mut self.infeasible);
        let prune = self.mode == Mode::Plan;
        let mut plan = extract(self.s, inst, self.test, arrival, infeasible, prune, self.t0);
        plan.statistics = self.statistics();
        ScheduleOutcome::Found(plan)
    }
}

/// The measured alternative to the lazy loop (`COPLAN_EAGER_CUTS=1`, BENCHMARKS.md): every
/// interior cut family up front. Slower on every bench case; kept to re-measure.
fn add_every_cut_family(
    inst: &mut Instance,
    test: &FocalTest,
    s: &Scenario,
    g: &Grid,
    t0: std::time::Instant,
) -> Result<(), ScheduleError> {
    let speeds: std::collections::BTreeSet<u64> =
        s.agents.iter().map(|a| a.vmax.to_bits()).collect();
    for &speed in &speeds {
        for c in (0..g.len()).filter(|&c| g.free[c]) {
            for delta in 1..g.ticks.saturating_sub(1) {
                let forward = CutKey::Forward {
                    speed,
                    c1: c,
                    delta,
                };
                let backward = CutKey::Backward {
                    speed,
                    c2: c,
                    delta,
                };
                for key in [forward, backward] {
                    if inst.cuts.insert(key) {
                        add_cuts(inst, test, s, key)?;
                    }
                }
            }
        }
    }
    eprintln!(
        "schedule: every cut family up front, {} clauses in {:.3} s",
        inst.cut_clauses,
        t0.elapsed().as_secs_f64()
    );
    Ok(())
}

/// Which agents make the problem infeasible: drop one agent's security at a time; when the rest
/// is then feasible, that agent is a culprit, with an interval it cannot secure in that model.
fn culprits(
    inst: &mut Instance,
    test: &FocalTest,
    s: &Scenario,
    repair: bool,
) -> Result<Vec<Culprit>, Halt> {
    let mut out = Vec::new();
    for a in 0..inst.n_agents {
        let mut assumptions: Vec<Lit> = inst
            .security
            .iter()
            .enumerate()
            .map(|(b, &l)| if b == a { !l } else { l })
            .collect();
        if let Some(&c0) = inst.virtual_count.first() {
            assumptions.push(!c0);
        }
        let enforced: Vec<bool> = (0..inst.n_agents).map(|b| b != a).collect();
        if solve_secure(inst, test, s, &assumptions, &enforced, repair)? {
            let paths = inst.paths();
            let obs = inst.observation_ticks(a);
            let interval = test
                .insecure_intervals(a, &paths[a], &obs)
                .into_iter()
                .next();
            out.push(Culprit { agent: a, interval });
        }
    }
    Ok(out)
}

/// Reads the plan out of the solver's model and, with `prune`, keeps only the observations the
/// security needs (scheduled sensors stay), each removal re-checked by the independent checker.
fn extract(
    s: &Scenario,
    inst: &Instance,
    test: &FocalTest,
    arrival: usize,
    infeasible: Vec<usize>,
    prune: bool,
    t0: std::time::Instant,
) -> GridPlan {
    let paths = inst.paths();
    let extra_sensors: Vec<ExtraSensor> = inst
        .virtual_sensors
        .iter()
        .filter(|v| inst.value(v.2))
        .map(|v| ExtraSensor {
            cell: v.0,
            tick: v.1,
        })
        .collect();
    let mut co: Vec<GridCoObservation> = inst
        .meet
        .iter()
        .filter(|m| inst.value(m.3))
        .map(|m| GridCoObservation {
            agents: [m.0, m.1],
            tick: m.2,
        })
        .collect();
    let mut sen: Vec<GridSensorObservation> = inst
        .sensed
        .iter()
        .filter(|m| inst.value(m.3))
        .map(|m| GridSensorObservation {
            agent: m.0,
            sensor: m.1,
            tick: m.2,
        })
        .collect();
    let valid = |co: &[GridCoObservation], sen: &[GridSensorObservation]| {
        check::check_with(test, s, &paths, co, sen, &extra_sensors).is_empty()
    };
    let mut i = 0;
    while prune && i < co.len() {
        let removed = co.remove(i);
        if valid(&co, &sen) {
            continue;
        }
        co.insert(i, removed);
        i += 1;
    }
    let mut i = 0;
    while prune && i < sen.len() {
        let (a, si) = (sen[i].agent, sen[i].sensor);
        let required = !s.sensors[si].agents.is_empty()
            && sen
                .iter()
                .filter(|x| x.agent == a && x.sensor == si)
                .count()
                == 1;
        if !required {
            let removed = sen.remove(i);
            if valid(&co, &sen) {
                continue;
            }
            sen.insert(i, removed);
        }
        i += 1;
    }
    GridPlan {
        grid: test.grid().clone(),
        arrival,
        infeasible,
        paths,
        co_observations: co,
        sensor_observations: sen,
        extra_sensors,
        security_cuts: inst.cut_clauses,
        statistics: inst.statistics(),
        seconds: t0.elapsed().as_secs_f64(),
    }
}
