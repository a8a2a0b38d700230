//! `cargo bench --bench coplan_bench`: the timings of BENCHMARKS.md (medians of repeated runs;
//! never asserted in tests).

use coplan::geometry::{focal::min_focal_sum, ConvexPolygon, ReachabilityEllipse, Vec3, Zone};
use coplan::reachability::{point::point_residual, polygon::polygon_residuals};
use std::hint::black_box;
use std::time::Instant;

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

/// Nanoseconds per call of `f`, median over 15 batches.
fn per_call(n: usize, mut f: impl FnMut(usize)) -> f64 {
    let mut samples = Vec::new();
    for _ in 0..15 {
        let t = Instant::now();
        for i in 0..n {
            f(i);
        }
        samples.push(t.elapsed().as_secs_f64() * 1e9 / n as f64);
    }
    median(samples)
}

fn main() {
    // `COPLAN_BENCH_ONLY=iteration` runs the time-per-iteration table alone
    if std::env::var("COPLAN_BENCH_ONLY").is_ok_and(|v| v == "iteration") {
        iteration_scaling();
        return;
    }
    // `COPLAN_BENCH_ONLY=grid cargo bench --bench coplan_bench` runs the grid planner part alone
    if std::env::var("COPLAN_BENCH_ONLY").is_ok_and(|v| v == "grid") {
        grid_planner();
        return;
    }
    // random-ish inputs, fixed
    let inputs: Vec<(ReachabilityEllipse, Vec3)> = (0..1024)
        .map(|i| {
            let f = i as f64;
            let x1 = Vec3::new((f * 0.37).sin() * 2.0, (f * 0.91).cos() * 2.0, 0.0);
            let x2 = Vec3::new((f * 0.53).cos() * 2.0 + 1.0, (f * 0.17).sin() * 2.0, 0.0);
            let a = 0.5 * (x2 - x1).norm() * 1.3 + 0.2;
            let e = ReachabilityEllipse::new(x1, x2, a).with_jacobian_dim(2);
            let q = e.centre + Vec3::new((f * 1.3).sin() * a * 0.8, (f * 0.7).cos() * a * 0.5, 0.0);
            (e, q)
        })
        .collect();
    let proj = per_call(200_000, |i| {
        let (e, q) = &inputs[i % inputs.len()];
        let p = e.project(q);
        black_box(e.projection_jacobian(&p, q));
    });
    let proj_only = per_call(200_000, |i| {
        let (e, q) = &inputs[i % inputs.len()];
        black_box(e.project(q));
    });
    println!("2-D point projection alone:                   {proj_only:8.1} ns/call");
    let point = per_call(200_000, |i| {
        let (e, q) = &inputs[i % inputs.len()];
        black_box(point_residual(e, q));
    });
    let octagon: Vec<[f64; 2]> = (0..8)
        .map(|k| {
            let t = k as f64 * std::f64::consts::TAU / 8.0;
            [0.8 * t.cos() + 0.5, 0.8 * t.sin() + 0.3]
        })
        .collect();
    let poly = ConvexPolygon::new(&octagon).unwrap();
    let zone = Zone::Polygon(poly.clone());
    let paper = per_call(50_000, |i| {
        let (e, _) = &inputs[i % inputs.len()];
        black_box(polygon_residuals(e, &poly));
    });
    let focal = per_call(200_000, |i| {
        let (e, _) = &inputs[i % inputs.len()];
        black_box(min_focal_sum(&zone, &e.x1, &e.x2));
    });
    println!("2-D point projection + Jacobian (planar):     {proj:8.1} ns/call");
    println!("2-D point constraint (31) value + Jacobian:   {point:8.1} ns/call");
    println!("8-edge polygon, paper maps value + Jacobian:  {paper:8.1} ns/call");
    println!("8-edge polygon, focal value + gradient:       {focal:8.1} ns/call");
    if std::env::var("COPLAN_BENCH_ONLY").is_ok_and(|v| v == "geometry") {
        return;
    }

    // the whole pipeline on the paper scenario (in-process; the CLI adds process start-up)
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("scenarios/paper.toml");
    let s = coplan::scenario::Scenario::from_file(&path).unwrap();
    for (label, formulation) in [
        ("focal", coplan::scenario::Formulation::Focal),
        ("paper", coplan::scenario::Formulation::Paper),
    ] {
        let mut settings = coplan::solve::Settings::for_scenario(&s);
        settings.admm.formulation = formulation;
        // without the refinement too: what it costs and what it gains
        settings.refine = false;
        let sol = coplan::pipeline::optimize(&s, &settings, None, |_| {}).unwrap();
        let t = Instant::now();
        for _ in 0..5 {
            black_box(coplan::pipeline::optimize(&s, &settings, None, |_| {}).unwrap());
        }
        println!(
            "paper scenario, {label} formulation, ADMM alone: {:8.1} ms, objective {:.3}",
            t.elapsed().as_secs_f64() * 1e3 / 5.0,
            sol.objective
        );
        settings.refine = true;
        let mut times = Vec::new();
        let mut iters = 0;
        for _ in 0..7 {
            let t = Instant::now();
            let sol = coplan::pipeline::optimize(&s, &settings, None, |_| {}).unwrap();
            let (_file, report) = coplan::pipeline::plan_file(&s, &sol, &settings, 1e-4);
            black_box(report.secure());
            iters = sol.admm_iterations();
            times.push(t.elapsed().as_secs_f64() * 1e3);
        }
        let m = median(times);
        let obj = coplan::pipeline::optimize(&s, &settings, None, |_| {})
            .unwrap()
            .objective;
        println!("paper scenario, {label} formulation, plan + audit: {m:8.1} ms ({iters} iterations, {:.3} ms/iteration), objective {obj:.3}", m / iters as f64);
    }

    // the ten-agent scenario (10 agents, 80 steps, 3 forbidden zones, exploration)
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("scenarios/ten_agents.toml");
    let s = coplan::scenario::Scenario::from_file(&path).unwrap();
    let settings = coplan::solve::Settings::for_scenario(&s);
    let mut times = Vec::new();
    let mut iters = 0;
    for _ in 0..5 {
        let t = Instant::now();
        let sol = coplan::pipeline::optimize(&s, &settings, None, |_| {}).unwrap();
        black_box(coplan::pipeline::plan_file(&s, &sol, &settings, 1e-4));
        iters = sol.admm_iterations();
        times.push(t.elapsed().as_secs_f64() * 1e3);
    }
    println!(
        "ten-agent scenario, plan + audit: {:8.1} ms ({iters} iterations)",
        median(times)
    );

    // `COPLAN_BENCH_ONLY=pipelines` stops here
    if std::env::var("COPLAN_BENCH_ONLY").is_ok_and(|v| v == "pipelines") {
        return;
    }

    iteration_scaling();

    // the verifier: the paper plan, and a 50-agent / 400-step plan with 5 zones and 10 obstacles
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("scenarios/paper.toml");
    let s = coplan::scenario::Scenario::from_file(&path).unwrap();
    let settings = coplan::solve::Settings::for_scenario(&s);
    let sol = coplan::pipeline::optimize(&s, &settings, None, |_| {}).unwrap();
    let (file, _) = coplan::pipeline::plan_file(&s, &sol, &settings, 1e-4);
    let text = file.to_json();
    let v = per_call(20, |_| {
        let loaded = coplan::plan::PlanFile::parse(&text, "plan.json", &s).unwrap();
        black_box(coplan::verify::audit(&s, &loaded, 1e-4));
    });
    println!(
        "\nverify paper plan (parse + three models): {:8.3} ms",
        v / 1e6
    );
    let big = big_verifier_case();
    let v = per_call(3, |_| {
        let loaded = coplan::plan::PlanFile::parse(&big.1, "plan.json", &big.0).unwrap();
        black_box(coplan::verify::audit(&big.0, &loaded, 1e-4));
    });
    println!(
        "verify 50 agents x 400 steps, 5 zones, 10 obstacles: {:8.1} ms",
        v / 1e6
    );

    grid_planner();
}

