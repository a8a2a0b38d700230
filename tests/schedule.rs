#![allow(clippy::needless_range_loop)]
//! The grid schedule planner: cases with known answers, the independent checker on every
//! returned plan, and the horizon search cross-checked with exhaustive search on small grids.

use coplan::scenario::Scenario;
use coplan::schedule::{check, grid::Grid, plan_schedule, PlannerOptions, ScheduleOutcome};
use rand::{Rng, SeedableRng};

mod common;

fn scenario(text: &str) -> Scenario {
    Scenario::from_str(text, "case.toml", false).unwrap()
}

/// The independent checker accepts the plan as returned (with its extra sensors).
fn assert_valid(s: &Scenario, p: &coplan::schedule::GridPlan) {
    let bad = check::check(
        s,
        &p.grid,
        &p.paths,
        &p.co_observations,
        &p.sensor_observations,
        &p.extra_sensors,
    );
    assert!(bad.is_empty(), "{bad:?}");
}

fn found(s: &Scenario, options: &PlannerOptions) -> coplan::schedule::GridPlan {
    match plan_schedule(s, options).unwrap() {
        ScheduleOutcome::Found(p) => p,
        ScheduleOutcome::Infeasible(i) => panic!("infeasible: {:?}", i.culprits),
        ScheduleOutcome::Stopped(_) => panic!("stopped without a time limit"),
    }
}

const LONE: &str = "name = \"lone\"\n[time]\nhorizon = 20.0\nsteps = 40\n[motion]\nvmax = 0.5\n[world]\nboundary = [[0,0],[6,0],[6,6],[0,6]]\n[[world.forbidden]]\nname = \"z\"\npoint = [3.0, 2.5]\n[[agents]]\nname = \"r\"\nstart = [0.5, 0.5]\ngoal = [5.5, 0.5]\n";

#[test]
fn the_paper_scenario_without_schedule_has_a_secure_one_that_the_checker_accepts() {
    let path =
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("scenarios/paper_unscheduled.toml");
    let s = Scenario::from_file(&path).unwrap();
    let p = found(&s, &PlannerOptions::default());
    assert_eq!(
        (p.grid.nx, p.grid.ny, p.grid.cell, p.grid.tick),
        (8, 8, 1.0, 2.0)
    );
    assert_valid(&s, &p);
    assert!(
        p.sensor_observations.iter().any(|o| o.sensor == 0),
        "the scheduled sensor observes r3"
    );
    // the trajectories it gives the optimizer have steps + 1 points and the exact start and goal
    let t = p.trajectories(&s);
    assert_eq!(t.len(), s.agents.len() * (s.steps + 1));
    assert_eq!(t[0], s.agents[0].start);
}

#[test]
fn a_lone_agent_cannot_be_secured_at_any_horizon_and_is_named() {
    let s = scenario(LONE);
    match plan_schedule(&s, &PlannerOptions::default()).unwrap() {
        ScheduleOutcome::Found(_) => panic!("nobody observes the agent between start and goal"),
        ScheduleOutcome::Stopped(_) => panic!("stopped without a time limit"),
        ScheduleOutcome::Infeasible(i) => {
            assert_eq!(i.culprits.len(), 1);
            assert_eq!(i.culprits[0].agent, 0);
            assert_eq!(
                i.culprits[0].interval,
                Some((0, 10)),
                "start to goal is the insecure interval"
            );
            assert_eq!(
                i.infeasible,
                (5..=10).collect::<Vec<_>>(),
                "every arrival tick from the lower bound"
            );
        }
    }
}

#[test]
fn one_extra_sensor_makes_the_lone_agent_secure_and_the_suggestion_finds_it() {
    let s = scenario(LONE);
    let p = found(
        &s,
        &PlannerOptions {
            suggest_sensors: true,
            max_extra_sensors: 3,
            ..Default::default()
        },
    );
    assert_eq!(p.extra_sensors.len(), 1, "{:?}", p.extra_sensors);
    assert_valid(&s, &p);
    assert!(
        !check::check(
            &s,
            &p.grid,
            &p.paths,
            &p.co_observations,
            &p.sensor_observations,
            &[]
        )
        .is_empty(),
        "without it the plan is insecure"
    );
}

