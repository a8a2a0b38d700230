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
}