/// `agents` agents sweeping northwards, neighbours meeting at mid-horizon, three forbidden
/// squares between columns, exploration objective.
fn generated(agents: usize, steps: usize) -> coplan::scenario::Scenario {
    let width = 2.0 * agents as f64;
    let horizon = steps as f64 * 0.5;
    let height = 10.0;
    let mut t = format!(
        "name = \"gen\"\n[time]\nhorizon = {horizon}\nsteps = {steps}\n[motion]\nvmax = 0.5\n[world]\nboundary = [[0,0],[{width},0],[{width},{height}],[0,{height}]]\n"
    );
    for k in 0..3 {
        let x = 2.0 * ((k * agents) / 3) as f64 + 2.0;
        let y = 2.5 + 2.5 * k as f64;
        t += &format!("[[world.forbidden]]\nname = \"z{k}\"\npolygon = [[{x},{y}],[{},{y}],[{},{}],[{x},{}]]\n", x + 0.4, x + 0.4, y + 0.4, y + 0.4);
    }
    for i in 0..agents {
        let x = 1.0 + 2.0 * i as f64;
        t += &format!("[[agents]]\nname = \"a{i}\"\nstart = [{x}, 0.5]\ngoal = [{x}, 9.5]\n");
    }
    for i in 0..agents.saturating_sub(1) {
        t += &format!(
            "[[schedule]]\nagents = [\"a{i}\", \"a{}\"]\nwindow = [{}, {}]\n",
            i + 1,
            horizon / 2.0 - 1.0,
            horizon / 2.0
        );
    }
    coplan::scenario::Scenario::from_str(&t, "generated.toml", false).unwrap()
}

