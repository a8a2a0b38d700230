//! Scenario generator with planted solutions (`coplan generate FAMILY --seed N`).
//!
//! Every scenario is built *around* a plan that meets each of its constraints with margin, so it
//! is feasible by construction and the planted plan's objective bounds the optimum from above:
//!
//! 1. **Plant the trajectories.** Each agent walks through keypoints `(step, position)`: its
//!    start, the meeting points of its co-observations, its waypoints and wander points, its
//!    goal. Consecutive keypoints are at most `0.75 vmax dt` per step apart, and the trajectory
//!    is the constant-speed interpolation between them, so every step is at most `0.75 vmax dt`
//!    long. Two agents that meet stand `0.6 r` apart (`r` the observation radius); a sensor is
//!    placed within half its radius of the agent it watches.
//! 2. **Write the scenario around them.** Windows contain the planted steps; obstacles are
//!    placed at least a clearance away from every planted segment; forbidden zones are kept only
//!    when every planted reachability interval clears them by `2 m_g` in focal sum
//!    (`φ ≥ vmax Δt + 2 m_g`); a halfspace zone gets the smallest such offset (bisection).
//!
//! Families ([`Family`]) vary the geometry, the time structure and the objective; within a
//! family, the seed draws the sizes (1 to 12 agents, 30 to 200 steps), shapes (clockwise and
//! counter-clockwise polygons, octagonal boundaries) and windows.

mod floors;

use crate::geometry::{focal::min_focal_sum, Vec3, Zone};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::fmt::Write as _;

/// A family of generated scenarios.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Family {
    /// A long, narrow 2-D field; agents cross it from both ends and meet on the way.
    Corridor,
    /// Agents on parallel lanes, each meeting its neighbours in a chain.
    Lanes,
    /// Agents with several waypoints (time windows, some with a radius).
    Patrol,
    /// Trusted cameras watching the agents (some with an `agents` list).
    Sensors,
    /// Obstacles placed close to the planted paths: narrow passages.
    Passage,
    /// 3-D drones: box boundary, halfspace ceiling, point and box zones, box obstacles.
    Drones3d,
    /// The exploration objective on a small field.
    Exploration,
    /// Every window of width 0 (meetings at exact times).
    FixedWindows,
    /// Wide windows (up to 12 steps either side of the planted step).
    WideWindows,
    /// Non-convex walls (L, U and T `outline`s) next to the planted paths, and non-convex
    /// forbidden zones.
    Walls,
    /// Floors: straight walls across the field with doors where the planted paths cross them,
    /// their pieces turning into L and U outlines (wards) where the paths leave room.
    Floors,
}

impl Family {
    /// Every family, in table order.
    pub const ALL: [Family; 11] = [
        Family::Corridor,
        Family::Lanes,
        Family::Patrol,
        Family::Sensors,
        Family::Passage,
        Family::Drones3d,
        Family::Exploration,
        Family::FixedWindows,
        Family::WideWindows,
        Family::Walls,
        Family::Floors,
    ];

    /// The family's name on the command line.
    pub fn name(&self) -> &'static str {
        match self {
            Family::Corridor => "corridor",
            Family::Lanes => "lanes",
            Family::Patrol => "patrol",
            Family::Sensors => "sensors",
            Family::Passage => "passage",
            Family::Drones3d => "drones3d",
            Family::Exploration => "exploration",
            Family::FixedWindows => "fixed-windows",
            Family::WideWindows => "wide-windows",
            Family::Walls => "walls",
            Family::Floors => "floors",
        }
    }

    /// The family of a command-line name.
    pub fn from_name(name: &str) -> Option<Family> {
        Family::ALL.iter().copied().find(|f| f.name() == name)
    }
}

/// A generated scenario and its planted plan.
#[derive(Clone, Debug)]
pub struct Generated {
    /// The family it was drawn from.
    pub family: Family,
    /// The seed it was drawn with.
    pub seed: u64,
    /// The scenario file (TOML).
    pub toml: String,
    /// The planted trajectories, one per agent, `steps + 1` points each.
    pub planted: Vec<Vec<Vec3>>,
    /// The planted plan's observations `(agent, by, step)`, `by` an agent index or `sensor:K`
    /// (claims a verifier checks, as in a plan file).
    pub planted_observations: Vec<(usize, String, usize)>,
    /// The scenario's dimension (2 or 3).
    pub dim: usize,
}

impl Generated {
    /// The planted plan as a `coplan-plan/1` file (trajectories only: a verifier derives the
    /// observations from the scenario).
    pub fn planted_plan_json(&self, dt: f64) -> String {
        let mut out =
            format!("{{\n  \"format\": \"coplan-plan/1\",\n  \"dt\": {dt},\n  \"agents\": [\n");
        for (a, t) in self.planted.iter().enumerate() {
            let pts: Vec<String> = t.iter().map(|p| point_text(p, self.dim)).collect();
            let _ = writeln!(
                out,
                "    {{\"name\": \"a{a}\", \"trajectory\": [{}]}}{}",
                pts.join(", "),
                if a + 1 < self.planted.len() { "," } else { "" }
            );
        }
        out.push_str("  ],\n  \"observations\": [\n");
        let obs: Vec<String> = self
            .planted_observations
            .iter()
            .map(|(a, by, step)| {
                format!("    {{\"agent\": \"a{a}\", \"by\": \"{by}\", \"step\": {step}}}")
            })
            .collect();
        out.push_str(&obs.join(",\n"));
        out.push_str("\n  ]\n}\n");
        out
    }
}