/// The security predicate of the grid model, written here from its definition (not from
/// `coplan::schedule::security`): observed in cells `c1` at `k1` and next in `c2` at `k2`, secure
/// iff `min_Z φ(centre(c1), centre(c2); Z) > vmax (k2 - k1) tick + 2 margin` (the bundled cases
/// put starts and goals at cell centres, so the end offsets are 0).
fn secure_by_definition(
    s: &Scenario,
    g: &Grid,
    a: usize,
    (k1, c1): (usize, usize),
    (k2, c2): (usize, usize),
) -> bool {
    let (x1, x2) = (g.centre(c1), g.centre(c2));
    let phi = s
        .forbidden
        .iter()
        .map(|z| coplan::geometry::focal::min_focal_sum(&z.zone, &x1, &x2).phi)
        .fold(f64::INFINITY, f64::min);
    let budget = s.agents[a].vmax * (k2 - k1) as f64 * g.tick + 2.0 * s.security.margin;
    phi > budget + 1e-9 * (1.0 + budget)
}

/// Exhaustive search over joint moves (depth first, failed states remembered): every agent waits
/// or moves each tick, every observation that can happen is used (more observations never make
/// an interval insecure), and every interval is tested by [`secure_by_definition`]. Returns the
/// smallest arrival tick (all at their goals from then on), or None.
fn exhaustive(s: &Scenario, g: &Grid) -> Option<usize> {
    exhaustive_under(s, g, None, true)
}

/// A `[[schedule]]` entry in ticks: the two agents and the window's first and last tick.
type Entry = (usize, usize, usize, usize);

/// [`exhaustive`] under either observation rule: with `entries`, only an entry's two agents
/// in range at a tick of its window observe each other, and every entry must be met by the
/// end (what `realize_schedule` plans); `secure` false drops the security test.
fn exhaustive_under(
    s: &Scenario,
    g: &Grid,
    entries: Option<&[Entry]>,
    secure: bool,
) -> Option<usize> {
    let n = s.agents.len();
    let starts: Vec<usize> = s.agents.iter().map(|a| g.cell_of(&a.start)).collect();
    let goals: Vec<usize> = s.agents.iter().map(|a| g.cell_of(&a.goal)).collect();
    let to_goal: Vec<Vec<usize>> = goals.iter().map(|&c| g.distances(c)).collect();
    let lower = (0..n).map(|a| to_goal[a][starts[a]]).max()?;
    if lower == usize::MAX {
        return None;
    }
    type State = (usize, Vec<usize>, Vec<(usize, usize)>, u64);
    struct Search<'a> {
        s: &'a Scenario,
        g: &'a Grid,
        entries: Option<&'a [Entry]>,
        secure: bool,
        arrival: usize,
        goals: Vec<usize>,
        to_goal: Vec<Vec<usize>>,
        /// (tick, cells, last observation (tick, cell) per agent) known to have no completion
        failed: std::collections::HashSet<State>,
    }
    impl Search<'_> {
        /// Entry `e` is met at tick `k` with the agents in `cells`.
        fn meets(&self, e: &Entry, k: usize, cells: &[usize]) -> bool {
            let (a, b, k0, k1) = *e;
            k0 <= k
                && k <= k1
                && (self.g.centre(cells[a]) - self.g.centre(cells[b])).norm()
                    <= self.s.observation_radius + 1e-9
        }
        /// Whether agent `a` is observed by `b` at tick `k`, under the search's rule.
        fn observes(&self, a: usize, b: usize, k: usize, cells: &[usize]) -> bool {
            match self.entries {
                None => {
                    (self.g.centre(cells[a]) - self.g.centre(cells[b])).norm()
                        <= self.s.observation_radius + 1e-9
                }
                Some(entries) => entries.iter().any(|e| {
                    ((e.0, e.1) == (a, b) || (e.0, e.1) == (b, a)) && self.meets(e, k, cells)
                }),
            }
        }
        fn met_now(&self, k: usize, cells: &[usize]) -> u64 {
            let entries = self.entries.unwrap_or(&[]);
            (0..entries.len())
                .filter(|&i| self.meets(&entries[i], k, cells))
                .fold(0, |m, i| m | 1 << i)
        }
        fn feasible(
            &mut self,
            k: usize,
            cells: Vec<usize>,
            last: Vec<(usize, usize)>,
            met: u64,
        ) -> bool {
            let (g, s, n) = (self.g, self.s, cells.len());
            if k == g.ticks {
                let all = (1u64 << self.entries.map_or(0, <[Entry]>::len)) - 1;
                return met == all;
            }
            let key = (k, cells.clone(), last.clone(), met);
            if self.failed.contains(&key) {
                return false;
            }
            let options: Vec<Vec<usize>> = (0..n)
                .map(|a| {
                    std::iter::once(cells[a])
                        .chain(g.neighbours(cells[a]).iter().copied())
                        .filter(|&d| {
                            let left = self.arrival.saturating_sub(k + 1);
                            self.to_goal[a][d] <= left
                                && (k + 1 < self.arrival || d == self.goals[a])
                        })
                        .collect()
                })
                .collect();
            let mut idx = vec![0usize; n];
            if options.iter().all(|o| !o.is_empty()) {
                'joint: loop {
                    let next: Vec<usize> = (0..n).map(|a| options[a][idx[a]]).collect();
                    let distinct = (0..n).all(|a| (a + 1..n).all(|b| next[a] != next[b]));
                    if !s.grid.collisions || distinct {
                        let k2 = k + 1;
                        let observed: Vec<bool> = (0..n)
                            .map(|a| {
                                k2 == g.ticks
                                    || (0..n).any(|b| b != a && self.observes(a, b, k2, &next))
                            })
                            .collect();
                        let ok = (0..n).all(|a| {
                            !self.secure
                                || !observed[a]
                                || secure_by_definition(s, g, a, last[a], (k2, next[a]))
                        });
                        if ok {
                            let new_last: Vec<(usize, usize)> = (0..n)
                                .map(|a| if observed[a] { (k2, next[a]) } else { last[a] })
                                .collect();
                            let met = met | self.met_now(k2, &next);
                            if self.feasible(k2, next, new_last, met) {
                                return true;
                            }
                        }
                    }
                    for a in 0..n {
                        idx[a] += 1;
                        if idx[a] < options[a].len() {
                            continue 'joint;
                        }
                        idx[a] = 0;
                    }
                    break;
                }
            }
            self.failed.insert(key);
            false
        }
    }
    (lower..=g.ticks).find(|&arrival| {
        let mut search = Search {
            s,
            g,
            entries,
            secure,
            arrival,
            goals: goals.clone(),
            to_goal: to_goal.clone(),
            failed: Default::default(),
        };
        let met = search.met_now(0, &starts);
        search.feasible(
            0,
            starts.clone(),
            starts.iter().map(|&c| (0, c)).collect(),
            met,
        )
    })
}