/// A 50-agent, 400-step scenario with 5 forbidden zones and 10 obstacles, and a plan for it:
/// agents go straight north in lanes, neighbours meet every 20 s (the plan is not optimized:
/// the verifier's cost does not depend on it).
fn big_verifier_case() -> (coplan::scenario::Scenario, String) {
    let agents = 50;
    let steps = 400;
    let width = 2.0 * agents as f64;
    let mut t = format!("name = \"big\"\n[time]\nhorizon = 200.0\nsteps = {steps}\n[motion]\nvmax = 0.5\n[sensing]\nobservation_radius = 2.5\n[world]\nboundary = [[0,0],[{width},0],[{width},60],[0,60]]\n");
    for k in 0..10 {
        let x = 2.0 + 10.0 * k as f64;
        t += &format!(
            "[[world.obstacles]]\nname = \"o{k}\"\npolygon = [[{x},20],[{},20],[{},21],[{x},21]]\n",
            x + 1.0,
            x + 1.0
        );
    }
    for k in 0..5 {
        let x = 5.0 + 20.0 * k as f64;
        t += &format!(
            "[[world.forbidden]]\nname = \"z{k}\"\npolygon = [[{x},40],[{},40],[{},41],[{x},41]]\n",
            x + 1.0,
            x + 1.0
        );
    }
    for i in 0..agents {
        let x = 1.0 + 2.0 * i as f64;
        t += &format!("[[agents]]\nname = \"a{i}\"\nstart = [{x}, 1]\ngoal = [{x}, 59]\n");
    }
    let mut obs = Vec::new();
    for round in 1..10 {
        let time = 20.0 * round as f64;
        for i in (round % 2..agents - 1).step_by(2) {
            t += &format!(
                "[[schedule]]\nagents = [\"a{i}\", \"a{}\"]\nwindow = [{time}, {time}]\n",
                i + 1
            );
            obs.push(serde_json::json!({"agent": format!("a{i}"), "by": format!("a{}", i + 1), "step": (time / 0.5) as usize}));
            obs.push(serde_json::json!({"agent": format!("a{}", i + 1), "by": format!("a{i}"), "step": (time / 0.5) as usize}));
        }
    }
    let s = coplan::scenario::Scenario::from_str(&t, "big.toml", false).unwrap();
    let trajectories: Vec<serde_json::Value> = (0..agents)
        .map(|i| {
            let x = 1.0 + 2.0 * i as f64;
            serde_json::json!({"name": format!("a{i}"), "trajectory": (0..=steps).map(|j| vec![x, 1.0 + 58.0 * j as f64 / steps as f64]).collect::<Vec<_>>()})
        })
        .collect();
    let plan = serde_json::json!({"format": "coplan-plan/1", "scenario": "big", "dt": 0.5, "agents": trajectories, "observations": obs});
    (s, plan.to_string())
}