/// The drawn sizes of one scenario.
struct Params {
    dim: usize,
    /// World extent (x, y, z).
    extent: Vec3,
    octagon: bool,
    agents: usize,
    steps: usize,
    horizon: f64,
    vmax: f64,
    radius: f64,
    /// Steps between two meeting rounds.
    period: usize,
    /// Window half-widths in steps (low, high; drawn uniformly).
    window: (usize, usize),
    chain: bool,
    waypoints: usize,
    sensors: usize,
    obstacles: usize,
    /// Clearance between planted segments and obstacles.
    clearance: f64,
    hug: bool,
    zones: usize,
    exploration: bool,
    /// Obstacles and some zones are non-convex outlines (L, U, T).
    outlines: bool,
    /// Walls across the field with doors at the planted crossings (`floors.rs`).
    walls: usize,
}

fn params(family: Family, rng: &mut ChaCha8Rng) -> Params {
    let steps = rng.random_range(30..=200);
    let agents = match family {
        Family::Patrol | Family::Sensors => rng.random_range(1..=6),
        Family::Lanes => rng.random_range(2..=12),
        Family::Exploration => rng.random_range(2..=4),
        _ => rng.random_range(2..=8),
    };
    let mut p = Params {
        dim: 2,
        extent: Vec3::new(
            rng.random_range(8.0..16.0),
            rng.random_range(8.0..16.0),
            0.0,
        ),
        octagon: rng.random_bool(0.3),
        agents,
        steps,
        horizon: steps as f64 * rng.random_range(0.25..0.6),
        vmax: rng.random_range(0.4..1.2),
        radius: rng.random_range(0.8..1.6),
        period: rng.random_range(8..=20),
        window: (0, 3),
        chain: false,
        waypoints: 0,
        sensors: rng.random_range(0..=1),
        obstacles: rng.random_range(0..=3),
        clearance: 0.4,
        hug: false,
        zones: rng.random_range(1..=4),
        exploration: false,
        outlines: false,
        walls: 0,
    };
    match family {
        Family::Corridor => {
            p.extent = Vec3::new(
                rng.random_range(16.0..30.0),
                rng.random_range(3.0..5.0),
                0.0,
            );
            p.octagon = false;
        }
        Family::Lanes => {
            p.chain = true;
            p.extent.y = 2.0 * agents as f64 + 2.0;
        }
        Family::Patrol => p.waypoints = rng.random_range(1..=4),
        Family::Sensors => p.sensors = rng.random_range(2..=5),
        Family::Passage => {
            p.obstacles = rng.random_range(3..=8);
            p.clearance = rng.random_range(0.15..0.3);
            p.hug = true;
        }
        Family::Drones3d => {
            p.dim = 3;
            p.extent.z = rng.random_range(3.0..6.0);
            p.octagon = false;
            p.agents = rng.random_range(2..=5);
        }
        Family::Exploration => {
            p.exploration = true;
            p.steps = rng.random_range(30..=60);
            p.horizon = p.steps as f64 * 0.5;
            p.extent = Vec3::new(8.0, 8.0, 0.0);
        }
        Family::FixedWindows => p.window = (0, 0),
        Family::WideWindows => p.window = (4, 12),
        Family::Walls => {
            p.obstacles = rng.random_range(2..=5);
            p.clearance = rng.random_range(0.25..0.4);
            p.hug = true;
            p.outlines = true;
        }
        Family::Floors => {
            p.walls = rng.random_range(1..=3);
            p.obstacles = rng.random_range(0..=2);
            p.clearance = rng.random_range(0.25..0.4);
            p.outlines = true;
        }
    }
    p
}

/// Generates the scenario of `family` drawn with `seed` (deterministic).
pub fn generate(family: Family, seed: u64) -> Generated {
    let mut rng = ChaCha8Rng::seed_from_u64(seed ^ ((family as u64) << 48));
    let p = params(family, &mut rng);
    let mut w = World::new(&p, &mut rng);
    w.plant(&p, &mut rng);
    w.place_walls(&p, &mut rng);
    w.place_obstacles(&p, &mut rng);
    w.place_zones(&p, &mut rng, family);
    Generated {
        family,
        seed,
        toml: w.toml(&p, family, seed),
        planted: w.trajectories(&p),
        planted_observations: w.planted_observations(),
        dim: p.dim,
    }
}

/// A fixed corpus: `per_family` seeds of every family.
pub fn corpus(per_family: usize) -> Vec<Generated> {
    let mut out = Vec::new();
    for f in Family::ALL {
        for seed in 0..per_family as u64 {
            out.push(generate(f, seed));
        }
    }
    out
}

// ------------------------------------------------------------------ the world being built