/// A random tiny grid world: `w x h` cells of 1 m, 2-3 robots between random cells, 1-2 point or
/// small box zones, 0-2 obstacle cells, observation radius 1 m (4-neighbours) or 1.5 m (and
/// diagonals), a horizon a few ticks above the shortest path. None when the draw does not load
/// (a zone over a start, say).
fn tiny_case(rng: &mut rand_chacha::ChaCha8Rng, case: usize) -> Option<Scenario> {
    let text = tiny_text(rng, case)?;
    Scenario::from_str(&text, "tiny.toml", false).ok()
}

/// The scenario text of [`tiny_case`] (its ticks are 2 s: cell 1 m, vmax 0.5 m/s).
fn tiny_text(rng: &mut rand_chacha::ChaCha8Rng, case: usize) -> Option<String> {
    let (w, h) = (rng.random_range(4..=6usize), rng.random_range(4..=6usize));
    let robots = rng.random_range(2..=3usize);
    let cell = |rng: &mut rand_chacha::ChaCha8Rng| (rng.random_range(0..w), rng.random_range(0..h));
    let mut used = std::collections::HashSet::new();
    let mut agents = String::new();
    let mut span = 0;
    for r in 0..robots {
        let (a, b) = (cell(rng), cell(rng));
        if !used.insert(a) || !used.insert(b) {
            return None;
        }
        span = span.max(a.0.abs_diff(b.0) + a.1.abs_diff(b.1));
        agents += &format!(
            "[[agents]]\nname = \"r{r}\"\nstart = [{}.5, {}.5]\ngoal = [{}.5, {}.5]\n",
            a.0, a.1, b.0, b.1
        );
    }
    let mut world = String::new();
    for o in 0..rng.random_range(0..=2) {
        let c = cell(rng);
        if used.contains(&c) {
            continue;
        }
        used.insert(c);
        world += &format!(
            "[[world.obstacles]]\nname = \"o{o}\"\nbox = {{ min = [{}, {}], max = [{}, {}] }}\n",
            c.0,
            c.1,
            c.0 + 1,
            c.1 + 1
        );
    }
    for z in 0..rng.random_range(1..=3) {
        let (x, y) = (
            rng.random_range(0.1..w as f64 - 0.1),
            rng.random_range(0.1..h as f64 - 0.1),
        );
        if rng.random_bool(0.5) {
            world += &format!("[[world.forbidden]]\nname = \"z{z}\"\npoint = [{x}, {y}]\n");
        } else {
            world += &format!("[[world.forbidden]]\nname = \"z{z}\"\nbox = {{ min = [{x}, {y}], max = [{}, {}] }}\n", x + rng.random_range(0.1..0.8), y + rng.random_range(0.1..0.8));
        }
    }
    let ticks = (span + rng.random_range(0..=3)).clamp(2, 9);
    let radius = if rng.random_bool(0.5) { 1.0 } else { 1.5 };
    let collisions = rng.random_bool(0.5);
    let text = format!(
        "name = \"tiny{case}\"\n[time]\nhorizon = {}\nsteps = {}\n[motion]\nvmax = 0.5\n[sensing]\nobservation_radius = {radius}\n[security]\nmargin = 0.01\n[world]\nboundary = [[0,0],[{w},0],[{w},{h}],[0,{h}]]\n{world}{agents}[grid]\ncell = 1.0\ncollisions = {collisions}\n",
        2.0 * ticks as f64,
        4 * ticks
    );
    Some(text)
}