/// A square grid world of `size` 1-m cells: robots start along the bottom edge and cross to the
/// top, single-cell obstacles and protected (forbidden) cells scattered by a fixed rule.
fn grid_case(
    size: usize,
    robots: usize,
    zones: usize,
    obstacles: usize,
    ticks: usize,
) -> coplan::scenario::Scenario {
    let n = size as f64;
    let horizon = 2.0 * ticks as f64;
    let mut t = format!("name = \"grid{size}\"\n[time]\nhorizon = {horizon}\nsteps = {}\n[motion]\nvmax = 0.5\n[sensing]\nobservation_radius = 1.0\n[world]\nboundary = [[0,0],[{n},0],[{n},{n}],[0,{n}]]\n", ticks * 4);
    let mut taken = std::collections::HashSet::new();
    let mut pick = |seed: usize| {
        let mut k = seed;
        loop {
            let (x, y) = ((k * 7 + 3) % size, (k * 5 + 2) % (size - 2) + 1);
            if taken.insert((x, y)) {
                return (x, y);
            }
            k += 1;
        }
    };
    for o in 0..obstacles {
        let (x, y) = pick(o * 3 + 1);
        t += &format!(
            "[[world.obstacles]]\nname = \"o{o}\"\nbox = {{ min = [{x}, {y}], max = [{}, {}] }}\n",
            x + 1,
            y + 1
        );
    }
    for z in 0..zones {
        let (x, y) = pick(z * 11 + 5);
        t += &format!(
            "[[world.forbidden]]\nname = \"z{z}\"\nbox = {{ min = [{}, {}], max = [{}, {}] }}\n",
            x as f64 + 0.3,
            y as f64 + 0.3,
            x as f64 + 0.7,
            y as f64 + 0.7
        );
    }
    for r in 0..robots {
        let x = (r * size) / robots;
        t += &format!(
            "[[agents]]\nname = \"r{r}\"\nstart = [{}, 0.5]\ngoal = [{}, {}]\n",
            x as f64 + 0.5,
            (size - 1 - x) as f64 + 0.5,
            n - 0.5
        );
    }
    coplan::scenario::Scenario::from_str(&t, "grid.toml", false).unwrap()
}

