//! The scale benchmark (issue 13): fleets in lanes of growing size, planned end to end.
//!
//! `cargo bench --bench scale` runs every size of [`SIZES`] (each in its own process, so that
//! its peak memory is its own) and prints the table of BENCHMARKS.md; with
//! `COPLAN_SCALE_PLOT=path.png` it also draws time per iteration against agents × steps.
//! `COPLAN_SCALE_MAX=N` stops after the sizes with at most `N` agent-steps;
//! `COPLAN_SCALE_FAMILIES=lanes,aisles` runs some families only;
//! `COPLAN_SCALE_TOML=family,agents,steps` prints one fleet scenario.
//!
//! The families (issue 23; `benches/common/fleets.rs`): `lanes` (agents in lanes 3 m apart
//! drive north at half their top speed; neighbours have 2 s co-observation windows, every 2 s
//! alternately left and right; forbidden zones and obstacles between the lanes: the family of
//! issue 13, at its sizes), `tight-lanes`, `aisles`, `crossing`, `mixed-sensors`,
//! `towers-3d` and `hall`, each at 10 × 80 (the hall at 12 × 150), 30 × 160 and 100 × 400.
//! Each line has the CPU seconds of its process beside the wall times, and ADMM's constraint
//! rows at its end (the second fitted exponent is against them).

#[path = "common/cpu.rs"]
mod cpu;
#[path = "common/fleets.rs"]
mod fleets;
use cpu::{cpu_seconds, peak_mb};

use fleets::Fleet;
use std::time::Instant;

/// `(agents, steps)` of the lanes family (the bench's sizes since issue 13).
const LANE_SIZES: &[(usize, usize)] = &[
    (3, 40),
    (10, 80),
    (10, 160),
    (30, 160),
    (50, 200),
    (50, 400),
    (100, 400),
];

/// `(agents, steps)` of the other families.
const SIZES: &[(usize, usize)] = &[(10, 80), (30, 160), (100, 400)];

/// `(agents, steps)` of the hall (issue 23's 12 robots × 150 steps first).
const HALL_SIZES: &[(usize, usize)] = &[(12, 150), (30, 160), (100, 400)];

/// One case, in this process: prints one tab-separated line.
fn run_case(family: Fleet, agents: usize, steps: usize) {
    let text = family.toml(agents, steps);
    let s = coplan::scenario::Scenario::from_str(&text, "fleet.toml", false).expect("loads");
    let mut settings = coplan::solve::Settings::for_scenario(&s);
    // `COPLAN_SCALE_DECOMPOSITION=coupled` (or `per_agent`) overrides the automatic choice
    use coplan::solve::admm::Decomposition;
    match std::env::var("COPLAN_SCALE_DECOMPOSITION").as_deref() {
        Ok("coupled") => settings.admm.decomposition = Decomposition::Coupled,
        Ok("per_agent") => settings.admm.decomposition = Decomposition::PerAgent,
        _ => {}
    }
    let t0 = Instant::now();
    let sol = coplan::pipeline::optimize(&s, &settings, None, |_| {}).expect("solves");
    let optimize = t0.elapsed().as_secs_f64();
    let t1 = Instant::now();
    let (_file, report) = coplan::pipeline::plan_file(&s, &sol, &settings, 1e-4);
    let verify = t1.elapsed().as_secs_f64();
    // a re-plan after moving the first agent's goal 0.5 m, warm-started from this plan
    let goal = &s.agents[0].goal;
    let moved = text.replacen(
        &format!("goal = [{}, {}", goal.x, goal.y),
        &format!("goal = [{}, {}", goal.x + 0.5, goal.y),
        1,
    );
    let s2 = coplan::scenario::Scenario::from_str(&moved, "fleet.toml", false).expect("loads");
    assert_ne!(s2.agents[0].goal, s.agents[0].goal, "the goal moved");
    let t2 = Instant::now();
    let warm =
        coplan::pipeline::optimize(&s2, &settings, Some(&sol.positions), |_| {}).expect("solves");
    let (_f, warm_report) = coplan::pipeline::plan_file(&s2, &warm, &settings, 1e-4);
    let warm_seconds = t2.elapsed().as_secs_f64();
    let warm_ok = warm_report.constraints_ok() && warm_report.secure();
    let cpu = cpu_seconds();
    let vars = agents * (steps - 1) * s.dim;
    let p = &sol.times;
    let iters = sol.admm_iterations().max(1) as f64;
    println!(
        "{}\t{agents}\t{steps}\t{vars}\t{}\t{}\t{:.3}\t{:.3}\t{:.3}\t{:.3}\t{:.3}\t{:.3}\t{:.3}\t{:.3}\t{:.2}\t{:.2}\t{:.2}\t{:.2}\t{:.2}\t{:.0}\t{}\t{:.4}\t{:.2} ({:.2}x, {}, {} it)\t{:.2}\t{}\t{}\t{:.2}\t{}",
        family.name(),
        s.schedule.len(),
        sol.admm_iterations(),
        1e3 * (p.admm - p.setup) / iters,
        1e3 * p.evaluation / iters,
        1e3 * p.assembly / iters,
        1e3 * p.factorization / iters,
        1e3 * p.solve / iters,
        1e3 * p.projection / iters,
        1e3 * p.objective / iters,
        1e3 * p.bookkeeping() / iters,
        p.setup,
        p.initial_guess,
        p.refinement,
        verify,
        optimize + verify,
        peak_mb(),
        if report.constraints_ok() && report.secure() {
            "secure"
        } else {
            "NOT SECURE"
        },
        report.worst_margin(),
        warm_seconds,
        warm_seconds / (optimize + verify),
        if warm_ok { "secure" } else { "NOT SECURE" },
        warm.admm_iterations(),
        cpu,
        sol.refine_rounds,
        sol.admm
            .as_ref()
            .map_or("none", |a| a.decomposition.as_str()),
        p.other_starts,
        sol.admm.as_ref().map_or(0, |a| a.constraint_rows)
    );
}

