//! Figures of the bundled scenarios: well-formed SVG (parsed back), a PNG of the expected size
//! that is not blank, and an HTML page that runs in headless Chromium without errors and draws
//! the agents. `.ci/run` installs Debian's `chromium` and sets `COPLAN_REQUIRE_BROWSER=1`, so CI
//! always runs the browser test; on a machine without Chromium it is skipped with a note.

use coplan::geometry::{Vec3, Zone};
use coplan::scenario::Scenario;
use std::path::Path;

mod common;

fn plans() -> Vec<(String, Scenario, coplan::plan::PlanFile)> {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenarios");
    let mut names: Vec<_> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "toml"))
        .collect();
    names.sort();
    names
        .into_iter()
        .map(|p| {
            let s = Scenario::from_file(&p).unwrap();
            let settings = coplan::solve::Settings::for_scenario(&s);
            let sol = coplan::pipeline::optimize(&s, &settings, None, |_| {}).unwrap();
            let (file, _) = coplan::pipeline::plan_file(&s, &sol, &settings, 1e-4);
            (
                p.file_name().unwrap().to_string_lossy().to_string(),
                s,
                file,
            )
        })
        .collect()
}

#[test]
fn svg_parses_back_and_png_is_sized_and_not_blank() {
    use resvg::{tiny_skia::Pixmap, usvg};
    for (name, s, plan) in plans() {
        let svg =
            String::from_utf8(coplan::render::figure(&s, &plan, &[], "svg").unwrap()).unwrap();
        let tree = usvg::Tree::from_str(&svg, &usvg::Options::default())
            .unwrap_or_else(|e| panic!("{name}: {e}"));
        assert!(
            svg.matches("<polyline").count() >= plan.agents.len(),
            "{name}: one path per agent"
        );
        let png = coplan::render::figure(&s, &plan, &[], "png").unwrap();
        let img = Pixmap::decode_png(&png).unwrap();
        assert_eq!(
            (img.width(), img.height()),
            (
                (tree.size().width() * 2.0).ceil() as u32,
                (tree.size().height() * 2.0).ceil() as u32
            ),
            "{name}"
        );
        let px = img.pixels();
        let non_white = px
            .iter()
            .filter(|p| p.red() < 250 || p.green() < 250 || p.blue() < 250)
            .count();
        let blueish = px
            .iter()
            .filter(|p| p.blue() > 150 && p.red() < 80 && p.green() < 160)
            .count();
        assert!(
            non_white * 100 > px.len(),
            "{name}: {non_white} of {} pixels drawn",
            px.len()
        );
        assert!(
            blueish > 100,
            "{name}: the first agent's blue path is drawn ({blueish})"
        );
    }
}

fn chromium() -> Option<String> {
    ["chromium", "chromium-browser", "google-chrome"]
        .iter()
        .find_map(|c| {
            std::process::Command::new("which")
                .arg(c)
                .output()
                .ok()
                .filter(|o| o.status.success())
                .map(|o| String::from_utf8_lossy(&o.stdout).trim().to_string())
        })
}

