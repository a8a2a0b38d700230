//! The scale benchmark (issue 13): fleets in lanes of growing size, planned end to end.
//!
//! `cargo bench --bench scale` runs every size of [`SIZES`] (each in its own process, so that
//! its peak memory is its own) and prints the table of BENCHMARKS.md; with
//! `COPLAN_SCALE_PLOT=path.png` it also draws time per iteration against agents × steps.
//! `COPLAN_SCALE_MAX=N` stops after the sizes with at most `N` agent-steps;
//! `COPLAN_SCALE_TOML=agents,steps,zones,obstacles` prints one fleet scenario.
//!
//! The family (`fleet`): agents in lanes 3 m apart drive north at half their top speed;
//! neighbours have 2 s co-observation windows, every 2 s alternately left and right (each
//! agent is observable every 2 s), forbidden zones and obstacles sit between the lanes. The
//! straight lanes with the observations at the windows' ends are a planted secure plan (each
//! interval's ellipse then stays 0.5 m clear of the zones).

use std::time::Instant;

/// `(agents, steps, zones, obstacles)`.
const SIZES: &[(usize, usize, usize, usize)] = &[
    (3, 40, 1, 0),
    (10, 80, 3, 3),
    (10, 160, 3, 3),
    (30, 160, 6, 6),
    (50, 200, 8, 10),
    (50, 400, 8, 10),
    (100, 400, 12, 10),
];

/// The fleet scenario's TOML.
fn fleet(agents: usize, steps: usize, zones: usize, obstacles: usize) -> String {
    let dt = 0.5;
    let horizon = steps as f64 * dt;
    let vmax = 1.0;
    let height = 0.5 * vmax * horizon + 2.0;
    let lane = |i: usize| 1.5 + 3.0 * i as f64;
    let width = 3.0 * agents as f64;
    let mut t = format!(
        "name = \"fleet-{agents}x{steps}\"\n[time]\nhorizon = {horizon}\nsteps = {steps}\n\
         [motion]\nvmax = {vmax}\n[sensing]\nobservation_radius = 3.5\n[world]\n\
         boundary = [[0,0],[{width},0],[{width},{height}],[0,{height}]]\n"
    );
    let gaps = agents.saturating_sub(1).max(1);
    let square = |x: f64, y: f64, h: f64| {
        format!(
            "polygon = [[{},{}],[{},{}],[{},{}],[{},{}]]\n",
            x - h,
            y - h,
            x + h,
            y - h,
            x + h,
            y + h,
            x - h,
            y + h
        )
    };
    for k in 0..zones {
        let x = lane((k * gaps) / zones.max(1)) + 1.5;
        let y = height * (k + 1) as f64 / (zones + 1) as f64;
        t += &format!(
            "[[world.forbidden]]\nname = \"z{k}\"\n{}",
            square(x, y, 0.1)
        );
    }
    for k in 0..obstacles {
        let x = lane((k * gaps + gaps / 2) / obstacles.max(1) % gaps) + 1.5;
        let y = height * (k as f64 + 0.5) / obstacles as f64;
        t += &format!(
            "[[world.obstacles]]\nname = \"o{k}\"\n{}",
            square(x, y, 0.2)
        );
    }
    for i in 0..agents {
        t += &format!(
            "[[agents]]\nname = \"a{i}\"\nstart = [{}, 1]\ngoal = [{}, {}]\n",
            lane(i),
            lane(i),
            height - 1.0
        );
    }
    let mut w = 0.0;
    let mut parity = 0;
    while w + 2.0 <= horizon {
        for i in (parity..agents.saturating_sub(1)).step_by(2) {
            t += &format!(
                "[[schedule]]\nagents = [\"a{i}\", \"a{}\"]\nwindow = [{w}, {}]\n",
                i + 1,
                w + 2.0
            );
        }
        w += 2.0;
        parity = 1 - parity;
    }
    t += "[objective]\nkind = \"length\"\n";
    t
}

/// The peak resident memory of this process, MB (`VmHWM`).
fn peak_mb() -> f64 {
    std::fs::read_to_string("/proc/self/status")
        .ok()
        .and_then(|s| {
            s.lines()
                .find(|l| l.starts_with("VmHWM:"))
                .and_then(|l| l.split_whitespace().nth(1))
                .and_then(|v| v.parse::<f64>().ok())
        })
        .map_or(f64::NAN, |kb| kb / 1024.0)
}