struct Meeting {
    agents: [usize; 2],
    step: usize,
    window: (usize, usize),
}

struct SensorSpec {
    position: Vec3,
    radius: f64,
    window: (usize, usize),
    /// The agents it is scheduled to watch (written as its `agents` list: a sensor without
    /// one schedules nobody, its sightings are opportunistic).
    watched: Vec<usize>,
}

struct WaypointSpec {
    agent: usize,
    position: Vec3,
    window: (usize, usize),
    radius: Option<f64>,
}

enum Shape {
    Polygon(Vec<[f64; 2]>),
    /// A simple, non-convex polygon (written as `outline`).
    Outline(Vec<[f64; 2]>),
    Box(Vec3, Vec3),
    Point(Vec3),
    Halfspace(Vec3, f64),
}

struct World {
    /// Boundary vertices (2-D) or none (box).
    boundary: Option<Vec<[f64; 2]>>,
    /// Inner margin the planted points keep from the boundary.
    inner: f64,
    keypoints: Vec<Vec<(usize, Vec3)>>,
    meetings: Vec<Meeting>,
    sensors: Vec<SensorSpec>,
    waypoints: Vec<WaypointSpec>,
    obstacles: Vec<Shape>,
    zones: Vec<Shape>,
    /// Per agent, the planted observation steps (0 and `steps` included), after planting.
    observed: Vec<Vec<usize>>,
    traj: Vec<Vec<Vec3>>,
    extent: Vec3,
    dim: usize,
    speed: f64,
}

fn point_text(p: &Vec3, dim: usize) -> String {
    let c: Vec<String> = (0..dim).map(|k| format!("{}", round6(p[k]))).collect();
    format!("[{}]", c.join(", "))
}

fn round6(v: f64) -> f64 {
    (v * 1e6).round() / 1e6
}

fn half_width(window: (usize, usize), rng: &mut ChaCha8Rng) -> (usize, usize) {
    (
        rng.random_range(window.0..=window.1),
        rng.random_range(window.0..=window.1),
    )
}

impl World {
    fn new(p: &Params, rng: &mut ChaCha8Rng) -> Self {
        let (x, y) = (p.extent.x, p.extent.y);
        let boundary = (p.dim == 2).then(|| {
            let mut v = if p.octagon {
                let c = rng.random_range(0.15..0.3) * x.min(y);
                vec![
                    [c, 0.0],
                    [x - c, 0.0],
                    [x, c],
                    [x, y - c],
                    [x - c, y],
                    [c, y],
                    [0.0, y - c],
                    [0.0, c],
                ]
            } else {
                vec![[0.0, 0.0], [x, 0.0], [x, y], [0.0, y]]
            };
            if rng.random_bool(0.5) {
                v.reverse();
            }
            v
        });
        World {
            boundary,
            inner: 0.3 + 0.3 * p.radius,
            keypoints: vec![Vec::new(); p.agents],
            meetings: Vec::new(),
            sensors: Vec::new(),
            waypoints: Vec::new(),
            obstacles: Vec::new(),
            zones: Vec::new(),
            observed: Vec::new(),
            traj: Vec::new(),
            extent: p.extent,
            dim: p.dim,
            speed: 0.75 * p.vmax * p.horizon / p.steps as f64,
        }
    }

    /// Whether `q` is inside the world by the inner margin.
    fn inside(&self, q: &Vec3) -> bool {
        let m = self.inner;
        let e = self.extent;
        let in_box = q.x >= m && q.x <= e.x - m && q.y >= m && q.y <= e.y - m;
        let in_z = self.dim == 2 || (q.z >= m.min(0.5) && q.z <= e.z * 0.6);
        let in_poly = match &self.boundary {
            Some(v) => (0..v.len()).all(|i| {
                let (a, b) = (v[i], v[(i + 1) % v.len()]);
                let cross = (b[0] - a[0]) * (q.y - a[1]) - (b[1] - a[1]) * (q.x - a[0]);
                let len = ((b[0] - a[0]).powi(2) + (b[1] - a[1]).powi(2)).sqrt();
                let ccw = orientation(v) > 0.0;
                let d = if ccw { cross } else { -cross } / len;
                d >= m
            }),
            None => true,
        };
        in_box && in_z && in_poly
    }

    fn random_point(&self, rng: &mut ChaCha8Rng) -> Vec3 {
        loop {
            let e = self.extent;
            let z = if self.dim == 3 {
                rng.random_range(0.0..e.z)
            } else {
                0.0
            };
            let q = Vec3::new(rng.random_range(0.0..e.x), rng.random_range(0.0..e.y), z);
            if self.inside(&q) {
                return q;
            }
        }
    }

    /// A random point inside the world within `reach` of `from` (from itself when none is
    /// found).
    fn reachable_point(&self, from: &Vec3, reach: f64, rng: &mut ChaCha8Rng) -> Vec3 {
        for _ in 0..50 {
            let q = from + self.random_offset(reach, rng);
            if self.inside(&q) {
                return q;
            }
        }
        *from
    }

