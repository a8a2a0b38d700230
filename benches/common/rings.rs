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

/// The ring fleet of `seed` with `agents` agents and `steps` steps (dt 0.5 s, vmax 1 m/s).
pub fn ring_case(seed: u64, agents: usize, steps: usize) -> RingCase {
    let mut rng = ChaCha8Rng::seed_from_u64(seed ^ 0x5249_4e47);
    let (dt, vmax) = (0.5, 1.0);
    let horizon = dt * steps as f64;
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
    let centre = Vec3::new(half, half, 0.0);
    // agents per ring: uneven shares, at least one each
    let mut per_ring = vec![1usize; n_rings];
    for _ in n_rings..agents {
        per_ring[rng.random_range(0..n_rings)] += 1;
    }
    struct Agent {
        ring: usize,
        theta0: f64,
        omega: f64,
    }
    let speeds: Vec<f64> = (0..n_rings).map(|_| rng.random_range(0.45..0.8)).collect();
    let mut fleet = Vec::new();
    for (k, &m) in per_ring.iter().enumerate() {
        let sign = if k % 2 == 0 { 1.0 } else { -1.0 };
        let omega = sign * speeds[k] * vmax / radii[k];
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
    let at = |a: &Agent, t: f64| {
        let th = a.theta0 + a.omega * t;
        centre + radii[a.ring] * Vec3::new(th.cos(), th.sin(), 0.0)
    };
    let planted: Vec<Vec<Vec3>> = fleet
        .iter()
        .map(|a| (0..=steps).map(|j| at(a, j as f64 * dt)).collect())
        .collect();
    let mut toml = String::new();
    let _ = writeln!(toml, "name = \"rings-gen-{seed}-{agents}x{steps}\"");
    let _ = writeln!(
        toml,
        "description = \"{n_rings} counter-rotating rings round a depot (benches/common/rings.rs, seed {seed})\""
    );
    let _ = writeln!(toml, "[time]\nhorizon = {horizon}\nsteps = {steps}");
    let _ = writeln!(toml, "[motion]\nvmax = {vmax}");
    let _ = writeln!(toml, "[sensing]\nobservation_radius = {radius_obs}");
    let w = 2.0 * half;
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
    for (i, tr) in planted.iter().enumerate() {
        let (s, g) = (tr[0], tr[steps]);
        let _ = writeln!(
            toml,
            "[[agents]]\nname = \"r{i}\"\nstart = [{}, {}]\ngoal = [{}, {}]",
            s.x, s.y, g.x, g.y
        );
    }
    // a meeting at every step where two agents of adjacent rings are closest, within range
    for a in 0..fleet.len() {
        for b in a + 1..fleet.len() {
            if fleet[a].ring.abs_diff(fleet[b].ring) != 1 {
                continue;
            }
            let d = |j: usize| (planted[a][j] - planted[b][j]).norm();
            for j in 1..steps {
                if d(j) <= d(j - 1) && d(j) < d(j + 1) && d(j) < radius_obs - 0.2 {
                    let (lo, hi) = (rng.random_range(0..3usize), rng.random_range(0..3usize));
                    let t0 = (j.saturating_sub(lo)).max(1) as f64 * dt;
                    let t1 = (j + hi).min(steps - 1) as f64 * dt;
                    let _ = writeln!(
                        toml,
                        "[[schedule]]\nagents = [\"r{a}\", \"r{b}\"]\nwindow = [{t0}, {t1}]"
                    );
                }
            }
        }
    }
    // cameras on every agent every few seconds (the inner ring's more often: it passes nearest
    // the depot)
    for (i, a) in fleet.iter().enumerate() {
        let every: f64 = if a.ring == 0 {
            rng.random_range(3.0..6.0)
        } else {
            rng.random_range(4.0..8.0)
        };
        let mut t: f64 = rng.random_range(1.0..every);
        while t < horizon - 1.0 {
            let j = (t / dt).round() as usize;
            let p = at(a, j as f64 * dt);
            let _ = writeln!(
                toml,
                "[[sensors]]\nposition = [{}, {}]\nradius = 1.5\nwindow = [{}, {}]\nagents = [\"r{i}\"]",
                p.x + 0.3,
                p.y,
                j as f64 * dt - 0.5,
                j as f64 * dt + 0.5
            );
            t += every;
        }
    }
    RingCase { toml, planted }
}