/// One case, in this process: prints one tab-separated line.
fn run_case(agents: usize, steps: usize, zones: usize, obstacles: usize) {
    let text = fleet(agents, steps, zones, obstacles);
    let s = coplan::scenario::Scenario::from_str(&text, "fleet.toml", false).expect("loads");
    let settings = coplan::solve::Settings::for_scenario(&s);
    let t0 = Instant::now();
    let sol = coplan::pipeline::optimize(&s, &settings, None, |_| {}).expect("solves");
    let optimize = t0.elapsed().as_secs_f64();
    let t1 = Instant::now();
    let (_file, report) = coplan::pipeline::plan_file(&s, &sol, &settings, 1e-4);
    let verify = t1.elapsed().as_secs_f64();
    // a re-plan after moving the first agent's goal 0.5 m, warm-started from this plan
    let moved = text.replacen(
        &format!("goal = [1.5, {}]", s.agents[0].goal.y),
        &format!("goal = [2, {}]", s.agents[0].goal.y),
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
    let vars = agents * (steps - 1) * s.dim;
    let p = &sol.times;
    let iters = sol.admm_iterations().max(1) as f64;
    println!(
        "{agents}\t{steps}\t{vars}\t{}\t{}\t{:.3}\t{:.3}\t{:.3}\t{:.3}\t{:.3}\t{:.3}\t{:.3}\t{:.3}\t{:.2}\t{:.2}\t{:.2}\t{:.2}\t{:.2}\t{:.0}\t{}\t{:.4}\t{:.2} ({:.2}x, {}, {} it)",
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
        warm.admm_iterations()
    );
}

fn main() {
    // `COPLAN_SCALE_TOML=agents,steps,zones,obstacles` prints that fleet scenario (to profile
    // `coplan plan` on it)
    if let Ok(case) = std::env::var("COPLAN_SCALE_TOML") {
        let v: Vec<usize> = case
            .split(',')
            .map(|x| x.parse().expect("a size"))
            .collect();
        print!("{}", fleet(v[0], v[1], v[2], v[3]));
        return;
    }
    if let Ok(case) = std::env::var("COPLAN_SCALE_CASE") {
        let v: Vec<usize> = case
            .split(',')
            .map(|x| x.parse().expect("a size"))
            .collect();
        run_case(v[0], v[1], v[2], v[3]);
        return;
    }
    let max: usize = std::env::var("COPLAN_SCALE_MAX")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(usize::MAX);
    println!("agents\tsteps\tvariables\twindows\titerations\tms/iter\tevaluation\tassembly\tfactorization\tsolve\tprojection\tobjective\tbookkeeping\tsetup s\tinitial guess s\trefinement s\tverify s\ttotal s\tpeak MB\tverdict\tworst margin m\twarm re-plan s");
    let mut points = Vec::new();
    for &(a, st, z, o) in SIZES.iter().filter(|c| c.0 * c.1 <= max) {
        let out = std::process::Command::new(std::env::current_exe().expect("this binary"))
            .env("COPLAN_SCALE_CASE", format!("{a},{st},{z},{o}"))
            .output()
            .expect("runs");
        let line = String::from_utf8_lossy(&out.stdout).trim().to_string();
        if !out.status.success() || line.is_empty() {
            println!(
                "{a}\t{st}\tFAILED: {}",
                String::from_utf8_lossy(&out.stderr).trim()
            );
            continue;
        }
        println!("{line}");
        let ms: f64 = line
            .split('\t')
            .nth(5)
            .and_then(|v| v.parse().ok())
            .unwrap_or(f64::NAN);
        points.push(((a * st) as f64, ms));
    }
    let n = points.len() as f64;
    if n >= 2.0 {
        let (mx, my) = points.iter().fold((0.0, 0.0), |acc, p| {
            (acc.0 + p.0.ln() / n, acc.1 + p.1.ln() / n)
        });
        let slope = points
            .iter()
            .map(|p| (p.0.ln() - mx) * (p.1.ln() - my))
            .sum::<f64>()
            / points.iter().map(|p| (p.0.ln() - mx).powi(2)).sum::<f64>();
        println!(
            "fitted exponent of ms/iteration (ADMM iterations, setup excluded) vs agents x steps: {slope:.3}"
        );
    }
    if let Ok(path) = std::env::var("COPLAN_SCALE_PLOT") {
        let png = coplan::render::png::svg_to_png(&plot(&points), 2.0).expect("rasterizes");
        std::fs::write(&path, png).expect("writes the plot");
        println!("plot: {path}");
    }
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
