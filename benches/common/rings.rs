//! A generator of counter-rotating ring fleets with planted plans (issue 47): what the
//! repository's other generators lack: paths that circulate instead of running straight, and
//! partners that change every window.
//!
//! Structure drawn per seed, not only positions: 2 or 3 rings round a forbidden polygonal depot
//! (5 to 8 sides, random radius and rotation), adjacent rings turning opposite ways at their own
//! speeds (45-80 % of vmax), the agents shared unevenly among the rings with random phases, a
//! co-observation at every pass of two agents on adjacent rings (their angles coincide; the
//! rings are closer than the observation radius), windows of 0-2 steps either side of the
//! planted step, cameras that see each agent every few seconds (at random times), and small posts (box
//! obstacles) off the planted paths. The planted plan is every agent on its ring at constant
//! angular speed; a case counts only when the independent verifier finds it secure (the rest
//! are reported as rejected, not planned).

use coplan::geometry::Vec3;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::f64::consts::TAU;
use std::fmt::Write;

/// One generated case: the scenario file and the planted trajectories.
pub struct RingCase {
    pub toml: String,
    pub planted: Vec<Vec<Vec3>>,
}

/// The step, s, and top speed, m/s, of every generated case.
const DT: f64 = 0.5;
const VMAX: f64 = 1.0;

/// One agent on its ring: angle `theta0 + omega t`.
struct Agent {
    ring: usize,
    theta0: f64,
    omega: f64,
}

/// The drawn structure: rings round a depot at `centre`, the agents on them.
struct Rings {
    radii: Vec<f64>,
    centre: Vec3,
    depot_r: f64,
    radius_obs: f64,
    fleet: Vec<Agent>,
}

impl Rings {
    /// Agent `a`'s planted position at time `t`.
    fn at(&self, a: &Agent, t: f64) -> Vec3 {
        let th = a.theta0 + a.omega * t;
        self.centre + self.radii[a.ring] * Vec3::new(th.cos(), th.sin(), 0.0)
    }
}

/// The ring fleet of `seed` with `agents` agents and `steps` steps (dt 0.5 s, vmax 1 m/s).
pub fn ring_case(seed: u64, agents: usize, steps: usize) -> RingCase {
    let mut rng = ChaCha8Rng::seed_from_u64(seed ^ 0x5249_4e47);
    let rings = draw_rings(&mut rng, agents);
    let planted: Vec<Vec<Vec3>> = rings
        .fleet
        .iter()
        .map(|a| (0..=steps).map(|j| rings.at(a, j as f64 * DT)).collect())
        .collect();
    let mut toml = String::new();
    let n_rings = rings.radii.len();
    let _ = writeln!(toml, "name = \"rings-gen-{seed}-{agents}x{steps}\"");
    let _ = writeln!(
        toml,
        "description = \"{n_rings} counter-rotating rings round a depot (benches/common/rings.rs, seed {seed})\""
    );
    let horizon = DT * steps as f64;
    let _ = writeln!(toml, "[time]\nhorizon = {horizon}\nsteps = {steps}");
    let _ = writeln!(toml, "[motion]\nvmax = {VMAX}");
    let _ = writeln!(toml, "[sensing]\nobservation_radius = {}", rings.radius_obs);
    write_world(&mut toml, &mut rng, &rings, &planted);
    for (i, tr) in planted.iter().enumerate() {
        let (s, g) = (tr[0], tr[steps]);
        let _ = writeln!(
            toml,
            "[[agents]]\nname = \"r{i}\"\nstart = [{}, {}]\ngoal = [{}, {}]",
            s.x, s.y, g.x, g.y
        );
    }
    write_meetings(&mut toml, &mut rng, &rings, &planted);
    write_cameras(&mut toml, &mut rng, &rings, horizon);
    RingCase { toml, planted }
}

/// The rings, the depot and the agents: 2 rings (3 from 6 agents, half the time), each turning
/// against its neighbours at its own speed, the agents shared unevenly with random phases.
fn draw_rings(rng: &mut ChaCha8Rng, agents: usize) -> Rings {
    let n_rings = if agents >= 6 && rng.random_bool(0.5) {
        3
    } else {
        2
    };
    let gap: f64 = rng.random_range(1.5..2.6);
    let radius_obs = gap + rng.random_range(0.9..1.6);
    let depot_r: f64 = rng.random_range(1.6..3.0);
    let inner: f64 = depot_r + rng.random_range(2.0..3.5);
    let radii: Vec<f64> = (0..n_rings).map(|k| inner + k as f64 * gap).collect();
    let half = radii[n_rings - 1] + 3.0;
    // agents per ring: uneven shares, at least one each
    let mut per_ring = vec![1usize; n_rings];
    for _ in n_rings..agents {
        per_ring[rng.random_range(0..n_rings)] += 1;
    }
    let speeds: Vec<f64> = (0..n_rings).map(|_| rng.random_range(0.45..0.8)).collect();
    let mut fleet = Vec::new();
    for (k, &m) in per_ring.iter().enumerate() {
        let sign = if k % 2 == 0 { 1.0 } else { -1.0 };
        let omega = sign * speeds[k] * VMAX / radii[k];
        let offset: f64 = rng.random_range(0.0..TAU);
        for i in 0..m {
            let jitter: f64 = rng.random_range(-0.3..0.3);
            fleet.push(Agent {
                ring: k,
                theta0: offset + (i as f64 + jitter) * TAU / m as f64,
                omega,
            });
        }
    }
    Rings {
        radii,
        centre: Vec3::new(half, half, 0.0),
        depot_r,
        radius_obs,
        fleet,
    }
}