    fn random_offset(&self, reach: f64, rng: &mut ChaCha8Rng) -> Vec3 {
        loop {
            let mut v = Vec3::new(
                rng.random_range(-1.0..1.0),
                rng.random_range(-1.0..1.0),
                0.0,
            );
            if self.dim == 3 {
                v.z = rng.random_range(-1.0..1.0);
            }
            if v.norm() <= 1.0 {
                return v * reach;
            }
        }
    }

    fn last(&self, a: usize) -> (usize, Vec3) {
        *self.keypoints[a].last().expect("a start")
    }

    // -------------------------------------------------------------- step 1: the trajectories

    fn plant(&mut self, p: &Params, rng: &mut ChaCha8Rng) {
        for a in 0..p.agents {
            let start = if p.chain {
                let y = (a as f64 + 1.0) * p.extent.y / (p.agents as f64 + 1.0);
                let x = rng.random_range(self.inner..p.extent.x - self.inner);
                let q = Vec3::new(x, y, 0.0);
                if self.inside(&q) {
                    q
                } else {
                    self.random_point(rng)
                }
            } else {
                self.random_point(rng)
            };
            self.keypoints[a].push((0, start));
        }
        self.plant_meetings(p, rng);
        self.plant_waypoints(p, rng);
        for a in 0..p.agents {
            let (k, q) = self.last(a);
            let goal = self.reachable_point(&q, self.speed * (p.steps - k) as f64 * 0.9, rng);
            self.keypoints[a].push((p.steps, goal));
        }
        self.traj = self.trajectories(p);
        self.plant_sensors(p, rng);
        self.observed = (0..p.agents)
            .map(|a| {
                let mut s = vec![0, p.steps];
                for m in &self.meetings {
                    if m.agents.contains(&a) {
                        s.push(m.step);
                    }
                }
                for (k, sen) in self.sensors.iter().enumerate() {
                    if sen.watched.contains(&a) {
                        s.push(self.sensor_step(k, a));
                    }
                }
                s.sort_unstable();
                s.dedup();
                s
            })
            .collect();
    }

    /// Meeting rounds every `period` steps: neighbour pairs in a chain (alternating even and
    /// odd pairs) or random pairs.
    fn plant_meetings(&mut self, p: &Params, rng: &mut ChaCha8Rng) {
        if p.agents < 2 {
            return;
        }
        let mut step = rng.random_range(p.period / 2..=p.period);
        let mut round = 0;
        while step + 2 < p.steps {
            let pairs: Vec<[usize; 2]> = if p.chain {
                (round % 2..p.agents - 1)
                    .step_by(2)
                    .map(|i| [i, i + 1])
                    .collect()
            } else {
                let n = rng.random_range(1..=p.agents.div_ceil(2));
                let mut v = Vec::new();
                for _ in 0..n {
                    let a = rng.random_range(0..p.agents);
                    let mut b = rng.random_range(0..p.agents - 1);
                    if b >= a {
                        b += 1;
                    }
                    v.push([a, b]);
                }
                v
            };
            for pair in pairs {
                let k = step + rng.random_range(0..=2);
                self.try_meeting(pair, k.min(p.steps - 2), p, rng);
            }
            step += p.period;
            round += 1;
        }
    }

    /// Plants a meeting of `pair` at step `k` when both can get there in time.
    fn try_meeting(&mut self, pair: [usize; 2], k: usize, p: &Params, rng: &mut ChaCha8Rng) {
        let (ka, pa) = self.last(pair[0]);
        let (kb, pb) = self.last(pair[1]);
        if ka >= k || kb >= k {
            return;
        }
        let half = 0.3 * p.radius;
        let ra = self.speed * (k - ka) as f64 - half;
        let rb = self.speed * (k - kb) as f64 - half;
        let d = (pb - pa).norm();
        if ra < 0.0 || rb < 0.0 || d > ra + rb {
            return;
        }
        for _ in 0..20 {
            let (lo, hi) = ((d - rb).max(0.0), ra.min(d));
            let t = if d > 0.0 {
                rng.random_range(lo..=hi) / d
            } else {
                0.0
            };
            let m = pa + (pb - pa) * t;
            let mut off = self.random_offset(1.0, rng);
            if off.norm() < 1e-3 {
                continue;
            }
            off *= half / off.norm();
            let (ma, mb) = (m + off, m - off);
            let ok = self.inside(&ma)
                && self.inside(&mb)
                && (ma - pa).norm() <= ra + half
                && (mb - pb).norm() <= rb + half;
            if ok {
                self.keypoints[pair[0]].push((k, ma));
                self.keypoints[pair[1]].push((k, mb));
                let window = half_width(p.window, rng);
                self.meetings.push(Meeting {
                    agents: pair,
                    step: k,
                    window,
                });
                return;
            }
        }
    }

