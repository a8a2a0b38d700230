//! Sensor observations: a scheduled agent comes within a static sensor's radius in its window.
//!
//! ADMM: the same map and set as a waypoint with the sensor's position and radius, stacked
//! `D = [x_j]_{j ∈ window}`, ζ = `{ some block j has |x_j − s| ≤ r_s }`
//! ([`super::waypoint::WindowedVisit`], realizing [`super::Realizes::Sensor`]); the grid
//! planner's planned observations at their fixed steps. The refinement: the chosen step's
//! point within `max(r_s − m, r_s / 2)` of the sensor (a cone with a slack); the exact
//! violation: its distance beyond that.

use super::{waypoint::WindowedVisit, Constraint, PointRef, Realizes, WindowChoice};
use crate::geometry::Vec3;
use crate::scenario::SensorObservationAt;
use crate::solve::choices::Choices;
use crate::solve::problem::Problem;
use crate::solve::socp::linearization::{DistanceRow, Linearization};
use crate::solve::socp::Socp;

/// ADMM's sensor observations: each scheduled agent in range at a step of the sensor's window
/// (initially the step nearest the sensor at `positions`), and the grid planner's planned
/// observations at their steps.
pub(crate) fn admm_constraints(problem: &Problem, positions: &[Vec3], out: &mut Vec<Constraint>) {
    let s = problem.scenario;
    for (k, sensor) in s.sensors.iter().enumerate() {
        for &a in &sensor.agents {
            let pts = super::window_points(a, sensor.steps);
            let pos: Vec<Vec3> = pts
                .iter()
                .map(|p| positions[problem.points.index(*p)])
                .collect();
            let chosen = super::nearest_block(&pos, &|b| (pos[b] - sensor.position).norm());
            let visit = WindowedVisit {
                points: pts,
                position: sensor.position,
                radius: sensor.radius,
                tightened: problem.limits.sensor_radius(sensor.radius),
                choice: WindowChoice::new(chosen, super::hysteresis(sensor.radius)),
            };
            out.push(visit.constraint(
                Realizes::Sensor {
                    agent: a,
                    sensor: k,
                },
                format!("sensors[{k}] {}", s.agents[a].name),
            ));
        }
    }
    for &SensorObservationAt {
        agent: a,
        sensor: k,
        step,
    } in &s.planned_sensor_observations
    {
        let sensor = &s.sensors[k];
        let visit = WindowedVisit {
            points: vec![PointRef { agent: a, step }],
            position: sensor.position,
            radius: sensor.radius,
            tightened: problem.limits.sensor_radius(sensor.radius),
            choice: WindowChoice::fixed(0),
        };
        out.push(visit.constraint(
            Realizes::Sensor {
                agent: a,
                sensor: k,
            },
            format!("sensors[{k}] {} (planned)", s.agents[a].name),
        ));
    }
}

/// The refinement's rows: `|x_j − s| ≤ max(r_s − m, r_s / 2) + σ` at each sensor
/// observation's chosen step.
pub(crate) fn socp_rows(lin: &Linearization, socp: &mut Socp, ch: &Choices) {
    for &SensorObservationAt {
        agent: a,
        sensor: k,
        step,
    } in &ch.sensors
    {
        let p = PointRef { agent: a, step };
        let sen = &lin.s().sensors[k];
        if lin.free(p) {
            let limit = lin.problem.limits.sensor_radius(sen.radius);
            // a planned observation (the grid planner's, of a sensor without an agents list)
            // has its one step; a scheduled one the step chosen in the sensor's window
            let row = if sen.agents.is_empty() {
                DistanceRow::AtFixedStep
            } else {
                DistanceRow::in_window(sen.steps)
            };
            lin.distance_cone(socp, p, Err(sen.position), limit, row);
        }
    }
}

/// The exact violations of the sensor observations at `x` under `ch`: `f(agent, e)` per
/// observation, `e` the distance at its chosen step beyond the tightened radius.
pub(crate) fn violations(
    problem: &Problem,
    x: &[Vec3],
    ch: &Choices,
    f: &mut impl FnMut(&[usize], f64),
) {
    let s = problem.scenario;
    let n = s.steps + 1;
    for &SensorObservationAt {
        agent: a,
        sensor: k,
        step: j,
    } in &ch.sensors
    {
        let sen = &s.sensors[k];
        let e = (x[a * n + j] - sen.position).norm() - problem.limits.sensor_radius(sen.radius);
        f(&[a], e);
    }
}