fn main() {
    // `COPLAN_SCALE_TOML=family,agents,steps` prints that fleet scenario (to profile
    // `coplan plan` on it)
    if let Ok(case) = std::env::var("COPLAN_SCALE_TOML") {
        let (family, agents, steps) = parse_case(&case);
        print!("{}", family.toml(agents, steps));
        return;
    }
    if let Ok(case) = std::env::var("COPLAN_SCALE_CASE") {
        let (family, agents, steps) = parse_case(&case);
        run_case(family, agents, steps);
        return;
    }
    let max: usize = std::env::var("COPLAN_SCALE_MAX")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(usize::MAX);
    // `COPLAN_SCALE_FAMILIES=lanes,aisles` runs those families only (default: every one)
    let families: Vec<Fleet> = match std::env::var("COPLAN_SCALE_FAMILIES") {
        Ok(list) => list
            .split(',')
            .map(|n| Fleet::from_name(n.trim()).expect("a family name"))
            .collect(),
        Err(_) => Fleet::ALL.to_vec(),
    };
    println!("family\tagents\tsteps\tvariables\twindows\titerations\tms/iter\tevaluation\tassembly\tfactorization\tsolve\tprojection\tobjective\tbookkeeping\tsetup s\tinitial guess s\trefinement s\tverify s\ttotal s\tpeak MB\tverdict\tworst margin m\twarm re-plan s\tCPU s\tSOCP rounds\tx-update\tother starts s\tconstraint rows");
    let mut lanes = Vec::new();
    for family in families {
        let sizes = match family {
            Fleet::Lanes => LANE_SIZES,
            Fleet::Hall => HALL_SIZES,
            _ => SIZES,
        };
        let (mut points, mut by_rows) = (Vec::new(), Vec::new());
        for &(a, st) in sizes.iter().filter(|c| c.0 * c.1 <= max) {
            if let Some((size, ms, rows)) = run_in_child(family, a, st) {
                points.push((size, ms));
                by_rows.push((rows, ms));
            }
        }
        // (none when no ADMM ran: a certified timed guess is the plan)
        if let Some(slope) = exponent(&points).filter(|v| v.is_finite()) {
            println!(
                "{}: fitted exponent of ms/iteration (ADMM iterations, setup excluded) vs agents x steps: {slope:.3}",
                family.name()
            );
        }
        // the same against the rows an iteration visits: where the family's constraints grow
        // faster than its agents × steps (longer intervals meeting more zones), the first
        // exponent includes that growth
        if let Some(slope) = exponent(&by_rows).filter(|v| v.is_finite()) {
            println!(
                "{}: fitted exponent of ms/iteration vs ADMM's constraint rows: {slope:.3}",
                family.name()
            );
        }
        if family == Fleet::Lanes {
            lanes = points;
        }
    }
    if let Ok(path) = std::env::var("COPLAN_SCALE_PLOT") {
        let png = coplan::render::png::svg_to_png(&plot(&lanes), 2.0).expect("rasterizes");
        std::fs::write(&path, png).expect("writes the plot");
        println!("plot: {path}");
    }
}

/// `family,agents,steps`.
fn parse_case(case: &str) -> (Fleet, usize, usize) {
    let v: Vec<&str> = case.split(',').collect();
    let family = Fleet::from_name(v[0]).expect("a family name");
    (
        family,
        v[1].parse().expect("agents"),
        v[2].parse().expect("steps"),
    )
}