/// The grid plan's trajectories, with its schedule put into the scenario, through the continuous
/// verifier: secure in the free-space model.
fn continuous_verdict_is_secure(s: &Scenario, p: &coplan::schedule::GridPlan) -> bool {
    let mut with_schedule = s.clone();
    coplan::schedule::apply(&mut with_schedule, p);
    let text = serde_json::to_string(&coplan::schedule::schedule_json(s, p)).unwrap();
    let loaded = coplan::plan::PlanFile::parse(&text, "schedule.json", &with_schedule).unwrap();
    coplan::verify::audit(&with_schedule, &loaded, 1e-9).secure()
}

#[test]
fn the_planner_agrees_with_exhaustive_search_on_120_random_tiny_grids() {
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(2026);
    let (mut found, mut none, mut case) = (0, 0, 0);
    let (mut repairs, mut failed_repairs) = (0, 0);
    while found + none < 120 {
        case += 1;
        let Some(s) = tiny_case(&mut rng, case) else {
            continue;
        };
        let Ok(g) = Grid::new(&s) else { continue };
        let expected = exhaustive(&s, &g);
        let outcome = plan_schedule(&s, &PlannerOptions::default());
        if let Ok(ScheduleOutcome::Found(coplan::schedule::GridPlan { statistics, .. }))
        | Ok(ScheduleOutcome::Infeasible(coplan::schedule::Infeasible {
            statistics, ..
        })) = &outcome
        {
            repairs += statistics.repair_calls;
            failed_repairs += statistics.repair_failures;
        }
        match outcome {
            Ok(ScheduleOutcome::Found(p)) => {
                assert_eq!(
                    Some(p.arrival),
                    expected,
                    "case {case}: the shortest secure arrival"
                );
                assert_valid(&s, &p);
                assert!(
                    continuous_verdict_is_secure(&s, &p),
                    "case {case}: the continuous verifier finds an attack"
                );
                found += 1;
            }
            Ok(ScheduleOutcome::Infeasible(_)) => {
                assert_eq!(
                    expected, None,
                    "case {case}: a false \"no secure schedule\""
                );
                none += 1;
            }
            Ok(ScheduleOutcome::Stopped(_)) => panic!("case {case}: stopped without a time limit"),
            // an agent that cannot reach its goal in the horizon: no schedule either way
            Err(_) => assert_eq!(expected, None, "case {case}"),
        }
    }
    println!(
        "{found} found, {none} proven none, out of {case} draws; {repairs} local repairs, {failed_repairs} unsatisfiable"
    );
    assert!(
        found >= 20 && none >= 10,
        "both answers occur: {found} found, {none} none"
    );
    // the local repair's fallback (an unsatisfiable repair, repeated without its assumptions)
    // is on the path of these answers, not only its successes
    assert!(
        failed_repairs > 0 && repairs > failed_repairs,
        "{repairs} repairs, {failed_repairs} failed"
    );
}

