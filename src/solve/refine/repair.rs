//! Window-step repair: when the refinement stops with a reachability interval it cannot clear,
//! the observations at its ends move to other steps of their windows.

use super::{refine, RefineError, RefineSettings, Refined};
use crate::geometry::focal::min_focal_sum;
use crate::geometry::Vec3;
use crate::objective::Objective;
use crate::solve::choices::{observation_steps, observation_steps_of_all, Choices};
use crate::solve::problem::Problem;

/// The reachability intervals `(agent, from_step, to_step)` that `x` does not clear under `ch`.
fn blocking_intervals(problem: &Problem, x: &[Vec3], ch: &Choices) -> Vec<(usize, usize, usize)> {
    let s = problem.scenario;
    let n = s.steps + 1;
    let mut out = Vec::new();
    for (a, steps) in observation_steps_of_all(s, ch).iter().enumerate() {
        for w in steps.windows(2) {
            let need = problem.need(a, w[0], w[1]);
            let short = s.forbidden.iter().any(|z| {
                min_focal_sum(&z.zone, &x[a * n + w[0]], &x[a * n + w[1]]).phi < need - 1e-7
            });
            if short {
                out.push((a, w[0], w[1]));
            }
        }
    }
    out
}

/// Window-step repair, for a refinement that stops with a reachability interval it cannot clear
/// (its length, fixed by the window steps chosen, is the problem: e.g. a meeting placed at the
/// goal step leaves the whole horizon unobserved). The co-observations and scheduled sensor
/// observations at the ends of a blocking interval are moved to other steps of their windows,
/// the candidates tried in order of the longest observation gap they leave (as
/// [`crate::solve::choices::balanced_choices`] scores them), each with a few refinement rounds; a candidate is kept when
/// it lowers the sum of violations. At most `budget` candidates are tried.
pub fn repair_windows(
    problem: &Problem,
    objective: &dyn Objective,
    start: Refined,
    ch: &Choices,
    settings: &RefineSettings,
    budget: usize,
) -> Result<(Refined, Choices), RefineError> {
    let s = problem.scenario;
    let n_scheduled: usize = s.sensors.iter().map(|k| k.agents.len()).sum();
    let (mut best, mut best_ch) = (start, ch.clone());
    let mut tries = 0;
    let gap = |c: &Choices, a: usize| {
        observation_steps(s, c, a)
            .windows(2)
            .map(|w| w[1] - w[0])
            .max()
            .unwrap_or(0)
    };
    while best.max_slack > 1e-7 && tries < budget {
        let mut candidates: Vec<(usize, Choices)> = Vec::new();
        for (a, j1, j2) in blocking_intervals(problem, &best.positions, &best_ch) {
            for (i, c) in s.schedule.iter().enumerate() {
                let now = best_ch.schedule[i];
                if c.agents.contains(&a) && (now == j1 || now == j2) {
                    for j in (c.steps.0..=c.steps.1).filter(|&j| j != now) {
                        let mut cand = best_ch.clone();
                        cand.schedule[i] = j;
                        let score = gap(&cand, c.agents[0]).max(gap(&cand, c.agents[1]));
                        candidates.push((score, cand));
                    }
                }
            }
            for i in 0..n_scheduled {
                let (b, k, now) = {
                    let o = best_ch.sensors[i];
                    (o.agent, o.sensor, o.step)
                };
                if b == a && (now == j1 || now == j2) {
                    let w = s.sensors[k].steps;
                    for j in (w.0..=w.1).filter(|&j| j != now) {
                        let mut cand = best_ch.clone();
                        cand.sensors[i].step = j;
                        candidates.push((gap(&cand, a), cand));
                    }
                }
            }
        }
        candidates.sort_by_key(|c| c.0);
        let mut improved = false;
        for (_, cand) in candidates.into_iter().take(8) {
            if tries >= budget {
                break;
            }
            tries += 1;
            let short = RefineSettings {
                max_rounds: 6,
                ..settings.clone()
            };
            let r = refine(problem, objective, &best.positions, &cand, &short)?;
            if r.violation_sum < 0.9 * best.violation_sum {
                best = r;
                best_ch = cand;
                improved = true;
                break;
            }
        }
        if !improved {
            break;
        }
    }
    if best.max_slack <= 1e-7 {
        // polish the repaired structure to a stationary point
        best = refine(problem, objective, &best.positions, &best_ch, settings)?;
    }
    Ok((best, best_ch))
}