/// The grid schedule planner on generated grid worlds (median of 3).
fn grid_planner() {
    println!("\ngrid planner (median of 3)");
    for (label, size, robots, zones, obstacles, ticks) in [
        (
            "8x8, 2 robots, 5 obstacles, 2 protected cells",
            8usize,
            2usize,
            2usize,
            5usize,
            20usize,
        ),
        ("8x8, 3 robots, 2 zones", 8, 3, 2, 0, 20),
        (
            "16x16, 6 robots, 3 zones, 20 obstacle cells",
            16,
            6,
            3,
            20,
            32,
        ),
        ("16x16, 8 robots, 3 zones, 20 obstacles", 16, 8, 3, 20, 32),
        ("20x20, 6 robots, 3 zones, 25 obstacles", 20, 6, 3, 25, 40),
        ("20x20, 8 robots, 3 zones, 25 obstacles", 20, 8, 3, 25, 40),
        ("24x24, 6 robots, 4 zones, 30 obstacles", 24, 6, 4, 30, 48),
        ("24x24, 8 robots, 4 zones, 30 obstacles", 24, 8, 4, 30, 48),
        ("32x32, 6 robots, 4 zones, 40 obstacles", 32, 6, 4, 40, 64),
        ("32x32, 10 robots, 5 zones, 40 obstacles", 32, 10, 5, 40, 64),
    ] {
        if let Ok(only) = std::env::var("COPLAN_GRID_CASE") {
            if only != format!("{size}x{robots}") {
                continue;
            }
        }
        let s = grid_case(size, robots, zones, obstacles, ticks);
        let mut times = Vec::new();
        let mut what = String::new();
        let runs = std::env::var("COPLAN_GRID_RUNS")
            .ok()
            .and_then(|v| v.parse().ok())
            .unwrap_or(3);
        for _ in 0..runs {
            let t = Instant::now();
            let out = coplan::schedule::plan_schedule(&s, &Default::default()).unwrap();
            times.push(t.elapsed().as_secs_f64());
            what = match out {
                coplan::schedule::ScheduleOutcome::Found(p) => {
                    // the continuous verifier on the grid plan's trajectories and schedule
                    let mut with = s.clone();
                    coplan::schedule::apply(&mut with, &p);
                    let text =
                        serde_json::to_string(&coplan::schedule::schedule_json(&s, &p)).unwrap();
                    let loaded = coplan::plan::PlanFile::parse(&text, "schedule.json", &with)
                        .expect("the planner's own schedule file reads back");
                    let secure = coplan::verify::audit(&with, &loaded, 1e-9).secure();
                    format!(
                        "found, arrival tick {} of {}, arrival ticks {:?} proven infeasible, {} cut clauses; continuous verifier: {}",
                        p.arrival,
                        p.grid.ticks,
                        p.infeasible,
                        p.security_cuts,
                        if secure { "secure" } else { "ATTACKABLE" }
                    )
                }
                coplan::schedule::ScheduleOutcome::Infeasible(i) => {
                    format!("infeasible at every arrival tick {:?}", i.infeasible)
                }
                coplan::schedule::ScheduleOutcome::Stopped(_) => "stopped".into(),
            };
        }
        println!("{label}: {:8.3} s ({what})", median(times));
    }
}

/// Time per ADMM iteration against agents x steps (generated scenarios, 40 iterations each,
/// median of 3), and the fitted exponent.
fn iteration_scaling() {
    // time per ADMM iteration against agents x steps (generated scenarios, 40 iterations each)
    println!("\nagents steps  ms/iteration");
    let mut xs = Vec::new();
    let mut ys = Vec::new();
    for &agents in &[3usize, 10, 25, 50] {
        for &steps in &[40usize, 100, 200, 400] {
            let s = generated(agents, steps);
            let mut settings = coplan::solve::Settings::for_scenario(&s);
            settings.admm.max_iterations = 40;
            settings.admm.max_polish_iterations = 0;
            // ADMM alone: the refinement's SOCPs are not iterations
            settings.refine = false;
            let mut per = Vec::new();
            for _ in 0..3 {
                let t = Instant::now();
                let sol = coplan::pipeline::optimize(&s, &settings, None, |_| {}).unwrap();
                per.push(t.elapsed().as_secs_f64() * 1e3 / sol.admm_iterations().max(1) as f64);
            }
            let m = median(per);
            println!("{agents:>6} {steps:>5}  {m:10.3}");
            xs.push(((agents * steps) as f64).ln());
            ys.push(m.ln());
        }
    }
    let n = xs.len() as f64;
    let (mx, my) = (xs.iter().sum::<f64>() / n, ys.iter().sum::<f64>() / n);
    let slope = xs
        .iter()
        .zip(&ys)
        .map(|(x, y)| (x - mx) * (y - my))
        .sum::<f64>()
        / xs.iter().map(|x| (x - mx) * (x - mx)).sum::<f64>();
    println!("fitted exponent of ms/iteration vs agents x steps: {slope:.3}");
}