/// `[world]`: the square boundary, posts off every planted path, and the forbidden depot.
fn write_world(toml: &mut String, rng: &mut ChaCha8Rng, rings: &Rings, planted: &[Vec<Vec3>]) {
    let (centre, depot_r) = (rings.centre, rings.depot_r);
    let w = 2.0 * centre.x;
    let _ = writeln!(
        toml,
        "[world]\nboundary = [[0.0, 0.0], [{w}, 0.0], [{w}, {w}], [0.0, {w}]]"
    );
    // posts off every planted path by at least a metre
    for p in 0..rng.random_range(0..6) {
        let c = Vec3::new(
            rng.random_range(1.0..w - 1.0),
            rng.random_range(1.0..w - 1.0),
            0.0,
        );
        let clear = planted.iter().flatten().all(|x| (x - c).norm() > 1.5)
            && (c - centre).norm() > depot_r + 1.0;
        if clear {
            let _ = writeln!(
                toml,
                "[[world.obstacles]]\nname = \"post{p}\"\nbox = {{ min = [{}, {}], max = [{}, {}] }}",
                c.x - 0.3,
                c.y - 0.3,
                c.x + 0.3,
                c.y + 0.3
            );
        }
    }
    let sides = rng.random_range(5..9);
    let rot: f64 = rng.random_range(0.0..TAU);
    let depot: Vec<String> = (0..sides)
        .map(|i| {
            let th = rot + i as f64 * TAU / sides as f64;
            format!(
                "[{}, {}]",
                centre.x + depot_r * th.cos(),
                centre.y + depot_r * th.sin()
            )
        })
        .collect();
    let _ = writeln!(
        toml,
        "[[world.forbidden]]\nname = \"depot\"\npolygon = [{}]",
        depot.join(", ")
    );
}

/// A meeting at every step where two agents of adjacent rings are closest, within range, its
/// window 0-2 steps either side.
fn write_meetings(toml: &mut String, rng: &mut ChaCha8Rng, rings: &Rings, planted: &[Vec<Vec3>]) {
    let (fleet, steps) = (&rings.fleet, planted[0].len() - 1);
    for a in 0..fleet.len() {
        for b in a + 1..fleet.len() {
            if fleet[a].ring.abs_diff(fleet[b].ring) != 1 {
                continue;
            }
            let d = |j: usize| (planted[a][j] - planted[b][j]).norm();
            for j in 1..steps {
                if d(j) <= d(j - 1) && d(j) < d(j + 1) && d(j) < rings.radius_obs - 0.2 {
                    let (lo, hi) = (rng.random_range(0..3usize), rng.random_range(0..3usize));
                    let t0 = (j.saturating_sub(lo)).max(1) as f64 * DT;
                    let t1 = (j + hi).min(steps - 1) as f64 * DT;
                    let _ = writeln!(
                        toml,
                        "[[schedule]]\nagents = [\"r{a}\", \"r{b}\"]\nwindow = [{t0}, {t1}]"
                    );
                }
            }
        }
    }
}

/// Cameras on every agent every few seconds (the inner ring's more often: it passes nearest
/// the depot), each 0.3 m off the planted point, for a second.
fn write_cameras(toml: &mut String, rng: &mut ChaCha8Rng, rings: &Rings, horizon: f64) {
    for (i, a) in rings.fleet.iter().enumerate() {
        let every: f64 = if a.ring == 0 {
            rng.random_range(3.0..6.0)
        } else {
            rng.random_range(4.0..8.0)
        };
        let mut t: f64 = rng.random_range(1.0..every);
        while t < horizon - 1.0 {
            let j = (t / DT).round() as usize;
            let p = rings.at(a, j as f64 * DT);
            let _ = writeln!(
                toml,
                "[[sensors]]\nposition = [{}, {}]\nradius = 1.5\nwindow = [{}, {}]\nagents = [\"r{i}\"]",
                p.x + 0.3,
                p.y,
                j as f64 * DT - 0.5,
                j as f64 * DT + 0.5
            );
            t += every;
        }
    }
}