    /// Wander points inserted between keypoints (some of them become waypoints).
    fn plant_waypoints(&mut self, p: &Params, rng: &mut ChaCha8Rng) {
        for a in 0..p.agents {
            let n_wp = p.waypoints + rng.random_range(0..=1);
            let mut kp = std::mem::take(&mut self.keypoints[a]);
            kp.sort_by_key(|k| k.0);
            let mut added: Vec<(usize, Vec3)> = Vec::new();
            let mut n_added = 0;
            let tail = p.steps;
            // segments between keypoints (the last keypoint runs to the horizon, free)
            for i in 0..kp.len() {
                let (k0, q0) = kp[i];
                let (k1, q1) = kp.get(i + 1).copied().unwrap_or((tail, q0));
                if k1 < k0 + 4 || n_added >= n_wp {
                    continue;
                }
                let km = (k0 + k1) / 2;
                let mid = if i + 1 < kp.len() {
                    (q0 + q1) * 0.5
                } else {
                    q0
                };
                let slack = if i + 1 < kp.len() {
                    (self.speed * (k1 - k0) as f64 - (q1 - q0).norm()) / 2.0
                } else {
                    self.speed * (km - k0) as f64
                };
                if slack <= 0.2 {
                    continue;
                }
                for _ in 0..20 {
                    let q = mid + self.random_offset(0.9 * slack, rng);
                    let ok = self.inside(&q)
                        && (q - q0).norm() <= self.speed * (km - k0) as f64
                        && (i + 1 == kp.len() || (q1 - q).norm() <= self.speed * (k1 - km) as f64);
                    if ok {
                        added.push((km, q));
                        n_added += 1;
                        if n_added <= p.waypoints {
                            let window = half_width(p.window, rng);
                            self.waypoints.push(WaypointSpec {
                                agent: a,
                                position: q,
                                window: (km.saturating_sub(window.0), (km + window.1).min(p.steps)),
                                radius: rng.random_bool(0.5).then(|| rng.random_range(0.05..0.3)),
                            });
                        }
                        break;
                    }
                }
            }
            kp.extend(added);
            kp.sort_by_key(|k| k.0);
            self.keypoints[a] = kp;
        }
    }

    /// Cameras near planted positions.
    fn plant_sensors(&mut self, p: &Params, rng: &mut ChaCha8Rng) {
        for _ in 0..p.sensors {
            let a = rng.random_range(0..p.agents);
            let k = rng.random_range(1..p.steps);
            let radius = rng.random_range(0.6..1.5);
            let position = self.traj[a][k] + self.random_offset(0.4 * radius, rng);
            let hw = half_width(p.window, rng);
            let window = (k.saturating_sub(hw.0), (k + hw.1).min(p.steps));
            let seen = |b: usize, tr: &[Vec<Vec3>]| {
                (window.0..=window.1).any(|j| (tr[b][j] - position).norm() <= 0.8 * radius)
            };
            let watched: Vec<usize> = (0..p.agents).filter(|&b| seen(b, &self.traj)).collect();
            self.sensors.push(SensorSpec {
                position,
                radius,
                window,
                watched,
            });
        }
    }

    /// The planted step at which sensor `k` sees agent `a`: the nearest one in its window.
    fn sensor_step(&self, k: usize, a: usize) -> usize {
        let s = &self.sensors[k];
        (s.window.0..=s.window.1)
            .min_by(|&i, &j| {
                let di = (self.traj[a][i] - s.position).norm();
                let dj = (self.traj[a][j] - s.position).norm();
                di.total_cmp(&dj)
            })
            .expect("a window has a step")
    }

    fn planted_observations(&self) -> Vec<(usize, String, usize)> {
        let mut out = Vec::new();
        for m in &self.meetings {
            let [a, b] = m.agents;
            out.push((a, format!("a{b}"), m.step));
            out.push((b, format!("a{a}"), m.step));
        }
        for (k, sen) in self.sensors.iter().enumerate() {
            for &a in &sen.watched {
                out.push((a, format!("sensor:{k}"), self.sensor_step(k, a)));
            }
        }
        out
    }

    /// The planted trajectories, rounded as the file writes points (1e-6 m).
    fn trajectories(&self, p: &Params) -> Vec<Vec<Vec3>> {
        self.exact_trajectories(p)
            .into_iter()
            .map(|t| t.iter().map(|q| q.map(round6)).collect())
            .collect()
    }

    fn exact_trajectories(&self, p: &Params) -> Vec<Vec<Vec3>> {
        self.keypoints
            .iter()
            .map(|kp| {
                (0..=p.steps)
                    .map(|j| {
                        let i = kp.iter().rposition(|k| k.0 <= j).unwrap_or(0);
                        let (k0, q0) = kp[i];
                        match kp.get(i + 1) {
                            Some(&(k1, q1)) if k1 > k0 => {
                                q0 + (q1 - q0) * ((j - k0) as f64 / (k1 - k0) as f64)
                            }
                            _ => q0,
                        }
                    })
                    .collect()
            })
            .collect()
    }

    // -------------------------------------------------------------- step 2: obstacles and zones

    /// The smallest distance from `zone` to any planted segment (a lower bound: points sampled
    /// at spacing `h` along each segment, less `h/2`).
    fn clearance_to_paths(&self, zone: &Zone) -> f64 {
        let h = 0.05;
        let mut best = f64::INFINITY;
        for t in &self.traj {
            for w in t.windows(2) {
                let len = (w[1] - w[0]).norm();
                let n = (len / h).ceil().max(1.0) as usize;
                for i in 0..=n {
                    let q = w[0] + (w[1] - w[0]) * (i as f64 / n as f64);
                    best = best.min(zone.signed_distance(&q) - h / 2.0);
                }
            }
        }
        best
    }

