//! The SAT encoding of the grid planner (see the module docs of [`super`]).

use super::{check, grid::Grid, GridPlan, Infeasible, PlannerOptions, ScheduleOutcome};
use crate::scenario::Scenario;
use rustsat::solvers::{Solve, SolveIncremental, SolverResult};
use rustsat::types::{Clause, Lit, TernaryVal};
use rustsat_batsat::BasicSolver;

const NONE: u32 = u32::MAX;

struct Encoder {
    solver: BasicSolver,
    next: u32,
}

impl Encoder {
    fn var(&mut self) -> Lit {
        let l = Lit::positive(self.next);
        self.next += 1;
        l
    }
    fn clause(&mut self, lits: &[Lit]) -> Result<(), String> {
        self.solver
            .add_clause(Clause::from(lits))
            .map_err(|e| format!("SAT solver: {e}"))
    }
    /// At most one of `lits` (sequential counter, Sinz 2005; pairwise for small sets).
    fn at_most_one(&mut self, lits: &[Lit]) -> Result<(), String> {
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
    fn counter(&mut self, lits: &[Lit], bound: usize) -> Result<Vec<Lit>, String> {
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
}

/// The built instance and what is needed to read a model back.
struct Instance {
    enc: Encoder,
    n_agents: usize,
    ticks: usize,
    /// x[(a * (ticks + 1) + k) * cells + c]
    x: Vec<u32>,
    cells: usize,
    observed: Vec<Vec<Lit>>,
    meet: Vec<(usize, usize, usize, Lit)>,
    sensed: Vec<(usize, usize, usize, Lit)>,
    virtual_sensors: Vec<(usize, usize, Lit)>,
    virtual_count: Vec<Lit>,
    security: Vec<Lit>,
    goal_cells: Vec<usize>,
}

impl Instance {
    fn x(&self, a: usize, k: usize, c: usize) -> Option<Lit> {
        let v = self.x[(a * (self.ticks + 1) + k) * self.cells + c];
        (v != NONE).then(|| Lit::positive(v))
    }
}

fn build(
    s: &Scenario,
    g: &Grid,
    with_virtual: bool,
    max_virtual: usize,
) -> Result<Instance, String> {
    let n = s.agents.len();
    let ticks = g.ticks;
    let cells = g.len();
    let mut enc = Encoder {
        solver: BasicSolver::default(),
        next: 0,
    };
    let starts: Vec<usize> = s.agents.iter().map(|a| g.cell_of(&a.start)).collect();
    let goals: Vec<usize> = s.agents.iter().map(|a| g.cell_of(&a.goal)).collect();
    for (a, ag) in s.agents.iter().enumerate() {
        for (what, c) in [("start", starts[a]), ("goal", goals[a])] {
            if !g.free[c] {
                return Err(format!("agent {}: its {what} cell (centre {:?}) is blocked on the grid (cell {} m); set a smaller [grid] cell", ag.name, g.centre(c).xy(), g.cell));
            }
        }
    }
    let from_start: Vec<Vec<usize>> = starts.iter().map(|&c| g.distances(c)).collect();
    let to_goal: Vec<Vec<usize>> = goals.iter().map(|&c| g.distances(c)).collect();
    let mut x = vec![NONE; n * (ticks + 1) * cells];
    for a in 0..n {
        for k in 0..=ticks {
            let mut lits = Vec::new();
            for c in 0..cells {
                if g.free[c] && from_start[a][c] <= k && to_goal[a][c] <= ticks - k {
                    let l = enc.var();
                    x[(a * (ticks + 1) + k) * cells + c] = l.vidx32();
                    lits.push(l);
                }
            }
            if lits.is_empty() {
                return Err(format!(
                    "agent {} cannot reach its goal cell within the horizon on the grid",
                    s.agents[a].name
                ));
            }
            enc.clause(&lits)?;
            enc.at_most_one(&lits)?;
        }
    }
    let mut inst = Instance {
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
        goal_cells: goals.clone(),
    };
    // moves
    for a in 0..n {
        for k in 0..ticks {
            for c in 0..cells {
                let Some(xc) = inst.x(a, k, c) else { continue };
                let mut cl = vec![!xc];
                for d in std::iter::once(c).chain(g.neighbours(c)) {
                    if let Some(l) = inst.x(a, k + 1, d) {
                        cl.push(l);
                    }
                }
                inst.enc.clause(&cl)?;
            }
        }
    }
    // no two agents in one cell
    if s.grid.collisions {
        for k in 0..=ticks {
            for c in 0..cells {
                let lits: Vec<Lit> = (0..n).filter_map(|a| inst.x(a, k, c)).collect();
                for i in 0..lits.len() {
                    for j in i + 1..lits.len() {
                        inst.enc.clause(&[!lits[i], !lits[j]])?;
                    }
                }
            }
        }
    }
    let near: Vec<Vec<usize>> = (0..cells)
        .map(|c| {
            (0..cells)
                .filter(|&d| {
                    g.free[d] && (g.centre(c) - g.centre(d)).norm() <= s.observation_radius + 1e-9
                })
                .collect()
        })
        .collect();
    // observations
    let mut justifications: Vec<Vec<Vec<Lit>>> = vec![vec![Vec::new(); ticks + 1]; n];
    for k in 1..ticks {
        for a in 0..n {
            for b in a + 1..n {
                let m = inst.enc.var();
                let mut any = false;
                for c in 0..cells {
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
                if any {
                    justifications[a][k].push(m);
                    justifications[b][k].push(m);
                    inst.meet.push((a, b, k, m));
                } else {
                    inst.enc.clause(&[!m])?;
                }
            }
        }
    }
    for (si, sensor) in s.sensors.iter().enumerate() {
        let cover: Vec<usize> = (0..cells)
            .filter(|&c| (g.centre(c) - sensor.position).norm() <= sensor.radius + 1e-9)
            .collect();
        let agents: Vec<usize> = if sensor.agents.is_empty() {
            (0..n).collect()
        } else {
            sensor.agents.clone()
        };
        for &a in &agents {
            let mut options = Vec::new();
            for k in 0..=ticks {
                let t = k as f64 * g.tick;
                if t < sensor.window[0] - 1e-9 || t > sensor.window[1] + 1e-9 {
                    continue;
                }
                let lits: Vec<Lit> = cover.iter().filter_map(|&c| inst.x(a, k, c)).collect();
                if lits.is_empty() {
                    continue;
                }
                let o = inst.enc.var();
                let mut cl = vec![!o];
                cl.extend(lits);
                inst.enc.clause(&cl)?;
                justifications[a][k].push(o);
                inst.sensed.push((a, si, k, o));
                options.push(o);
            }
            if !sensor.agents.is_empty() {
                // a scheduled sensor observation must happen
                if options.is_empty() {
                    return Err(format!("sensors[{si}] cannot observe agent {} at any tick of its window on the grid (tick {} s)", s.agents[a].name, g.tick));
                }
                inst.enc.clause(&options)?;
            }
        }
    }
    if with_virtual {
        let mut all = Vec::new();
        for k in 1..ticks {
            for c in 0..cells {
                if !g.free[c] {
                    continue;
                }
                let v = inst.enc.var();
                inst.virtual_sensors.push((c, k, v));
                all.push(v);
                for a in 0..n {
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
    }
    for a in 0..n {
        let mut obs = Vec::with_capacity(ticks + 1);
        for k in 0..=ticks {
            let o = inst.enc.var();
            if k == 0 || k == ticks {
                inst.enc.clause(&[o])?;
            } else {
                let mut cl = vec![!o];
                cl.extend(justifications[a][k].iter().copied());
                inst.enc.clause(&cl)?;
            }
            obs.push(o);
        }
        inst.observed.push(obs);
    }
    // security, guarded by a selector per agent (assumed true). Order encoding of each
    // agent's distance level to each zone at each tick: le[j] ⇐ "level ≤ j".
    let levels = g.zone_levels(s);
    let q = g.level_unit(s);
    let slack = 2.0 * s.security.margin;
    for a in 0..n {
        let sel = inst.enc.var();
        inst.security.push(sel);
        let reach_per_tick = s.agents[a].vmax * g.tick;
        for lv in &levels {
            let max_level = (0..cells)
                .filter(|&c| g.free[c])
                .map(|c| lv[c])
                .max()
                .unwrap_or(0);
            // le[k][j] for j in 0..=max_level
            let mut le: Vec<Vec<Lit>> = Vec::with_capacity(ticks + 1);
            for k in 0..=ticks {
                let row: Vec<Lit> = (0..=max_level).map(|_| inst.enc.var()).collect();
                for j in 0..max_level {
                    inst.enc.clause(&[!row[j], row[j + 1]])?;
                }
                for c in 0..cells {
                    if let Some(xc) = inst.x(a, k, c) {
                        inst.enc.clause(&[!xc, row[lv[c]]])?;
                    }
                }
                le.push(row);
            }
            for k1 in 0..ticks {
                for k2 in k1 + 1..=ticks {
                    let delta = k2 - k1;
                    // pairs (j1, J(j1)) with j1 + J(j1) the largest insecure level sum
                    let budget = ((delta as f64 * reach_per_tick + slack) / q + 1e-9).floor();
                    if budget < 0.0 {
                        continue;
                    }
                    let budget = budget as usize;
                    let gl = inst.enc.var();
                    let (o1, o2) = (inst.observed[a][k1], inst.observed[a][k2]);
                    let mut cl = vec![!o1, !o2, gl];
                    cl.extend((k1 + 1..k2).map(|k| inst.observed[a][k]));
                    inst.enc.clause(&cl)?;
                    if budget >= 2 * max_level {
                        inst.enc.clause(&[!sel, !gl])?;
                        continue;
                    }
                    for j1 in 0..=max_level.min(budget) {
                        let j2 = (budget - j1).min(max_level);
                        inst.enc.clause(&[!sel, !gl, !le[k1][j1], !le[k2][j2]])?;
                    }
                }
            }
        }
    }
    // waypoints
    for w in &s.waypoints {
        let c = g.cell_of(&w.position);
        let mut ticks_in: Vec<usize> = (0..=ticks)
            .filter(|&k| {
                let t = k as f64 * g.tick;
                t >= w.window[0] - 1e-9 && t <= w.window[1] + 1e-9
            })
            .collect();
        if ticks_in.is_empty() {
            let mid = 0.5 * (w.window[0] + w.window[1]);
            ticks_in.push(((mid / g.tick).round() as usize).min(ticks));
        }
        let lits: Vec<Lit> = ticks_in
            .iter()
            .filter_map(|&k| inst.x(w.agent, k, c))
            .collect();
        if lits.is_empty() {
            return Err(format!(
                "agent {} cannot be at its waypoint cell in its window on the grid",
                s.agents[w.agent].name
            ));
        }
        inst.enc.clause(&lits)?;
    }
    Ok(inst)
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

fn value(inst: &Instance, l: Lit) -> bool {
    matches!(inst.enc.solver.lit_val(l), Ok(TernaryVal::True))
}

fn read_plan(inst: &Instance) -> Vec<Vec<usize>> {
    (0..inst.n_agents)
        .map(|a| {
            (0..=inst.ticks)
                .map(|k| {
                    (0..inst.cells)
                        .find(|&c| inst.x(a, k, c).is_some_and(|l| value(inst, l)))
                        .expect("one cell per tick")
                })
                .collect()
        })
        .collect()
}

fn run(inst: &mut Instance, assumptions: &[Lit]) -> Result<bool, String> {
    match inst
        .enc
        .solver
        .solve_assumps(assumptions)
        .map_err(|e| format!("SAT solver: {e}"))?
    {
        SolverResult::Sat => Ok(true),
        SolverResult::Unsat => Ok(false),
        SolverResult::Interrupted => Err("SAT solver interrupted".into()),
    }
}

pub fn solve(
    s: &Scenario,
    g: Grid,
    options: &PlannerOptions,
    t0: std::time::Instant,
) -> Result<ScheduleOutcome, String> {
    let mut inst = build(s, &g, options.suggest_sensors, options.max_extra_sensors)?;
    let lower = s
        .agents
        .iter()
        .map(|ag| g.distances(g.cell_of(&ag.start))[g.cell_of(&ag.goal)])
        .max()
        .unwrap_or(0);
    let mut base: Vec<Lit> = inst.security.clone();
    if let Some(&c0) = inst.virtual_count.first() {
        base.push(!c0);
    }
    let mut infeasible = Vec::new();
    let mut extra_allowed = 0;
    loop {
        for arrival in lower..=g.ticks {
            let mut assumptions = base.clone();
            assumptions.extend(arrival_assumptions(&inst, arrival));
            if run(&mut inst, &assumptions)? {
                return Ok(ScheduleOutcome::Found(extract(
                    s, &inst, g, arrival, infeasible, t0,
                )));
            }
            if extra_allowed == 0 {
                infeasible.push(arrival);
            }
        }
        // no secure schedule: try extra sensors, one more each round
        if extra_allowed < options.max_extra_sensors && !inst.virtual_count.is_empty() {
            extra_allowed += 1;
            base = inst.security.clone();
            base.push(!inst.virtual_count[extra_allowed]);
            continue;
        }
        break;
    }
    // which agents make it infeasible: drop one agent's security at a time
    let mut culprits = Vec::new();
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
        if run(&mut inst, &assumptions)? {
            let paths = read_plan(&inst);
            let obs = observation_ticks(&inst, a);
            let interval = check::insecure_intervals(s, &g, &paths[a], &obs, a)
                .into_iter()
                .next();
            culprits.push((a, interval));
        }
    }
    Ok(ScheduleOutcome::Infeasible(Infeasible {
        grid: g,
        culprits,
        infeasible,
        seconds: t0.elapsed().as_secs_f64(),
    }))
}

fn observation_ticks(inst: &Instance, a: usize) -> Vec<usize> {
    (0..=inst.ticks)
        .filter(|&k| value(inst, inst.observed[a][k]))
        .collect()
}

fn extract(
    s: &Scenario,
    inst: &Instance,
    g: Grid,
    arrival: usize,
    infeasible: Vec<usize>,
    t0: std::time::Instant,
) -> GridPlan {
    let paths = read_plan(inst);
    let extra_sensors: Vec<(usize, usize)> = inst
        .virtual_sensors
        .iter()
        .filter(|v| value(inst, v.2))
        .map(|v| (v.0, v.1))
        .collect();
    let mut co: Vec<(usize, usize, usize)> = inst
        .meet
        .iter()
        .filter(|m| value(inst, m.3))
        .map(|m| (m.0, m.1, m.2))
        .collect();
    let mut sen: Vec<(usize, usize, usize)> = inst
        .sensed
        .iter()
        .filter(|m| value(inst, m.3))
        .map(|m| (m.0, m.1, m.2))
        .collect();
    // keep only the observations the security needs (scheduled sensors stay)
    let mut i = 0;
    while i < co.len() {
        let removed = co.remove(i);
        if check::check(s, &g, &paths, &co, &sen, &extra_sensors).is_empty() {
            continue;
        }
        co.insert(i, removed);
        i += 1;
    }
    let mut i = 0;
    while i < sen.len() {
        let (a, si, _) = sen[i];
        let required = !s.sensors[si].agents.is_empty()
            && sen.iter().filter(|x| x.0 == a && x.1 == si).count() == 1;
        if !required {
            let removed = sen.remove(i);
            if check::check(s, &g, &paths, &co, &sen, &extra_sensors).is_empty() {
                continue;
            }
            sen.insert(i, removed);
        }
        i += 1;
    }
    GridPlan {
        grid: g,
        arrival,
        infeasible,
        paths,
        co_observations: co,
        sensor_observations: sen,
        extra_sensors,
        seconds: t0.elapsed().as_secs_f64(),
    }
}
