//! The grid schedule planner over layouts of different structure and sizes (issue 25):
//! crossings, corridors with doors, rooms, many zones, sensors; every case seeded, with the SAT
//! search's statistics and process CPU time beside wall time.
//!
//! `cargo bench --bench schedule` runs every layout at 16 x 16 / 6, 20 x 20 / 8, 24 x 24 / 8 and
//! 32 x 32 / 10 robots, three seeds each, 120 s per case. Environment:
//! - `COPLAN_SCHEDULE_LAYOUTS=crossing,rooms` picks layouts;
//! - `COPLAN_SCHEDULE_SIZES=20x8,24x8` picks sizes (side x robots);
//! - `COPLAN_SCHEDULE_SEEDS=5` seeds per case (0..5), `COPLAN_SCHEDULE_FIRST_SEED=3` from 3 on
//!   (held-out seeds);
//! - `COPLAN_SCHEDULE_LIMIT=60` seconds per case (the planner's `time_limit`);
//! - `COPLAN_SCHEDULE_TOML=layout,side,robots,seed` prints that scenario and exits;
//! - `COPLAN_SCHEDULE_NO_REPAIR=1` turns the local repair off (`PlannerOptions::local_repair`).
//!
//! Every found schedule is re-checked by the continuous verifier (its trajectories and
//! schedule), so a "found" here is a secure plan, not only a SAT model.

#[path = "common/cpu.rs"]
#[allow(dead_code)] // each includer uses its part
mod cpu;
use cpu::cpu_seconds;

use coplan::schedule::{plan_schedule, PlannerOptions, ScheduleOutcome, SearchStatistics};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::collections::HashSet;
use std::fmt::Write as _;
use std::time::Instant;

/// The layouts: how the grid between the robots' start row and goal row is filled.
const LAYOUTS: [&str; 5] = ["crossing", "corridors", "rooms", "many-zones", "sensors"];

/// The scenario builder: cells taken so far and the TOML text.
struct Layout {
    n: usize,
    taken: HashSet<(usize, usize)>,
    toml: String,
    rng: ChaCha8Rng,
}

impl Layout {
    fn new(name: &str, n: usize, robots: usize, seed: u64) -> Self {
        let ticks = 2 * n;
        let mut toml = format!(
            "name = \"{name}-{n}x{robots}-{seed}\"\n[time]\nhorizon = {}\nsteps = {}\n[motion]\nvmax = 0.5\n[sensing]\nobservation_radius = 1.0\n[grid]\ncell = 1.0\n[world]\nboundary = [[0,0],[{n},0],[{n},{n}],[0,{n}]]\n",
            2.0 * ticks as f64,
            4 * ticks
        );
        let mut taken = HashSet::new();
        // robots cross: from the bottom row to the top row, mirrored in x
        for r in 0..robots {
            let x = (r * n) / robots;
            let gx = n - 1 - x;
            taken.insert((x, 0));
            taken.insert((gx, n - 1));
            let _ = write!(
                toml,
                "[[agents]]\nname = \"r{r}\"\nstart = [{}, 0.5]\ngoal = [{}, {}]\n",
                x as f64 + 0.5,
                gx as f64 + 0.5,
                n as f64 - 0.5
            );
        }
        Self {
            n,
            taken,
            toml,
            rng: ChaCha8Rng::seed_from_u64(seed),
        }
    }

    /// A free cell in rows `rows` (never the start or goal rows).
    fn free_cell(&mut self, rows: std::ops::Range<usize>) -> (usize, usize) {
        loop {
            let c = (
                self.rng.random_range(0..self.n),
                self.rng.random_range(rows.clone()),
            );
            if self.taken.insert(c) {
                return c;
            }
        }
    }

    fn obstacle_box(&mut self, name: &str, (x0, y0): (usize, usize), (x1, y1): (usize, usize)) {
        for x in x0..x1 {
            for y in y0..y1 {
                self.taken.insert((x, y));
            }
        }
        let _ = write!(
            self.toml,
            "[[world.obstacles]]\nname = \"{name}\"\nbox = {{ min = [{x0}, {y0}], max = [{x1}, {y1}] }}\n"
        );
    }

    /// A small box zone inside cell `(x, y)`.
    fn zone_in_cell(&mut self, name: &str, (x, y): (usize, usize)) {
        let (x, y) = (x as f64, y as f64);
        let _ = write!(
            self.toml,
            "[[world.forbidden]]\nname = \"{name}\"\nbox = {{ min = [{}, {}], max = [{}, {}] }}\n",
            x + 0.3,
            y + 0.3,
            x + 0.7,
            y + 0.7
        );
    }

