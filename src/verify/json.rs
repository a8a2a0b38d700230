//! The verifier's machine-readable outputs as serde types: the report of `coplan verify --json`
//! ([`ReportJson`]) and the attacks file of `coplan verify --attacks` ([`AttacksFile`]), both
//! described in docs/formats.md. Keys are serialized in alphabetical order (what the output has
//! always been); a margin that is not finite (no observation, no zone) is written as `null`.

use super::{Attack, Report};
use crate::plan::point_to_vec;
use crate::scenario::Scenario;
use serde::Serialize;

/// `coplan verify --json`.
#[derive(Serialize)]
pub struct ReportJson {
    /// Every attack found, in every model.
    pub attacks: Vec<AttackJson>,
    /// Every check of the plan's constraints.
    pub checks: Vec<CheckJson>,
    /// Every constraint met (segments through obstacles excepted with `--allow-segments`).
    pub constraints_ok: bool,
    /// Every reachability interval.
    pub intervals: Vec<IntervalJson>,
    /// The verdict's model is secure (`--strict`: the strict model too).
    pub secure: bool,
    /// Secure in free space.
    pub secure_free: bool,
    /// Secure around obstacles.
    pub secure_obstacles: bool,
    /// Secure in the strict sensing model.
    pub secure_strict: bool,
    /// Straight segments that cut an obstacle, described.
    pub segment_crossings: Vec<String>,
}

/// One check of a constraint.
#[derive(Serialize)]
pub struct CheckJson {
    /// The constraint kind, e.g. `velocity`.
    pub kind: &'static str,
    /// What was checked.
    pub label: String,
    /// Metres by which it holds (negative: violated by that much).
    pub margin: f64,
    /// Whether it holds.
    pub ok: bool,
}

/// One reachability interval.
#[derive(Serialize)]
pub struct IntervalJson {
    /// The agent's name.
    pub agent: String,
    /// The observation step the interval starts at.
    pub from_step: usize,
    /// Margin in free space, metres.
    pub margin_free: f64,
    /// Margin around obstacles, metres.
    pub margin_obstacles: f64,
    /// Margin in the strict sensing model, metres.
    pub margin_strict: f64,
    /// The ellipse's least clearance of the zones, metres.
    pub min_clearance: f64,
    /// Whether the obstacle-aware bounds decided.
    pub obstacles_proven: bool,
    /// Insecure in free space, secure only because obstacles block the attack.
    pub safe_only_thanks_to_obstacles: bool,
    /// The observation step the interval ends at.
    pub to_step: usize,
}

/// `coplan verify --attacks`.
#[derive(Serialize)]
pub struct AttacksFile {
    /// Every attack found, in every model.
    pub attacks: Vec<AttackJson>,
}

/// One attack with its witness path.
#[derive(Serialize)]
pub struct AttackJson {
    /// The agent's name.
    pub agent: String,
    /// The observation step the interval starts at.
    pub from_step: usize,
    /// The sensing model: `free`, `obstacles` or `strict`.
    pub model: &'static str,
    /// The observation step the interval ends at.
    pub to_step: usize,
    /// The timed witness path.
    pub witness: Vec<WitnessPoint>,
    /// The zone's name.
    pub zone: String,
}

/// A point of a witness path.
#[derive(Serialize)]
pub struct WitnessPoint {
    /// The position (`dim` coordinates).
    pub position: Vec<f64>,
    /// The time, seconds.
    pub t: f64,
}

impl AttackJson {
    /// The attack with names from the scenario.
    pub fn new(s: &Scenario, a: &Attack) -> Self {
        Self {
            agent: s.agents[a.agent].name.clone(),
            from_step: a.from_step,
            model: a.model.as_str(),
            to_step: a.to_step,
            witness: a
                .witness
                .iter()
                .map(|(t, p)| WitnessPoint {
                    position: point_to_vec(p, s.dim),
                    t: *t,
                })
                .collect(),
            zone: s.forbidden[a.zone].name.clone(),
        }
    }
}

impl AttacksFile {
    /// Every attack of the report.
    pub fn new(s: &Scenario, report: &Report) -> Self {
        Self {
            attacks: report
                .attacks
                .iter()
                .map(|a| AttackJson::new(s, a))
                .collect(),
        }
    }
}

impl ReportJson {
    /// The whole report; `constraints_ok` and `secure` are the verdict's (they depend on the
    /// command line's `--allow-segments` and `--strict`).
    pub fn new(s: &Scenario, report: &Report, constraints_ok: bool, secure: bool) -> Self {
        Self {
            attacks: AttacksFile::new(s, report).attacks,
            checks: report
                .checks
                .iter()
                .map(|c| CheckJson {
                    kind: c.kind,
                    label: c.label.clone(),
                    margin: c.margin,
                    ok: c.ok,
                })
                .collect(),
            constraints_ok,
            intervals: report
                .intervals
                .iter()
                .map(|i| IntervalJson {
                    agent: s.agents[i.agent].name.clone(),
                    from_step: i.from_step,
                    margin_free: i.focal_margin,
                    margin_obstacles: i.obstacle_margin,
                    margin_strict: i.strict_margin,
                    min_clearance: i.min_clearance,
                    obstacles_proven: i.obstacle_proven,
                    safe_only_thanks_to_obstacles: i.focal_margin <= 0.0
                        && i.obstacle_margin > 0.0
                        && i.obstacle_proven,
                    to_step: i.to_step,
                })
                .collect(),
            secure,
            secure_free: report.secure(),
            secure_obstacles: report.secure_around_obstacles(),
            secure_strict: report.secure_strict(),
            segment_crossings: report
                .segment_crossings
                .iter()
                .map(|c| c.describe(s))
                .collect(),
        }
    }
}