    fn random_shape(&self, size: f64, center: Vec3, rng: &mut ChaCha8Rng) -> Shape {
        if self.dim == 3 {
            let h = Vec3::new(
                rng.random_range(0.3..1.0) * size,
                rng.random_range(0.3..1.0) * size,
                rng.random_range(0.3..1.0) * size,
            );
            let mut lo = center - h;
            lo.z = lo.z.max(0.0);
            return Shape::Box(lo, center + h);
        }
        if rng.random_bool(0.3) {
            let h = Vec3::new(
                rng.random_range(0.3..1.0) * size,
                rng.random_range(0.3..1.0) * size,
                0.0,
            );
            return Shape::Box(center - h, center + h);
        }
        let n = rng.random_range(3..=8);
        let rot = rng.random_range(0.0..std::f64::consts::TAU);
        let mut v: Vec<[f64; 2]> = (0..n)
            .map(|i| {
                let ang = rot + std::f64::consts::TAU * i as f64 / n as f64;
                [
                    round6(center.x + size * ang.cos()),
                    round6(center.y + size * ang.sin()),
                ]
            })
            .collect();
        if rng.random_bool(0.5) {
            v.reverse();
        }
        Shape::Polygon(v)
    }

    fn place_obstacles(&mut self, p: &Params, rng: &mut ChaCha8Rng) {
        let mut tries = 0;
        while self.obstacles.len() < p.obstacles && tries < 400 {
            tries += 1;
            let size = rng.random_range(0.3..1.2);
            let center = if p.hug {
                // next to a planted point, just off the path
                let a = rng.random_range(0..self.traj.len());
                let j = rng.random_range(0..self.traj[a].len());
                self.traj[a][j] + self.random_offset(1.0, rng).normalize() * (size + p.clearance)
            } else {
                self.random_point(rng)
            };
            let shape = if p.outlines {
                random_outline(size, center, rng)
            } else {
                self.random_shape(size, center, rng)
            };
            let zones = shape_zones(&shape);
            if zones
                .iter()
                .any(|z| self.clearance_to_paths(z) < p.clearance)
            {
                continue;
            }
            let apart = self.obstacles.iter().all(|o| {
                let others = shape_zones(o);
                let far = |zs: &[Zone], q: &Vec3| zs.iter().all(|z| z.signed_distance(q) > 0.3);
                sample_points(&shape).iter().all(|q| far(&others, q))
                    && sample_points(o).iter().all(|q| far(&zones, q))
            });
            let inside_world = sample_points(&shape).iter().all(|q| {
                q.x > 0.05 && q.y > 0.05 && q.x < self.extent.x - 0.05 && q.y < self.extent.y - 0.05
            });
            if apart && inside_world {
                self.obstacles.push(shape);
            }
        }
    }

    /// The smallest focal margin `φ − vmax Δt` of the planted intervals against `zone`.
    fn focal_margin(&self, zone: &Zone, p: &Params) -> f64 {
        let dt = p.horizon / p.steps as f64;
        let mut best = f64::INFINITY;
        for (a, obs) in self.observed.iter().enumerate() {
            for w in obs.windows(2) {
                let (x1, x2) = (self.traj[a][w[0]], self.traj[a][w[1]]);
                let reach = p.vmax * (w[1] - w[0]) as f64 * dt;
                best = best.min(min_focal_sum(zone, &x1, &x2).phi - reach);
            }
        }
        best
    }

    fn place_zones(&mut self, p: &Params, rng: &mut ChaCha8Rng, family: Family) {
        let needed = 0.2;
        if family == Family::Drones3d {
            // the ceiling: the lowest offset that clears every interval
            let n = Vec3::new(0.0, 0.0, 1.0);
            if let Some(off) = self.halfspace_offset(n, p, needed) {
                self.zones.push(Shape::Halfspace(n, round6(off)));
            }
        }
        let mut tries = 0;
        while self.zones.len() < p.zones && tries < 300 {
            tries += 1;
            let kind = rng.random_range(0..10);
            let shape = if kind < 2 {
                Shape::Point(self.random_point(rng))
            } else if kind == 2 && self.dim == 2 {
                let ang = rng.random_range(0.0..std::f64::consts::TAU);
                let n = Vec3::new(round6(ang.cos()), round6(ang.sin()), 0.0);
                match self.halfspace_offset(n, p, needed) {
                    Some(off) => Shape::Halfspace(n, round6(off)),
                    None => continue,
                }
            } else if p.outlines && kind < 6 {
                let size = rng.random_range(0.4..1.2);
                random_outline(size, self.random_point(rng), rng)
            } else {
                let size = rng.random_range(0.2..1.0);
                self.random_shape(size, self.random_point(rng), rng)
            };
            let zones = shape_zones(&shape);
            if zones.iter().all(|z| self.focal_margin(z, p) >= needed) {
                self.zones.push(shape);
            }
        }
        if self.zones.is_empty() {
            // a halfspace always fits somewhere
            let n = if self.dim == 3 {
                Vec3::new(0.0, 0.0, 1.0)
            } else {
                Vec3::new(0.0, 1.0, 0.0)
            };
            if let Some(off) = self.halfspace_offset(n, p, needed) {
                self.zones.push(Shape::Halfspace(n, round6(off)));
            }
        }
    }