#[test]
fn html_runs_in_headless_chromium_and_draws_the_agents() {
    let Some(browser) = chromium() else {
        // a user's machine without Chromium skips it (and says so); `.ci/run` sets
        // COPLAN_REQUIRE_BROWSER=1 after installing Chromium, so CI never skips it
        assert!(
            std::env::var("COPLAN_REQUIRE_BROWSER").is_err(),
            "COPLAN_REQUIRE_BROWSER is set but headless Chromium is missing (apt-get install chromium)"
        );
        eprintln!("skipped: headless Chromium not found (apt-get install chromium runs this test)");
        return;
    };
    let dir = common::scratch_path("html", "page");
    std::fs::create_dir_all(&dir).unwrap();
    for (name, s, plan) in plans().into_iter().take(2) {
        let page = dir.join(format!("{name}.html"));
        // every model's attacks (the strict model finds some on these secure plans), drawn
        let loaded = coplan::plan::PlanFile::parse(&plan.to_json(), "plan.json", &s).unwrap();
        let report = coplan::verify::audit(&s, &loaded, 1e-4);
        let witnesses: Vec<_> = report.attacks.iter().map(|a| a.witness.clone()).collect();
        std::fs::write(
            &page,
            coplan::render::figure(&s, &plan, &witnesses, "html").unwrap(),
        )
        .unwrap();
        let flags = [
            "--headless",
            "--no-sandbox",
            "--disable-gpu",
            "--disable-quic",
            "--no-first-run",
            "--disable-background-networking",
            "--disable-component-update",
            "--disable-sync",
        ];
        let profile = dir.join(format!("profile-{name}"));
        let url = format!("file://{}", page.display());
        let dom = std::process::Command::new(&browser)
            .args(flags)
            .arg(format!("--user-data-dir={}", profile.display()))
            .args([
                "--enable-logging=stderr",
                "--v=0",
                "--virtual-time-budget=2000",
                "--dump-dom",
            ])
            .arg(&url)
            .output()
            .unwrap();
        let html = String::from_utf8_lossy(&dom.stdout);
        let log = String::from_utf8_lossy(&dom.stderr);
        assert!(
            html.contains("data-ready=\"1\""),
            "{name}: the script ran to the end\n{log}"
        );
        assert!(
            html.contains(&format!("data-agents=\"{}\"", plan.agents.len())),
            "{name}"
        );
        assert!(
            html.contains(&format!("data-attacks=\"{}\"", witnesses.len())),
            "{name}: the attacks reached the page"
        );
        assert!(!log.contains("Uncaught"), "{name}: console errors:\n{log}");
        let shot = dir.join(format!("{name}.png"));
        let out = std::process::Command::new(&browser)
            .args(flags)
            .arg(format!("--user-data-dir={}", profile.display()))
            .args(["--window-size=800,760", "--virtual-time-budget=2000"])
            .arg(format!("--screenshot={}", shot.display()))
            .arg(&url)
            .output()
            .unwrap();
        assert!(
            shot.exists(),
            "{name}: screenshot taken: {}",
            String::from_utf8_lossy(&out.stderr)
        );
        let img = resvg::tiny_skia::Pixmap::load_png(&shot).unwrap();
        let coloured = img
            .pixels()
            .iter()
            .filter(|p| (p.red() as i32 - p.blue() as i32).abs() > 60)
            .count();
        assert!(
            coloured > 200,
            "{name}: the canvas shows coloured agents and zones ({coloured} pixels)"
        );
    }
}

/// Issue 28, item 8: every agent of a 12-robot fleet has its own colour in the SVG and HTML
/// figures (the palette had ten, so r1 and r11 were both blue).
#[test]
fn twelve_agents_get_twelve_colours() {
    let mut text = String::from(
        "name = \"twelve\"\n[time]\nhorizon = 4.0\nsteps = 4\n[motion]\nvmax = 1.0\n[world]\nboundary = [[0, 0], [26, 0], [26, 6], [0, 6]]\n",
    );
    for i in 0..12 {
        let x = 1.0 + 2.0 * i as f64;
        text += &format!("[[agents]]\nname = \"r{i}\"\nstart = [{x}, 1.0]\ngoal = [{x}, 4.0]\n");
    }
    let s = Scenario::from_str(&text, "twelve.toml", false).unwrap();
    let settings = coplan::solve::Settings::for_scenario(&s);
    let sol = coplan::pipeline::optimize(&s, &settings, None, |_| {}).unwrap();
    let (file, _) = coplan::pipeline::plan_file(&s, &sol, &settings, 1e-4);
    let svg = String::from_utf8(coplan::render::figure(&s, &file, &[], "svg").unwrap()).unwrap();
    let colours: std::collections::HashSet<&str> = svg
        .split("<polyline ")
        .skip(1)
        .filter(|l| l.contains("stroke-width=\"2\"/>") || l.contains("stroke-width=\"2\">"))
        .filter_map(|l| l.split("stroke=\"").nth(1)?.split('"').next())
        .collect();
    assert_eq!(colours.len(), 12, "{colours:?}");
    let html = String::from_utf8(coplan::render::figure(&s, &file, &[], "html").unwrap()).unwrap();
    let list = html
        .split("\"colours\":[")
        .nth(1)
        .unwrap()
        .split(']')
        .next()
        .unwrap();
    let distinct: std::collections::HashSet<&str> = list.split(',').collect();
    assert_eq!(distinct.len(), 12, "{list}");
}