/// Robot `edge` walks one cell per tick along a zone's edge (0.2 m from it), watched every tick
/// by `guard` in the next row. Each interval is one tick: the exact focal minimum is
/// `√(1 + 0.4²) = 1.077` > the budget `0.5 · 2 + 2 · 0.01 = 1.02`, so it is secure. The sum of the
/// two distances to the zone (the earlier metric) is `0.4`: it called every such interval
/// insecure, and the schedule impossible.
#[test]
fn only_the_exact_test_lets_a_watched_robot_walk_along_a_zone_edge() {
    let s = scenario("name = \"edge\"\n[time]\nhorizon = 10.0\nsteps = 20\n[motion]\nvmax = 0.5\n[sensing]\nobservation_radius = 1.0\n[security]\nmargin = 0.01\n[world]\nboundary = [[0,0],[6,0],[6,2],[0,2]]\n[[world.forbidden]]\nname = \"strip\"\nbox = { min = [0.0, 1.7], max = [6.0, 2.0] }\n[[agents]]\nname = \"edge\"\nstart = [0.5, 1.5]\ngoal = [5.5, 1.5]\n[[agents]]\nname = \"guard\"\nstart = [0.5, 0.5]\ngoal = [5.5, 0.5]\n[grid]\ncell = 1.0\ncollisions = true\n");
    let g = Grid::new(&s).unwrap();
    let test = coplan::schedule::security::FocalTest::new(&s, &g);
    let (c1, c2) = (
        g.cell_of(&s.agents[0].start),
        g.cell_of(&s.agents[0].start) + 1,
    );
    assert!((test.focal_minimum(c1, c2) - (1.0f64 + 0.16).sqrt()).abs() < 1e-9);
    assert!(
        test.secure(0, (1, c1), (2, c2)),
        "one tick along the edge is secure"
    );
    assert!(
        !test.secure(0, (1, c1), (2, c1)),
        "waiting there is not: 0.4 < 1.02"
    );
    let p = found(&s, &PlannerOptions::default());
    assert_eq!(p.arrival, 5);
    assert_eq!(Some(5), exhaustive(&s, &g));
    assert_valid(&s, &p);
    assert!(continuous_verdict_is_secure(&s, &p));
    // the earlier metric, d(c1, Z) + d(c2, Z), is 0.4 on every interval of `edge` at any length
    // of it: below every budget, so it rejected all of them
    let obs = check::observation_ticks(&g, &p.paths, 0, &p.co_observations, &[], &[]);
    assert!(obs.len() >= 3, "edge is watched on the way: {obs:?}");
    for w in obs.windows(2) {
        let d = |k: usize| s.forbidden[0].zone.distance(&g.centre(p.paths[0][k]));
        assert!(d(w[0]) + d(w[1]) <= test.budget(0, w[0], w[1]));
    }
}