    /// The smallest offset `o` (bisection) such that `{nᵀx ≥ o}` clears every planted interval
    /// by `needed`; `None` when that takes more than the world's size beyond it.
    fn halfspace_offset(&self, n: Vec3, p: &Params, needed: f64) -> Option<f64> {
        let size = self.extent.norm();
        let hi_start = self
            .traj
            .iter()
            .flatten()
            .map(|q| n.dot(q))
            .fold(f64::NEG_INFINITY, f64::max);
        let (mut lo, mut hi) = (hi_start, hi_start + 2.0 * size);
        let clear = |o: f64| {
            let z = Zone::Halfspace {
                normal: n,
                offset: round6(o),
            };
            self.focal_margin(&z, p) >= needed
        };
        if !clear(hi) {
            return None;
        }
        for _ in 0..40 {
            let mid = 0.5 * (lo + hi);
            if clear(mid) {
                hi = mid;
            } else {
                lo = mid;
            }
        }
        Some(hi + 1e-5)
    }

    // -------------------------------------------------------------- the file

    fn toml(&self, p: &Params, family: Family, seed: u64) -> String {
        let mut s = self.world_toml(p, family, seed);
        self.tasks_toml(p, &mut s);
        let kind = if p.exploration {
            "exploration"
        } else {
            "length"
        };
        let _ = writeln!(s, "[objective]\nkind = \"{kind}\"");
        s
    }

    /// The header, `[time]`, `[motion]`, `[sensing]`, `[world]` and the agents.
    fn world_toml(&self, p: &Params, family: Family, seed: u64) -> String {
        let d = self.dim;
        let mut s = String::new();
        let _ = writeln!(
            s,
            "# generated: coplan generate {} --seed {seed}",
            family.name()
        );
        let _ = writeln!(s, "name = \"{}-{seed}\"\n", family.name());
        let _ = writeln!(s, "[time]\nhorizon = {}\nsteps = {}\n", p.horizon, p.steps);
        let _ = writeln!(s, "[motion]\nvmax = {}\n", p.vmax);
        let _ = writeln!(s, "[sensing]\nobservation_radius = {}\n", p.radius);
        s.push_str("[world]\n");
        match &self.boundary {
            Some(v) => {
                let pts: Vec<String> = v.iter().map(|q| format!("[{}, {}]", q[0], q[1])).collect();
                let _ = writeln!(s, "boundary = [{}]\n", pts.join(", "));
            }
            None => {
                let _ = writeln!(
                    s,
                    "boundary_box = {{ min = [0, 0, 0], max = [{}, {}, {}] }}\n",
                    self.extent.x, self.extent.y, self.extent.z
                );
            }
        }
        for (i, o) in self.obstacles.iter().enumerate() {
            let _ = writeln!(
                s,
                "[[world.obstacles]]\nname = \"obstacle{i}\"\n{}\n",
                shape_text(o, d)
            );
        }
        for (i, z) in self.zones.iter().enumerate() {
            let _ = writeln!(
                s,
                "[[world.forbidden]]\nname = \"zone{i}\"\n{}\n",
                shape_text(z, d)
            );
        }
        for (a, kp) in self.keypoints.iter().enumerate() {
            let _ = writeln!(
                s,
                "[[agents]]\nname = \"a{a}\"\nstart = {}\ngoal = {}\n",
                point_text(&kp[0].1, d),
                point_text(&kp.last().expect("a goal").1, d)
            );
        }
        s
    }

    /// The waypoints, the schedule and the sensors.
    fn tasks_toml(&self, p: &Params, s: &mut String) {
        let dt = p.horizon / p.steps as f64;
        let d = self.dim;
        let t = |k: usize| k as f64 * dt;
        for w in &self.waypoints {
            let _ = writeln!(
                s,
                "[[waypoints]]\nagent = \"a{}\"\nposition = {}\nwindow = [{}, {}]",
                w.agent,
                point_text(&w.position, d),
                t(w.window.0),
                t(w.window.1)
            );
            if let Some(r) = w.radius {
                let _ = writeln!(s, "radius = {r}");
            }
            s.push('\n');
        }
        for m in &self.meetings {
            let _ = writeln!(
                s,
                "[[schedule]]\nagents = [\"a{}\", \"a{}\"]\nwindow = [{}, {}]\n",
                m.agents[0],
                m.agents[1],
                t(m.step.saturating_sub(m.window.0)),
                t((m.step + m.window.1).min(p.steps))
            );
        }
        for sen in &self.sensors {
            let _ = writeln!(
                s,
                "[[sensors]]\nposition = {}\nradius = {}\nwindow = [{}, {}]",
                point_text(&sen.position, d),
                sen.radius,
                t(sen.window.0),
                t(sen.window.1)
            );
            {
                let names: Vec<String> = sen.watched.iter().map(|a| format!("\"a{a}\"")).collect();
                let _ = writeln!(s, "agents = [{}]", names.join(", "));
            }
            s.push('\n');
        }
    }
}

