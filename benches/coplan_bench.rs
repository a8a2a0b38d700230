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
    println!("2-D point projection + Jacobian (3x6):        {proj:8.1} ns/call");
    println!("2-D point constraint (31) value + Jacobian:   {point:8.1} ns/call");
    println!("8-edge polygon, paper maps value + Jacobian:  {paper:8.1} ns/call");
    println!("8-edge polygon, focal value + gradient:       {focal:8.1} ns/call");

    // the whole pipeline on the paper scenario (in-process; the CLI adds process start-up)
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("scenarios/paper.toml");
    let s = coplan::scenario::Scenario::from_file(&path).unwrap();
    for (label, formulation) in [
        ("focal", coplan::scenario::Formulation::Focal),
        ("paper", coplan::scenario::Formulation::Paper),
    ] {
        let mut settings = coplan::admm::Settings::for_scenario(&s);
        settings.formulation = formulation;
        let mut times = Vec::new();
        let mut iters = 0;
        for _ in 0..7 {
            let t = Instant::now();
            let sol = coplan::pipeline::optimize(&s, &settings, None, |_| {}).unwrap();
            let (_file, report) = coplan::pipeline::plan_file(&s, &sol, &settings, 1e-4);
            black_box(report.secure());
            iters = sol.iterations;
            times.push(t.elapsed().as_secs_f64() * 1e3);
        }
        let m = median(times);
        println!("paper scenario, {label} formulation, plan + audit: {m:8.1} ms ({iters} iterations, {:.3} ms/iteration)", m / iters as f64);
    }

    // the ten-agent scenario (10 agents, 80 steps, 3 forbidden zones, exploration)
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("scenarios/ten_agents.toml");
    let s = coplan::scenario::Scenario::from_file(&path).unwrap();
    let settings = coplan::admm::Settings::for_scenario(&s);
    let mut times = Vec::new();
    let mut iters = 0;
    for _ in 0..5 {
        let t = Instant::now();
        let sol = coplan::pipeline::optimize(&s, &settings, None, |_| {}).unwrap();
        black_box(coplan::pipeline::plan_file(&s, &sol, &settings, 1e-4));
        iters = sol.iterations;
        times.push(t.elapsed().as_secs_f64() * 1e3);
    }
    println!(
        "ten-agent scenario, plan + audit: {:8.1} ms ({iters} iterations)",
        median(times)
    );

    // time per ADMM iteration against agents x steps (generated scenarios, 40 iterations each)
    println!("\nagents steps  ms/iteration");
    let mut xs = Vec::new();
    let mut ys = Vec::new();
    for &agents in &[3usize, 10, 25, 50] {
        for &steps in &[40usize, 100, 200, 400] {
            let s = generated(agents, steps);
            let mut settings = coplan::admm::Settings::for_scenario(&s);
            settings.max_iterations = 40;
            settings.max_polish_iterations = 0;
            let mut per = Vec::new();
            for _ in 0..3 {
                let t = Instant::now();
                let sol = coplan::pipeline::optimize(&s, &settings, None, |_| {}).unwrap();
                per.push(t.elapsed().as_secs_f64() * 1e3 / sol.iterations.max(1) as f64);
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