    fn zone_point(&mut self, name: &str, (x, y): (usize, usize)) {
        let _ = write!(
            self.toml,
            "[[world.forbidden]]\nname = \"{name}\"\npoint = [{}, {}]\n",
            x as f64 + 0.5,
            y as f64 + 0.5
        );
    }

    /// A wall with `doors` one-cell gaps along row `at` (`across`: from x = `span.0` to
    /// `span.1`) or along column `at` (from y = `span.0` to `span.1`).
    fn wall(&mut self, name: &str, across: bool, at: usize, span: (usize, usize), doors: usize) {
        let (a, b) = span;
        let mut gaps: Vec<usize> = (0..doors).map(|_| self.rng.random_range(a..b)).collect();
        gaps.sort_unstable();
        gaps.dedup();
        let mut from = a;
        for (i, &gap) in gaps.iter().chain(std::iter::once(&b)).enumerate() {
            if gap > from {
                let (lo, hi) = if across {
                    ((from, at), (gap, at + 1))
                } else {
                    ((at, from), (at + 1, gap))
                };
                self.obstacle_box(&format!("{name}{i}"), lo, hi);
            }
            from = gap + 1;
        }
    }
}

/// The scenario of one layout, size and seed (TOML).
fn layout_toml(layout: &str, n: usize, robots: usize, seed: u64) -> String {
    let mut l = Layout::new(layout, n, robots, seed);
    let middle = n / 4..(3 * n) / 4;
    match layout {
        "crossing" => {
            for o in 0..(5 * n) / 4 {
                let c = l.free_cell(2..n - 2);
                l.obstacle_box(&format!("o{o}"), c, (c.0 + 1, c.1 + 1));
            }
            for z in 0..n / 6 {
                let c = l.free_cell(middle.clone());
                l.zone_in_cell(&format!("z{z}"), c);
            }
        }
        "corridors" => {
            let (w1, w2) = (n / 3, (2 * n) / 3);
            l.wall("wa", true, w1, (0, n), 3);
            l.wall("wb", true, w2, (0, n), 3);
            for z in 0..n / 6 {
                // beside a wall, where the corridors are
                let y = if z % 2 == 0 { w1 + 1 } else { w2 - 1 };
                let c = l.free_cell(y..y + 1);
                l.zone_point(&format!("z{z}"), c);
            }
        }
        "rooms" => {
            let (a, b) = (n / 3, (2 * n) / 3);
            for (i, y) in [a, b].into_iter().enumerate() {
                for (j, span) in [(0, a), (a + 1, b), (b + 1, n)].into_iter().enumerate() {
                    l.wall(&format!("h{i}{j}-"), true, y, span, 1);
                }
            }
            for (i, x) in [a, b].into_iter().enumerate() {
                for (j, span) in [(1, a), (a + 1, b), (b + 1, n - 1)].into_iter().enumerate() {
                    l.wall(&format!("v{i}{j}-"), false, x, span, 1);
                }
            }
            // a zone at the centre of each room of the middle row
            for (z, x) in [a / 2, (a + b) / 2, (b + n) / 2].into_iter().enumerate() {
                let c = (x, (a + b) / 2);
                if l.taken.insert(c) {
                    l.zone_in_cell(&format!("z{z}"), c);
                }
            }
        }
        "many-zones" => {
            for z in 0..n / 2 {
                let c = l.free_cell(middle.clone());
                l.zone_point(&format!("z{z}"), c);
            }
        }
        "sensors" => {
            for o in 0..n / 2 {
                let c = l.free_cell(2..n - 2);
                l.obstacle_box(&format!("o{o}"), c, (c.0 + 1, c.1 + 1));
            }
            for z in 0..n / 6 {
                let c = l.free_cell(middle.clone());
                l.zone_in_cell(&format!("z{z}"), c);
            }
            for _ in 0..3 {
                let (x, y) = l.free_cell(middle.clone());
                let horizon = 4.0 * n as f64;
                let _ = write!(
                    l.toml,
                    "[[sensors]]\nposition = [{}, {}]\nradius = 1.5\nwindow = [0.0, {horizon}]\n",
                    x as f64 + 0.5,
                    y as f64 + 0.5
                );
            }
        }
        other => panic!("unknown layout {other}"),
    }
    l.toml
}

/// What one case did.
struct Row {
    verdict: String,
    wall: f64,
    cpu: f64,
    stats: SearchStatistics,
}