/// The exact test against brute force: on random cell pairs and zones, the focal minimum is the
/// minimum of the focal sum over a dense sampling of the zone (up to the sampling's resolution),
/// and the verdict agrees wherever the sampled minimum is clear of the budget.
#[test]
fn the_exact_test_matches_a_brute_force_minimum_over_the_zone() {
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
    let mut decided = 0;
    for case in 0..200 {
        let (x, y): (f64, f64) = (rng.random_range(0.5..5.0), rng.random_range(0.5..5.0));
        let (wx, wy): (f64, f64) = (rng.random_range(0.0..1.5), rng.random_range(0.0..1.5));
        let text = format!("name = \"b{case}\"\n[time]\nhorizon = 40.0\nsteps = 80\n[motion]\nvmax = 0.5\n[security]\nmargin = 0.01\n[world]\nboundary = [[0,0],[7,0],[7,7],[0,7]]\n[[world.forbidden]]\nname = \"z\"\nbox = {{ min = [{x}, {y}], max = [{}, {}] }}\n[[agents]]\nname = \"r\"\nstart = [0.5, 0.5]\ngoal = [6.5, 6.5]\n[grid]\ncell = 1.0\n", x + wx, y + wy);
        let Ok(s) = Scenario::from_str(&text, "b.toml", false) else {
            continue;
        };
        let g = Grid::new(&s).unwrap();
        let test = coplan::schedule::security::FocalTest::new(&s, &g);
        let (c1, c2) = (rng.random_range(0..g.len()), rng.random_range(0..g.len()));
        let (p1, p2) = (g.centre(c1), g.centre(c2));
        let m = 200;
        let mut brute = f64::INFINITY;
        for i in 0..=m {
            for j in 0..=m {
                let p = coplan::geometry::Vec3::new(
                    x + wx * i as f64 / m as f64,
                    y + wy * j as f64 / m as f64,
                    0.0,
                );
                brute = brute.min((p - p1).norm() + (p - p2).norm());
            }
        }
        let phi = test.focal_minimum(c1, c2);
        // a sample is within h/√2 of every zone point, and φ is 2-Lipschitz in the point
        let h = wx.max(wy) / m as f64;
        assert!(
            phi <= brute + 1e-9 && brute <= phi + 2.0 * h + 1e-9,
            "case {case}: φ {phi} vs brute force {brute}"
        );
        for delta in 1..8 {
            let budget = test.budget(0, 1, 1 + delta);
            if (brute - budget).abs() > 2.0 * h + 1e-6 {
                assert_eq!(
                    test.secure(0, (1, c1), (1 + delta, c2)),
                    brute > budget,
                    "case {case}, Δ {delta}"
                );
                decided += 1;
            }
        }
    }
    assert!(decided > 500, "{decided}");
}

