//! A brute-force checker of grid plans, independent of the SAT encoding: moves, collisions,
//! observations, waypoints and the exact focal test ([`FocalTest`]) recomputed from the paths.

use super::grid::Grid;
use super::security::FocalTest;
use super::{ExtraSensor, GridCoObservation, GridSensorObservation};
use crate::scenario::Scenario;

/// The observation ticks of agent `a` implied by the lists (start and end included).
pub fn observation_ticks(
    g: &Grid,
    paths: &[Vec<usize>],
    a: usize,
    co: &[GridCoObservation],
    sensors: &[GridSensorObservation],
    extra: &[ExtraSensor],
) -> Vec<usize> {
    let mut t: Vec<usize> = vec![0, g.ticks];
    t.extend(co.iter().filter(|o| o.agents.contains(&a)).map(|o| o.tick));
    t.extend(sensors.iter().filter(|o| o.agent == a).map(|o| o.tick));
    t.extend(
        extra
            .iter()
            .filter(|e| paths[a][e.tick] == e.cell)
            .map(|e| e.tick),
    );
    t.sort_unstable();
    t.dedup();
    t
}

/// Every violation of the grid plan, as text (empty: the plan is valid and secure).
pub fn check(
    s: &Scenario,
    g: &Grid,
    paths: &[Vec<usize>],
    co: &[GridCoObservation],
    sensors: &[GridSensorObservation],
    extra: &[ExtraSensor],
) -> Vec<String> {
    check_with(&FocalTest::new(s, g), s, paths, co, sensors, extra)
}

/// [`check`] with a given focal test (and its cache of focal minima), for callers that check
/// many variants of one plan.
pub(crate) fn check_with(
    test: &FocalTest,
    s: &Scenario,
    paths: &[Vec<usize>],
    co: &[GridCoObservation],
    sensors: &[GridSensorObservation],
    extra: &[ExtraSensor],
) -> Vec<String> {
    let g = test.grid();
    let mut bad = Vec::new();
    check_paths(s, g, paths, &mut bad);
    if s.grid.collisions {
        check_collisions(s, g, paths, &mut bad);
    }
    check_observations(s, g, paths, co, sensors, &mut bad);
    check_waypoints(s, g, paths, &mut bad);
    check_security(test, s, paths, co, sensors, extra, &mut bad);
    bad
}

/// Each path: the right length, from the start cell to the goal cell, free cells, one move per
/// tick, no move through an obstacle.
fn check_paths(s: &Scenario, g: &Grid, paths: &[Vec<usize>], bad: &mut Vec<String>) {
    for (a, agent) in s.agents.iter().enumerate() {
        let p = &paths[a];
        if p.len() != g.ticks + 1 {
            bad.push(format!("{}: {} ticks", agent.name, p.len()));
            continue;
        }
        if p[0] != g.cell_of(&agent.start) || p[g.ticks] != g.cell_of(&agent.goal) {
            bad.push(format!(
                "{}: does not go from its start cell to its goal cell",
                agent.name
            ));
        }
        for k in 0..=g.ticks {
            if !g.free[p[k]] {
                bad.push(format!("{}: blocked cell at tick {k}", agent.name));
            }
            if k < g.ticks {
                let (x0, y0) = ((p[k] % g.nx) as i64, (p[k] / g.nx) as i64);
                let (x1, y1) = ((p[k + 1] % g.nx) as i64, (p[k + 1] / g.nx) as i64);
                if (x0 - x1).abs() + (y0 - y1).abs() > 1 {
                    bad.push(format!("{}: jumps at tick {k}", agent.name));
                }
                let (a0, a1) = (g.centre(p[k]), g.centre(p[k + 1]));
                for o in &s.obstacles {
                    if let crate::geometry::Zone::Polygon(poly) = &o.zone {
                        if crate::geometry::visibility::segment_enters_interior(poly, &a0, &a1) {
                            bad.push(format!(
                                "{}: the move at tick {k} cuts obstacle {}",
                                agent.name, o.name
                            ));
                        }
                    }
                }
            }
        }
    }
}

/// No two agents in one cell.
fn check_collisions(s: &Scenario, g: &Grid, paths: &[Vec<usize>], bad: &mut Vec<String>) {
    let n = s.agents.len();
    for k in 0..=g.ticks {
        for a in 0..n {
            for b in a + 1..n {
                if paths[a][k] == paths[b][k] {
                    bad.push(format!(
                        "{} and {} share a cell at tick {k}",
                        s.agents[a].name, s.agents[b].name
                    ));
                }
            }
        }
    }
}

/// Every co-observation within the radius; every sensor observation in range and window; every
/// scheduled sensor observes its agents.
fn check_observations(
    s: &Scenario,
    g: &Grid,
    paths: &[Vec<usize>],
    co: &[GridCoObservation],
    sensors: &[GridSensorObservation],
    bad: &mut Vec<String>,
) {
    for &GridCoObservation {
        agents: [a, b],
        tick: k,
    } in co
    {
        if (g.centre(paths[a][k]) - g.centre(paths[b][k])).norm() > s.observation_radius + 1e-9 {
            bad.push(format!(
                "{} and {} do not see each other at tick {k}",
                s.agents[a].name, s.agents[b].name
            ));
        }
    }
    for &GridSensorObservation {
        agent: a,
        sensor: si,
        tick: k,
    } in sensors
    {
        let sen = &s.sensors[si];
        let t = k as f64 * g.tick;
        if (g.centre(paths[a][k]) - sen.position).norm() > sen.radius + 1e-9
            || t < sen.window[0] - 1e-9
            || t > sen.window[1] + 1e-9
        {
            bad.push(format!(
                "sensors[{si}] does not see {} at tick {k}",
                s.agents[a].name
            ));
        }
    }
    for (si, sen) in s.sensors.iter().enumerate() {
        for &a in &sen.agents {
            if !sensors.iter().any(|o| o.agent == a && o.sensor == si) {
                bad.push(format!("sensors[{si}] never observes {}", s.agents[a].name));
            }
        }
    }
}

/// Every waypoint visited in its window.
fn check_waypoints(s: &Scenario, g: &Grid, paths: &[Vec<usize>], bad: &mut Vec<String>) {
    for (i, w) in s.waypoints.iter().enumerate() {
        let c = g.cell_of(&w.position);
        let mut ks: Vec<usize> = (0..=g.ticks)
            .filter(|&k| {
                let t = k as f64 * g.tick;
                t >= w.window[0] - 1e-9 && t <= w.window[1] + 1e-9
            })
            .collect();
        if ks.is_empty() {
            ks.push(((0.5 * (w.window[0] + w.window[1]) / g.tick).round() as usize).min(g.ticks));
        }
        if !ks.iter().any(|&k| paths[w.agent][k] == c) {
            bad.push(format!("waypoints[{i}] is not visited"));
        }
    }
}

/// The exact focal test on every interval between consecutive observations.
fn check_security(
    test: &FocalTest,
    s: &Scenario,
    paths: &[Vec<usize>],
    co: &[GridCoObservation],
    sensors: &[GridSensorObservation],
    extra: &[ExtraSensor],
    bad: &mut Vec<String>,
) {
    let g = test.grid();
    for a in 0..s.agents.len() {
        let obs = observation_ticks(g, paths, a, co, sensors, extra);
        for (k1, k2) in test.insecure_intervals(a, &paths[a], &obs) {
            bad.push(format!(
                "{} can reach a forbidden zone between ticks {k1} and {k2}",
                s.agents[a].name
            ));
        }
    }
}