/// Issue 28, item 7: with `[motion] radius` the figure draws the obstacles and boundary as the
/// scenario writes them (the same grey polygons as without a radius) and the limits of the
/// robots' centres (grown obstacles, shrunk boundary) dashed on top.
#[test]
fn a_robot_radius_draws_the_walls_as_written() {
    let paper =
        std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("scenarios/paper.toml"))
            .unwrap();
    let grown = paper.replace("vmax = 0.5", "vmax = 0.5\nradius = 0.2");
    assert_ne!(grown, paper);
    let svg = |text: &str| {
        let s = Scenario::from_str(text, "paper.toml", false).unwrap();
        let settings = coplan::solve::Settings::for_scenario(&s);
        let sol = coplan::pipeline::optimize(&s, &settings, None, |_| {}).unwrap();
        let (file, _) = coplan::pipeline::plan_file(&s, &sol, &settings, 1e-4);
        String::from_utf8(coplan::render::figure(&s, &file, &[], "svg").unwrap()).unwrap()
    };
    let grey = |svg: &str| -> Vec<String> {
        svg.lines()
            .filter(|l| l.contains(r##"fill="#888""##))
            .map(str::to_string)
            .collect()
    };
    let (plain, with_radius) = (svg(&paper), svg(&grown));
    assert!(!grey(&plain).is_empty());
    assert_eq!(grey(&plain), grey(&with_radius), "the obstacles as written");
    assert!(!plain.contains("stroke-dasharray=\"3 3\""));
    assert!(with_radius.contains("stroke-dasharray=\"3 3\""));
    assert!(with_radius.contains("radius 0.2 m"));
}

/// Every agent on the straight line from its start to its goal, as a plan.
fn straight_plan(s: &Scenario) -> coplan::plan::LoadedPlan {
    let agents = s
        .agents
        .iter()
        .map(|a| coplan::plan::AgentTrajectory {
            name: a.name.clone(),
            trajectory: (0..=s.steps)
                .map(|j| {
                    let p = a.start + (a.goal - a.start) * (j as f64 / s.steps as f64);
                    coplan::plan::point_to_vec(&p, s.dim)
                })
                .collect(),
        })
        .collect();
    coplan::plan::PlanFile::from_trajectories(agents, "plan.json", s).unwrap()
}

/// Issue 28, item 7: the separation marks (each close pair's closest approach) are drawn as a
/// measurement, in a colour no agent's path uses, and a pair closer than the separation is
/// marked as such.
#[test]
fn separation_marks_use_no_agent_colour() {
    let text = r#"
name = "pass"
[time]
horizon = 10
steps = 10
[motion]
vmax = 2.0
separation = 1.0
[world]
boundary = [[0, 0], [10, 0], [10, 10], [0, 10]]
[[agents]]
name = "a"
start = [1, 5]
goal = [9, 5]
[[agents]]
name = "b"
start = [9, 5.6]
goal = [1, 5.6]
"#;
    let s = Scenario::from_str(text, "pass.toml", false).unwrap();
    // straight lines: the two pass 0.6 m apart, closer than the separation
    let plan = straight_plan(&s);
    let svg =
        String::from_utf8(coplan::render::figure(&s, &plan.file, &[], "svg").unwrap()).unwrap();
    let paths: std::collections::HashSet<String> = svg
        .split("<polyline ")
        .skip(1)
        .filter_map(|l| Some(l.split("stroke=\"").nth(1)?.split('"').next()?.to_string()))
        .collect();
    let marks: Vec<&str> = svg.split("<g class=\"separation\">").skip(1).collect();
    assert_eq!(marks.len(), 1, "one close pair");
    let stroke = marks[0]
        .split("stroke=\"")
        .nth(1)
        .unwrap()
        .split('"')
        .next()
        .unwrap();
    assert!(
        !paths.contains(stroke),
        "{stroke} is an agent's colour: {paths:?}"
    );
    assert!(
        marks[0].contains("stroke-dasharray"),
        "dashed: a measurement"
    );
    assert!(marks[0].contains("too close"), "the short pair says so");
}

/// Issue 28, item 8: a 3-D ceiling (a halfspace) is drawn as a band in the side view, where it
/// is a region, and named in a line of text in the top view, which it covers whole; a 2-D
/// halfspace is drawn as the part of the world it covers; ellipses are clipped to the plot's
/// frame.
#[test]
fn halfspaces_are_drawn_where_they_are_regions() {
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR"));
    let s = Scenario::from_file(&root.join("scenarios/drones3d.toml")).unwrap();
    let plan = straight_plan(&s);
    let svg =
        String::from_utf8(coplan::render::figure(&s, &plan.file, &[], "svg").unwrap()).unwrap();
    let ceiling_polygons = |part: &str| {
        part.split("<polygon ")
            .skip(1)
            .filter(|p| p.contains("fdae6b"))
            .count()
    };
    // the stacked figure: the top view first, then the side view translated below it
    let side_start = svg.find("<g transform=\"translate(0 ").unwrap();
    let (top, side) = svg.split_at(side_start);
    assert!(top.contains("forbidden halfspace: ceiling"), "named above");
    assert_eq!(ceiling_polygons(side), 1, "a band from the side");
    assert_eq!(ceiling_polygons(top), 0, "no fill from above");
    // ellipses clipped to the frame: the clip rectangle starts at the plot's corner
    let clip = svg
        .split("<clipPath id=\"plot-top\"><rect x=\"")
        .nth(1)
        .unwrap();
    let x: f64 = clip.split('"').next().unwrap().parse().unwrap();
    assert!(
        (x - 50.0).abs() < 1e-6,
        "the clip starts at the frame, x = {x}"
    );
    // a 2-D halfspace x >= 8 in a 10 m square: the strip x in [8, 10] is filled
    let text = r#"
name = "strip"
[time]
horizon = 4
steps = 4
[motion]
vmax = 1.0
[world]
boundary = [[0, 0], [10, 0], [10, 10], [0, 10]]
[[world.forbidden]]
name = "east"
halfspace = { normal = [1, 0], offset = 8 }
[[agents]]
name = "a"
start = [1, 1]
goal = [1, 4]
"#;
    let s = Scenario::from_str(text, "strip.toml", false).unwrap();
    let plan = coplan::plan::PlanFile::from_trajectories(
        vec![coplan::plan::AgentTrajectory {
            name: "a".into(),
            trajectory: (0..=4).map(|j| vec![1.0, 1.0 + j as f64 * 0.75]).collect(),
        }],
        "plan.json",
        &s,
    )
    .unwrap();
    let svg =
        String::from_utf8(coplan::render::figure(&s, &plan.file, &[], "svg").unwrap()).unwrap();
    assert_eq!(ceiling_polygons(&svg), 1, "the strip is drawn");
    assert!(!svg.contains("forbidden halfspace"), "not as text");
}

/// The SVG figure of `scenarios/ten_agents.toml`'s plan.
fn ten_agents_svg() -> String {
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR"));
    let s = Scenario::from_file(&root.join("scenarios/ten_agents.toml")).unwrap();
    let settings = coplan::solve::Settings::for_scenario(&s);
    let sol = coplan::pipeline::optimize(&s, &settings, None, |_| {}).unwrap();
    let (file, _) = coplan::pipeline::plan_file(&s, &sol, &settings, 1e-4);
    String::from_utf8(coplan::render::figure(&s, &file, &[], "svg").unwrap()).unwrap()
}

/// The value of attribute `name` in the SVG element text `t` (from its name to the next quote;
/// `t` may start with the attribute).
fn svg_attribute(t: &str, name: &str) -> Option<String> {
    Some(
        format!(" {t}")
            .split(&format!(" {name}=\""))
            .nth(1)?
            .split('"')
            .next()?
            .to_string(),
    )
}

/// Issue 28, item 8: with ten robots the time labels stay readable: no two small labels (the
/// time ticks and the observation times) overlap, and each tick is in its robot's colour.
#[test]
fn time_labels_of_ten_robots_do_not_overlap() {
    let svg = ten_agents_svg();
    let attr = svg_attribute;
    let mut labels: Vec<(f64, f64)> = Vec::new();
    let mut ticks = 0;
    let path_colours: std::collections::HashSet<String> = svg
        .split("<polyline ")
        .skip(1)
        .filter_map(|l| attr(l, "stroke"))
        .collect();
    for t in svg.split("<text ").skip(1) {
        let small = t.contains("font-size=\"9\"") || (t.starts_with("x") && t.contains(">t="));
        if !small {
            continue;
        }
        let (x, y): (f64, f64) = (
            attr(t, "x").unwrap().parse().unwrap(),
            attr(t, "y").unwrap().parse().unwrap(),
        );
        if t.contains("class=\"tick\"") {
            ticks += 1;
            assert!(
                path_colours.contains(&attr(t, "fill").unwrap()),
                "a robot's colour"
            );
        }
        for &(lx, ly) in &labels {
            assert!(
                (lx - x).abs() > 34.0 - 1e-6 || (ly - y).abs() > 11.0 - 1e-6,
                "labels at ({lx}, {ly}) and ({x}, {y}) overlap"
            );
        }
        labels.push((x, y));
    }
    assert!(ticks >= 40, "{ticks} time labels drawn");
}

#[test]
fn time_labels_of_ten_robots_cross_no_other_robots_path() {
    let svg = ten_agents_svg();
    let attr = svg_attribute;
    // every robot's path, by its colour
    let mut paths: Vec<(String, Vec<(f64, f64)>)> = Vec::new();
    for l in svg.split("<polyline").skip(1) {
        let (Some(c), Some(pts)) = (attr(l, "stroke"), attr(l, "points")) else {
            continue;
        };
        let pts = pts
            .split_whitespace()
            .filter_map(|p| {
                let (x, y) = p.split_once(',')?;
                Some((x.parse().ok()?, y.parse().ok()?))
            })
            .collect();
        paths.push((c, pts));
    }
    let at = |(x, y): (f64, f64)| Vec3::new(x, y, 0.0);
    let (mut labels, mut crossing) = (0, Vec::new());
    for t in svg.split("<text").skip(1) {
        if !t.contains("class=\"tick\"") {
            continue;
        }
        labels += 1;
        let (x, y): (f64, f64) = (
            attr(t, "x").unwrap().parse().unwrap(),
            attr(t, "y").unwrap().parse().unwrap(),
        );
        let text = t.split('>').nth(1).unwrap().split('<').next().unwrap();
        let colour = attr(t, "fill").unwrap();
        // the glyphs' box at font size 9: about 5 px a character, 7 px above the baseline
        let label = Zone::Box {
            min: Vec3::new(x, y - 7.0, 0.0),
            max: Vec3::new(x + 5.0 * text.len() as f64, y, 0.0),
        };
        for (c, pts) in paths.iter().filter(|(c, _)| *c != colour) {
            if pts
                .windows(2)
                .any(|w| label.segment_intersects(&at(w[0]), &at(w[1])))
            {
                crossing.push(format!(
                    "{text} in {colour} at ({x}, {y}) over the {c} path"
                ));
                break;
            }
        }
    }
    assert!(labels >= 30, "{labels} time labels drawn");
    assert!(
        crossing.is_empty(),
        "{} of {labels}: {crossing:?}",
        crossing.len()
    );
}