fn orientation(v: &[[f64; 2]]) -> f64 {
    (0..v.len())
        .map(|i| {
            let (a, b) = (v[i], v[(i + 1) % v.len()]);
            a[0] * b[1] - a[1] * b[0]
        })
        .sum()
}

/// The zones a shape loads as: one, or an outline's convex parts as the loader makes them.
fn shape_zones(s: &Shape) -> Vec<Zone> {
    let one = |z: Zone| vec![z];
    match s {
        Shape::Outline(v) => crate::geometry::decompose::overlapping_convex_parts(v)
            .expect("a generated outline is simple")
            .into_iter()
            .map(Zone::Polygon)
            .collect(),
        Shape::Polygon(v) => one(Zone::Polygon(
            crate::geometry::ConvexPolygon::new(v).expect("a regular polygon is convex"),
        )),
        Shape::Box(lo, hi) if lo.z == hi.z => one(Zone::Polygon(
            crate::geometry::ConvexPolygon::rectangle([lo.x, lo.y], [hi.x, hi.y])
                .expect("a box has area"),
        )),
        Shape::Box(lo, hi) => one(Zone::Box { min: *lo, max: *hi }),
        Shape::Point(q) => one(Zone::Point(*q)),
        Shape::Halfspace(n, o) => one(Zone::Halfspace {
            normal: *n,
            offset: *o,
        }),
    }
}

/// A random L, U or T of overall size about `2 size` around `center`, its arms `0.2` to
/// `0.45 size` thick, rotated at random.
fn random_outline(size: f64, center: Vec3, rng: &mut ChaCha8Rng) -> Shape {
    let (w, h) = (
        rng.random_range(1.2..2.2) * size,
        rng.random_range(1.2..2.2) * size,
    );
    let th = rng.random_range(0.2..0.45) * size;
    let local: Vec<[f64; 2]> = match rng.random_range(0..3) {
        0 => vec![[0.0, 0.0], [w, 0.0], [w, th], [th, th], [th, h], [0.0, h]],
        1 => vec![
            [0.0, 0.0],
            [w, 0.0],
            [w, h],
            [w - th, h],
            [w - th, th],
            [th, th],
            [th, h],
            [0.0, h],
        ],
        _ => vec![
            [0.0, 0.0],
            [w, 0.0],
            [w, th],
            [(w + th) / 2.0, th],
            [(w + th) / 2.0, h],
            [(w - th) / 2.0, h],
            [(w - th) / 2.0, th],
            [0.0, th],
        ],
    };
    let rot = rng.random_range(0.0..std::f64::consts::TAU);
    let (s, c) = rot.sin_cos();
    let mut v: Vec<[f64; 2]> = local
        .iter()
        .map(|q| {
            let (x, y) = (q[0] - w / 2.0, q[1] - h / 2.0);
            [
                round6(center.x + c * x - s * y),
                round6(center.y + s * x + c * y),
            ]
        })
        .collect();
    if rng.random_bool(0.5) {
        v.reverse();
    }
    Shape::Outline(v)
}

/// Vertices (or corners) of a bounded shape, for the separation tests between obstacles.
fn sample_points(s: &Shape) -> Vec<Vec3> {
    match s {
        Shape::Polygon(v) | Shape::Outline(v) => {
            v.iter().map(|q| Vec3::new(q[0], q[1], 0.0)).collect()
        }
        Shape::Box(lo, hi) => (0..8)
            .map(|i| {
                Vec3::new(
                    if i & 1 == 0 { lo.x } else { hi.x },
                    if i & 2 == 0 { lo.y } else { hi.y },
                    if i & 4 == 0 { lo.z } else { hi.z },
                )
            })
            .collect(),
        Shape::Point(q) => vec![*q],
        Shape::Halfspace(..) => Vec::new(),
    }
}

fn shape_text(s: &Shape, dim: usize) -> String {
    match s {
        Shape::Polygon(v) => {
            let pts: Vec<String> = v.iter().map(|q| format!("[{}, {}]", q[0], q[1])).collect();
            format!("polygon = [{}]", pts.join(", "))
        }
        Shape::Outline(v) => {
            let pts: Vec<String> = v.iter().map(|q| format!("[{}, {}]", q[0], q[1])).collect();
            format!("outline = [{}]", pts.join(", "))
        }
        Shape::Box(lo, hi) => format!(
            "box = {{ min = {}, max = {} }}",
            point_text(lo, dim),
            point_text(hi, dim)
        ),
        Shape::Point(q) => format!("point = {}", point_text(q, dim)),
        Shape::Halfspace(n, o) => format!(
            "halfspace = {{ normal = {}, offset = {o} }}",
            point_text(n, dim)
        ),
    }
}