/// One case in its own process (so that its peak memory is its own): prints its line and
/// returns `(agents × steps, ms per iteration, ADMM's constraint rows)`.
fn run_in_child(family: Fleet, a: usize, st: usize) -> Option<(f64, f64, f64)> {
    let out = std::process::Command::new(std::env::current_exe().expect("this binary"))
        .env("COPLAN_SCALE_CASE", format!("{},{a},{st}", family.name()))
        .output()
        .expect("runs");
    let line = String::from_utf8_lossy(&out.stdout).trim().to_string();
    if !out.status.success() || line.is_empty() {
        println!(
            "{}\t{a}\t{st}\tFAILED: {}",
            family.name(),
            String::from_utf8_lossy(&out.stderr).trim()
        );
        return None;
    }
    println!("{line}");
    let ms: f64 = line.split('\t').nth(6).and_then(|v| v.parse().ok())?;
    let rows: f64 = line.split('\t').next_back().and_then(|v| v.parse().ok())?;
    Some(((a * st) as f64, ms, rows))
}

/// The least-squares slope of log(ms/iteration) against log(agents × steps).
fn exponent(points: &[(f64, f64)]) -> Option<f64> {
    let n = points.len() as f64;
    if n < 2.0 {
        return None;
    }
    let (mx, my) = points.iter().fold((0.0, 0.0), |acc, p| {
        (acc.0 + p.0.ln() / n, acc.1 + p.1.ln() / n)
    });
    Some(
        points
            .iter()
            .map(|p| (p.0.ln() - mx) * (p.1.ln() - my))
            .sum::<f64>()
            / points.iter().map(|p| (p.0.ln() - mx).powi(2)).sum::<f64>(),
    )
}

/// A log-log plot of ms/iteration against agents × steps, as SVG.
fn plot(points: &[(f64, f64)]) -> String {
    let (w, h, pad) = (520.0, 360.0, 60.0);
    let lx = |x: f64| x.log10();
    let (x0, x1) = (2.0, 5.0); // 100 .. 100,000 agent-steps
    let ys: Vec<f64> = points.iter().map(|p| p.1.log10()).collect();
    let y0 = ys.iter().copied().fold(f64::INFINITY, f64::min).floor();
    let y1 = ys
        .iter()
        .copied()
        .fold(f64::NEG_INFINITY, f64::max)
        .ceil()
        .max(y0 + 1.0);
    let px = |x: f64| pad + (lx(x) - x0) / (x1 - x0) * (w - 2.0 * pad);
    let py = |y: f64| h - pad - (y.log10() - y0) / (y1 - y0) * (h - 2.0 * pad);
    let mut s = format!(
        "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"{w}\" height=\"{h}\" font-family=\"sans-serif\" font-size=\"12\"><rect width=\"100%\" height=\"100%\" fill=\"white\"/>\n"
    );
    s += &format!(
        "<text x=\"{pad}\" y=\"24\" font-size=\"14\">ADMM time per iteration against agents x steps (log-log)</text>\n"
    );
    for e in 2..=5 {
        let x = px(10f64.powi(e));
        s += &format!("<line x1=\"{x}\" y1=\"{}\" x2=\"{x}\" y2=\"{pad}\" stroke=\"#ddd\"/><text x=\"{x}\" y=\"{}\" text-anchor=\"middle\">1e{e}</text>\n", h - pad, h - pad + 16.0);
    }
    for e in (y0 as i32)..=(y1 as i32) {
        let y = py(10f64.powi(e));
        s += &format!("<line x1=\"{pad}\" y1=\"{y}\" x2=\"{}\" y2=\"{y}\" stroke=\"#ddd\"/><text x=\"{}\" y=\"{}\" text-anchor=\"end\">{} ms</text>\n", w - pad, pad - 6.0, y + 4.0, 10f64.powi(e));
    }
    s += &format!(
        "<text x=\"{}\" y=\"{}\" text-anchor=\"middle\">agents x steps</text>\n",
        w / 2.0,
        h - 16.0
    );
    let d: Vec<String> = points
        .iter()
        .map(|p| format!("{:.1},{:.1}", px(p.0), py(p.1)))
        .collect();
    s += &format!(
        "<polyline points=\"{}\" fill=\"none\" stroke=\"#1f77b4\" stroke-width=\"2\"/>\n",
        d.join(" ")
    );
    for p in points {
        s += &format!(
            "<circle cx=\"{:.1}\" cy=\"{:.1}\" r=\"4\" fill=\"#1f77b4\"/>\n",
            px(p.0),
            py(p.1)
        );
    }
    s + "</svg>\n"
}