#[test]
fn the_paper_scenario_without_schedule_plans_end_to_end_and_verifies() {
    let path =
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("scenarios/paper_unscheduled.toml");
    let out = common::scratch_path("unscheduled", "plan.json");
    let o = std::process::Command::new(env!("CARGO_BIN_EXE_coplan"))
        .args([
            "plan",
            path.to_str().unwrap(),
            "-o",
            out.to_str().unwrap(),
            "--quiet",
        ])
        .output()
        .unwrap();
    assert_eq!(
        o.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    let v = std::process::Command::new(env!("CARGO_BIN_EXE_coplan"))
        .args(["verify", path.to_str().unwrap(), out.to_str().unwrap()])
        .output()
        .unwrap();
    assert_eq!(v.status.code(), Some(0));
}

/// The hand-over from the grid to the optimizer (issue 24): every schedule the grid planner
/// finds on random tiny grids (cells equal to the observation radius in half of them, the case
/// that leaves the optimizer no room: neighbours exactly a radius apart) ends in a secure plan
/// that meets every constraint, the grid's trajectories as the optimizer's start, as
/// `coplan plan` runs it. Before the fix 2 of 60 failed, short by 2e-4 m: the optimizer's step
/// limit was 1e-4 below `vmax dt`, so agents following the grid at full speed fell behind;
/// with that fixed, 5 of 200 were secure only beyond the optimizer's tightened radius, which
/// the retry with a smaller security margin now meets.
#[test]
fn every_schedule_the_grid_finds_ends_in_a_secure_plan() {
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(24);
    let (mut planned, mut case, mut failures, mut reduced) = (0, 0, Vec::new(), 0);
    while planned < 200 {
        case += 1;
        let Some(mut s) = tiny_case(&mut rng, case) else {
            continue;
        };
        let settings = coplan::solve::Settings::for_scenario(&s);
        let planned_case = coplan::pipeline::plan(&mut s, &settings, None, 1e-4, |_| {}).unwrap();
        if !matches!(
            planned_case.schedule,
            coplan::pipeline::ScheduleStep::Planned(_)
        ) {
            continue;
        }
        planned += 1;
        let (file, report) = (planned_case.file, planned_case.report);
        let block = file.solver.unwrap();
        if block.security_margin < Some(s.security.margin) {
            reduced += 1;
        }
        if !(report.constraints_ok() && report.secure() && block.status == "converged") {
            failures.push(format!(
                "case {case}: {} ({}), {:?}",
                block.verdict, block.status, block.diagnosis
            ));
        }
    }
    assert!(
        failures.is_empty(),
        "{} of {planned} found schedules fail in the optimizer:\n{}",
        failures.len(),
        failures.join("\n")
    );
    eprintln!("{planned} schedules planned, {reduced} with a reduced security margin");
}

#[test]
fn a_search_past_its_time_limit_stops_without_an_answer_and_says_what_it_did() {
    let path =
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("scenarios/paper_unscheduled.toml");
    let s = Scenario::from_file(&path).unwrap();
    // a deadline already passed: the solver stops at its first decision
    let options = PlannerOptions {
        time_limit: Some(1e-9),
        ..Default::default()
    };
    match plan_schedule(&s, &options).unwrap() {
        ScheduleOutcome::Stopped(st) => {
            assert!(st.infeasible.is_empty(), "nothing is proven by a stop");
            assert_eq!(st.statistics.sat_calls, 1);
            assert!(st.statistics.variables > 0 && st.statistics.clauses > 0);
        }
        ScheduleOutcome::Found(_) => panic!("found within a nanosecond"),
        ScheduleOutcome::Infeasible(_) => panic!("a stop is not a proof"),
    }
    // with time enough the same search finds the schedule, and its statistics add up
    let options = PlannerOptions {
        time_limit: Some(600.0),
        ..Default::default()
    };
    let p = found(&s, &options);
    // a limit past what the clock can hold is no limit (not a stop at once)
    let far = PlannerOptions {
        time_limit: Some(1e300),
        ..Default::default()
    };
    assert_eq!(found(&s, &far).arrival, p.arrival);
    let st = p.statistics;
    // a call per arrival tried and per cut round, and one more per local repair that failed
    // (repeated without its assumptions)
    assert_eq!(
        st.sat_calls,
        st.cut_rounds + st.repair_failures + p.infeasible.len() + 1
    );
    // every repair that found a model found a cut round's model or the answer
    assert!(st.repair_failures <= st.repair_calls);
    assert!(st.repair_calls - st.repair_failures <= st.cut_rounds + 1);
    assert_eq!(st.cut_clauses, p.security_cuts);
    assert!(st.hardest_call <= st.sat_seconds && st.sat_seconds <= p.seconds);
}

#[test]
fn an_agent_whose_detour_outlasts_the_horizon_is_named_not_planned() {
    // r0 must go around the obstacle: 5 moves, but the horizon has 3 ticks. The search starts
    // at the longest shortest path (5); an instance built for an arrival past the horizon
    // would let r0 never reach its goal.
    let s = scenario("name = \"detour\"\n[time]\nhorizon = 6\nsteps = 12\n[motion]\nvmax = 0.5\n[sensing]\nobservation_radius = 1.5\n[world]\nboundary = [[0,0],[4,0],[4,4],[0,4]]\n[[world.obstacles]]\nname = \"o0\"\nbox = { min = [3, 0], max = [4, 1] }\n[[world.obstacles]]\nname = \"o1\"\nbox = { min = [1, 1], max = [2, 2] }\n[[world.forbidden]]\nname = \"z0\"\npoint = [0.4, 0.43]\n[[agents]]\nname = \"r0\"\nstart = [3.5, 1.5]\ngoal = [0.5, 1.5]\n[[agents]]\nname = \"r1\"\nstart = [2.5, 2.5]\ngoal = [3.5, 3.5]\n[grid]\ncell = 1.0\n");
    match plan_schedule(&s, &PlannerOptions::default()) {
        Err(coplan::schedule::ScheduleError::GoalUnreachable { name, .. }) => {
            assert_eq!(name, "r0")
        }
        Err(e) => panic!("another error: {e}"),
        Ok(ScheduleOutcome::Found(p)) => panic!("found, arrival {} of {}", p.arrival, p.grid.ticks),
        Ok(_) => panic!("no answer"),
    }
}

#[test]
fn a_waypoint_off_every_shortest_path_delays_the_arrival_instead_of_failing() {
    // no zone: every interval is secure, and the arrival is the waypoint's: tick 4 at (0, 1),
    // then six moves to (5, 0). The shortest arrival's instance (tick 5) cannot hold the
    // waypoint at all; that refutes tick 5 rather than ending the search with an error.
    let s = scenario("name = \"detour\"\n[time]\nhorizon = 24\nsteps = 48\n[motion]\nvmax = 0.5\n[world]\nboundary = [[0,0],[6,0],[6,2],[0,2]]\n[[agents]]\nname = \"r0\"\nstart = [0.5, 0.5]\ngoal = [5.5, 0.5]\n[[waypoints]]\nagent = \"r0\"\nposition = [0.5, 1.5]\nwindow = [8.0, 8.0]\n[grid]\ncell = 1.0\n");
    let p = found(&s, &PlannerOptions::default());
    assert_eq!(p.arrival, 10);
    assert_eq!(p.infeasible, (5..10).collect::<Vec<_>>());
    assert_eq!(p.paths[0][4], p.grid.cell_of(&s.waypoints[0].position));
    assert_valid(&s, &p);
}

/// `realize_schedule` (paths for a given `[[schedule]]`) against [`exhaustive_under`] on random
/// tiny grids with 1-3 random entries: the same shortest arrival, or "none" on both sides; every
/// found plan meets each entry in its window and, when secure, passes the security predicate
/// over the schedule's observations, both recomputed here from the paths.
#[test]
fn realize_schedule_agrees_with_exhaustive_search_on_random_tiny_grids() {
    use coplan::schedule::realize_schedule;
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(2027);
    let (mut found, mut none, mut case) = (0, 0, 0);
    while found + none < 150 {
        case += 1;
        let Some(mut text) = tiny_text(&mut rng, case) else {
            continue;
        };
        let Ok(base) = Scenario::from_str(&text, "tiny.toml", false) else {
            continue;
        };
        let (n, ticks) = (base.agents.len(), base.steps / 4);
        if ticks < 2 {
            continue;
        }
        let mut entries: Vec<Entry> = Vec::new();
        for _ in 0..rng.random_range(1..=3) {
            let a = rng.random_range(0..n);
            let b = (a + rng.random_range(1..n)) % n;
            let k0 = rng.random_range(1..ticks);
            let k1 = (k0 + rng.random_range(0..=2)).min(ticks - 1);
            text += &format!(
                "[[schedule]]\nagents = [\"r{a}\", \"r{b}\"]\nwindow = [{}, {}]\n",
                2 * k0,
                2 * k1
            );
            entries.push((a, b, k0, k1));
        }
        let secure = rng.random_bool(0.5);
        let s = Scenario::from_str(&text, "tiny.toml", false).unwrap();
        let Ok(g) = Grid::new(&s) else { continue };
        let expected = exhaustive_under(&s, &g, Some(&entries), secure);
        match realize_schedule(&s, &PlannerOptions::default(), secure) {
            Ok(ScheduleOutcome::Found(p)) => {
                assert_eq!(Some(p.arrival), expected, "case {case}: the arrival");
                let near = |k: usize, a: usize, b: usize| {
                    (g.centre(p.paths[a][k]) - g.centre(p.paths[b][k])).norm()
                        <= s.observation_radius + 1e-9
                };
                for (i, &(a, b, k0, k1)) in entries.iter().enumerate() {
                    assert!(
                        (k0..=k1).any(|k| near(k, a, b)),
                        "case {case}: entry {i} unmet"
                    );
                }
                if secure {
                    for a in 0..n {
                        let observed: Vec<usize> = (0..=g.ticks)
                            .filter(|&k| {
                                k == 0
                                    || k == g.ticks
                                    || entries.iter().any(|&(x, y, k0, k1)| {
                                        (x == a || y == a) && k0 <= k && k <= k1 && near(k, x, y)
                                    })
                            })
                            .collect();
                        for w in observed.windows(2) {
                            let (k1, k2) = (w[0], w[1]);
                            let ends = ((k1, p.paths[a][k1]), (k2, p.paths[a][k2]));
                            assert!(
                                secure_by_definition(&s, &g, a, ends.0, ends.1),
                                "case {case}: agent {a} insecure over ticks {k1}-{k2}"
                            );
                        }
                    }
                }
                found += 1;
            }
            Ok(ScheduleOutcome::Infeasible(_)) | Err(_) => {
                assert_eq!(expected, None, "case {case}: a false \"none\"");
                none += 1;
            }
            Ok(ScheduleOutcome::Stopped(_)) => panic!("case {case}: stopped without a time limit"),
        }
    }
    println!("{found} found, {none} none, out of {case} draws");
    assert!(
        found >= 30 && none >= 10,
        "both answers occur: {found} found, {none} none"
    );
}