fn run_case(layout: &str, n: usize, robots: usize, seed: u64, limit: f64) -> Row {
    let text = layout_toml(layout, n, robots, seed);
    let s = coplan::scenario::Scenario::from_str(&text, "layout.toml", false)
        .unwrap_or_else(|e| panic!("{layout} {n}x{robots} seed {seed}: {e}"));
    let options = PlannerOptions {
        time_limit: Some(limit),
        local_repair: std::env::var_os("COPLAN_SCHEDULE_NO_REPAIR").is_none(),
        ..Default::default()
    };
    let (t, c) = (Instant::now(), cpu_seconds());
    let out = plan_schedule(&s, &options);
    let (wall, cpu) = (t.elapsed().as_secs_f64(), cpu_seconds() - c);
    let (verdict, stats) = match out {
        Err(e) => (format!("error: {e}"), SearchStatistics::default()),
        Ok(ScheduleOutcome::Found(p)) => {
            let mut with = s.clone();
            coplan::schedule::apply(&mut with, &p);
            let text = serde_json::to_string(&coplan::schedule::schedule_json(&s, &p)).unwrap();
            let loaded = coplan::plan::PlanFile::parse(&text, "schedule.json", &with)
                .expect("the planner's own schedule file reads back");
            let secure = coplan::verify::audit(&with, &loaded, 1e-9).secure();
            let v = if secure { "found" } else { "FOUND-ATTACKABLE" };
            (
                format!("{v} at {} ({} refuted)", p.arrival, p.infeasible.len()),
                p.statistics,
            )
        }
        Ok(ScheduleOutcome::Infeasible(i)) => (
            format!("none ({} arrivals refuted)", i.infeasible.len()),
            i.statistics,
        ),
        Ok(ScheduleOutcome::Stopped(st)) => (
            format!("stopped ({} refuted)", st.infeasible.len()),
            st.statistics,
        ),
    };
    Row {
        verdict,
        wall,
        cpu,
        stats,
    }
}

fn list_env(name: &str) -> Option<Vec<String>> {
    std::env::var(name)
        .ok()
        .map(|v| v.split(',').map(|s| s.trim().to_string()).collect())
}

fn main() {
    if let Some(v) = list_env("COPLAN_SCHEDULE_TOML") {
        let n: usize = v[1].parse().expect("side");
        let r: usize = v[2].parse().expect("robots");
        let seed: u64 = v[3].parse().expect("seed");
        print!("{}", layout_toml(&v[0], n, r, seed));
        return;
    }
    let layouts = list_env("COPLAN_SCHEDULE_LAYOUTS")
        .unwrap_or_else(|| LAYOUTS.iter().map(|s| s.to_string()).collect());
    let sizes: Vec<(usize, usize)> = list_env("COPLAN_SCHEDULE_SIZES")
        .map(|v| {
            v.iter()
                .map(|s| {
                    let (a, b) = s.split_once('x').expect("SIDExROBOTS");
                    (a.parse().expect("side"), b.parse().expect("robots"))
                })
                .collect()
        })
        .unwrap_or_else(|| vec![(16, 6), (20, 8), (24, 8), (32, 10)]);
    let seeds: u64 = std::env::var("COPLAN_SCHEDULE_SEEDS")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(3);
    let first: u64 = std::env::var("COPLAN_SCHEDULE_FIRST_SEED")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(0);
    let limit: f64 = std::env::var("COPLAN_SCHEDULE_LIMIT")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(120.0);
    println!("layout      size   seed  verdict                 wall s   cpu s  calls rounds repairs (unsat)  conflicts  hardest s  clauses  cut clauses");
    for &(n, robots) in &sizes {
        for layout in &layouts {
            let mut cpu = Vec::new();
            for seed in first..first + seeds {
                let r = run_case(layout, n, robots, seed, limit);
                println!(
                    "{layout:<11} {n}x{robots:<3} {seed:>4}  {:<22} {:>7.2} {:>7.2} {:>6} {:>6} {:>7} {:>7} {:>10} {:>10.2} {:>8} {:>12}",
                    r.verdict,
                    r.wall,
                    r.cpu,
                    r.stats.sat_calls,
                    r.stats.cut_rounds,
                    r.stats.repair_calls,
                    format!("({})", r.stats.repair_failures),
                    r.stats.conflicts,
                    r.stats.hardest_call,
                    r.stats.clauses,
                    r.stats.cut_clauses
                );
                cpu.push(r.cpu);
            }
            cpu.sort_by(f64::total_cmp);
            println!(
                "{layout:<11} {n}x{robots:<3}   median CPU {:.2} s, max {:.2} s",
                cpu[cpu.len() / 2],
                cpu[cpu.len() - 1]
            );
        }
    }
}
