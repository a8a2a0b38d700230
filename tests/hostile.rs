//! Hostile and careless inputs (issue 10): every one a clear error with exit status 2, never a
//! panic (exit 101), a hang or a clobbered file.

use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};

fn coplan(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_coplan"))
        .args(args)
        .stdin(Stdio::null())
        .output()
        .unwrap()
}

mod common;

fn tmp(name: &str) -> PathBuf {
    common::scratch_path("hostile", name)
}

fn paper() -> String {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("scenarios/paper.toml")
        .display()
        .to_string()
}

/// The paper scenario with `extra` appended (and `replace` substitutions applied).
fn variant(name: &str, replace: &[(&str, &str)], extra: &str) -> PathBuf {
    let mut text = std::fs::read_to_string(paper()).unwrap();
    for (a, b) in replace {
        assert!(text.contains(a), "{a}");
        text = text.replacen(a, b, 1);
    }
    text.push_str(extra);
    let p = tmp(name);
    std::fs::write(&p, text).unwrap();
    p
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).to_string()
}

/// Exit 2 with one `error:` line naming `field`.
fn assert_input_error(o: &Output, field: &str) {
    let e = stderr(o);
    assert_eq!(o.status.code(), Some(2), "{e}");
    let errors: Vec<&str> = e.lines().filter(|l| l.starts_with("error:")).collect();
    assert_eq!(errors.len(), 1, "{e}");
    assert!(errors[0].contains(field), "{e}");
}

#[test]
fn tiny_cells_are_refused_at_load_not_a_panic_or_an_abort() {
    let g = variant("grid.toml", &[], "\n[grid]\ncell = 1e-154\n");
    assert_input_error(&coplan(&["schedule", g.to_str().unwrap()]), "grid.cell");
    let o = variant(
        "objective.toml",
        &[("[objective]", "[objective]\ncell = 1e-300")],
        "",
    );
    assert_input_error(
        &coplan(&[
            "plan",
            o.to_str().unwrap(),
            "-o",
            tmp("o.json").to_str().unwrap(),
        ]),
        "objective.cell",
    );
    let o4 = variant(
        "objective4.toml",
        &[("[objective]", "[objective]\ncell = 1e-4")],
        "",
    );
    assert_input_error(
        &coplan(&["verify", o4.to_str().unwrap(), "x.json"]),
        "objective.cell",
    );
}

#[test]
fn a_huge_observation_radius_does_not_hang_the_grid_planner() {
    let text = std::fs::read_to_string(
        Path::new(env!("CARGO_MANIFEST_DIR")).join("scenarios/paper_unscheduled.toml"),
    )
    .unwrap();
    let text = text.replace("observation_radius = 1.0", "observation_radius = 1e12");
    assert!(text.contains("1e12"));
    let p = tmp("radius.toml");
    std::fs::write(&p, text).unwrap();
    let o = coplan(&["schedule", p.to_str().unwrap()]);
    assert!(
        matches!(o.status.code(), Some(0) | Some(2) | Some(3)),
        "{}",
        stderr(&o)
    );
}

#[test]
fn coordinates_beyond_the_limit_are_refused() {
    let p = variant(
        "far.toml",
        &[],
        "\n[[sensors]]\nposition = [1e9, 1e9]\nradius = 1.0\nwindow = [4.0, 4.0]\n",
    );
    assert_input_error(
        &coplan(&["plan", p.to_str().unwrap()]),
        "sensors[1].position[0]",
    );
}

#[test]
fn a_forbidden_zone_over_a_start_is_refused_with_the_reason() {
    let p = variant(
        "cover.toml",
        &[],
        "\n[[world.forbidden]]\nname = \"base\"\npoint = [1.5, 1.0]\n",
    );
    let o = coplan(&[
        "plan",
        p.to_str().unwrap(),
        "-o",
        tmp("cover.json").to_str().unwrap(),
    ]);
    assert_input_error(&o, "world.forbidden[");
    assert!(stderr(&o).contains("start"), "{}", stderr(&o));
}

#[test]
fn messages_are_one_line() {
    let p = tmp("syntax.toml");
    std::fs::write(&p, "name = \"x\"\n[time\nhorizon = 1\n").unwrap();
    let o = coplan(&["plan", p.to_str().unwrap()]);
    assert_input_error(&o, "line 2");
    assert_eq!(stderr(&o).lines().count(), 1, "{}", stderr(&o));
    let n = tmp("newline.toml");
    std::fs::write(&n, "name = \"x\"\n[time]\nhorizon = 1\nsteps = 2\n[motion]\nvmax = 1\n[world]\nboundary = [[0,0],[1,0],[1,1],[0,1]]\n[[agents]]\nname = \"a\\nb\"\nstart = [0.1,0.1]\ngoal = [0.1,0.1]\n[[agents]]\nname = \"a\\nb\"\nstart = [0.1,0.1]\ngoal = [0.1,0.1]\n").unwrap();
    let o = coplan(&["plan", n.to_str().unwrap()]);
    assert_input_error(&o, "agents[1].name");
    assert_eq!(stderr(&o).lines().count(), 1, "{}", stderr(&o));
}

#[test]
fn output_paths_are_checked_before_the_work_and_inputs_never_overwritten() {
    let plan = tmp("fig.json");
    let _ = std::fs::remove_file(&plan);
    let o = coplan(&[
        "plan",
        &paper(),
        "-o",
        plan.to_str().unwrap(),
        "--figure",
        "x.txt",
    ]);
    assert_input_error(&o, "--figure");
    assert!(!plan.exists(), "no plan is left behind by a refused figure");
    let copy = tmp("self.toml");
    std::fs::copy(paper(), &copy).unwrap();
    let before = std::fs::read(&copy).unwrap();
    let o = coplan(&["plan", copy.to_str().unwrap(), "-o", copy.to_str().unwrap()]);
    assert_input_error(&o, "would overwrite");
    assert_eq!(std::fs::read(&copy).unwrap(), before);
    let good = tmp("good.json");
    assert_eq!(
        coplan(&["plan", &paper(), "-o", good.to_str().unwrap(), "--quiet"])
            .status
            .code(),
        Some(0)
    );
    let plan_bytes = std::fs::read(&good).unwrap();
    let o = coplan(&[
        "verify",
        &paper(),
        good.to_str().unwrap(),
        "--attacks",
        good.to_str().unwrap(),
    ]);
    assert_input_error(&o, "--attacks");
    assert_eq!(std::fs::read(&good).unwrap(), plan_bytes);
    let o = coplan(&[
        "render",
        &paper(),
        good.to_str().unwrap(),
        "-o",
        "big.png",
        "--width",
        "100000",
    ]);
    assert_input_error(&o, "--width");
}

#[test]
fn render_never_trusts_the_plans_reachability_block() {
    let good = tmp("render.json");
    assert_eq!(
        coplan(&["plan", &paper(), "-o", good.to_str().unwrap(), "--quiet"])
            .status
            .code(),
        Some(0)
    );
    let mut v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&good).unwrap()).unwrap();
    // a stale block: wrong foci and clearance; the figure shows what the verifier computes
    v["reachability"][0]["foci"] = serde_json::json!([[0.0, 0.0], [7.9, 7.9]]);
    v["reachability"][0]["min_clearance"] = serde_json::json!(-5.0);
    let stale = tmp("stale.json");
    std::fs::write(&stale, v.to_string()).unwrap();
    let svg = tmp("stale.svg");
    let o = coplan(&[
        "render",
        &paper(),
        stale.to_str().unwrap(),
        "-o",
        svg.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let fresh = tmp("fresh.svg");
    coplan(&[
        "render",
        &paper(),
        good.to_str().unwrap(),
        "-o",
        fresh.to_str().unwrap(),
    ]);
    assert_eq!(std::fs::read(&svg).unwrap(), std::fs::read(&fresh).unwrap());
    // a malformed block is a clear error, not a panic
    v["reachability"][0]["foci"] = serde_json::json!([]);
    std::fs::write(&stale, v.to_string()).unwrap();
    let o = coplan(&[
        "render",
        &paper(),
        stale.to_str().unwrap(),
        "-o",
        svg.to_str().unwrap(),
    ]);
    assert_input_error(&o, "reachability[0].foci");
}

#[cfg(target_os = "linux")]
#[test]
fn a_full_device_is_an_error_and_is_never_replaced() {
    let full = |args: &[&str]| {
        Command::new(env!("CARGO_BIN_EXE_coplan"))
            .args(args)
            .stdout(std::fs::File::create("/dev/full").unwrap())
            .output()
            .unwrap()
    };
    let o = full(&["plan", &paper(), "-o", "-", "--quiet"]);
    assert_input_error(&o, "standard output");
    let good = tmp("full.json");
    coplan(&["plan", &paper(), "-o", good.to_str().unwrap(), "--quiet"]);
    assert_input_error(
        &full(&["verify", &paper(), good.to_str().unwrap()]),
        "standard output",
    );
    // a symlink to a device: written through, left a symlink, no temporary file behind
    let link = tmp("fulllink");
    let _ = std::fs::remove_file(&link);
    std::os::unix::fs::symlink("/dev/full", &link).unwrap();
    let o = coplan(&["plan", &paper(), "-o", link.to_str().unwrap(), "--quiet"]);
    assert_input_error(&o, "cannot write");
    assert!(std::fs::symlink_metadata(&link)
        .unwrap()
        .file_type()
        .is_symlink());
    assert!(std::fs::metadata("/dev/full")
        .unwrap()
        .file_type()
        .is_char_device_like());
}

trait CharDevice {
    fn is_char_device_like(&self) -> bool;
}

impl CharDevice for std::fs::FileType {
    fn is_char_device_like(&self) -> bool {
        use std::os::unix::fs::FileTypeExt;
        self.is_char_device()
    }
}

#[test]
fn a_large_polygon_loads() {
    let n = 100_000;
    let pts: Vec<String> = (0..n)
        .map(|i| {
            let a = std::f64::consts::TAU * i as f64 / n as f64;
            format!("[{:.9},{:.9}]", 5.0 + 4.0 * a.cos(), 5.0 + 4.0 * a.sin())
        })
        .collect();
    let text = format!("name=\"big\"\n[time]\nhorizon=10\nsteps=10\n[motion]\nvmax=1\n[world]\nboundary=[[0,0],[10,0],[10,10],[0,10]]\n[[world.forbidden]]\nname=\"z\"\npolygon=[{}]\n[[agents]]\nname=\"a\"\nstart=[0.1,0.1]\ngoal=[0.2,0.1]\n", pts.join(","));
    let s = coplan::scenario::Scenario::from_str(&text, "big.toml", false).unwrap();
    assert_eq!(s.forbidden.len(), 1);
}

#[test]
fn a_scenario_whose_grid_planner_finds_no_schedule_still_gets_its_plan_written() {
    let p = tmp("lone.toml");
    std::fs::write(&p, "name = \"lone\"\n[time]\nhorizon = 20.0\nsteps = 40\n[motion]\nvmax = 0.5\n[world]\nboundary = [[0,0],[6,0],[6,6],[0,6]]\n[[world.forbidden]]\nname = \"z\"\npoint = [3.0, 2.5]\n[[agents]]\nname = \"r\"\nstart = [0.5, 0.5]\ngoal = [5.5, 0.5]\n").unwrap();
    let out = tmp("lone.json");
    let _ = std::fs::remove_file(&out);
    let o = coplan(&[
        "plan",
        p.to_str().unwrap(),
        "-o",
        out.to_str().unwrap(),
        "--quiet",
    ]);
    assert_eq!(o.status.code(), Some(3), "{}", stderr(&o));
    let plan: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&out).unwrap()).unwrap();
    assert_eq!(plan["solver"]["verdict"], "attackable");
    assert!(!plan["solver"]["diagnosis"].as_array().unwrap().is_empty());
}

#[test]
#[cfg(feature = "png")]
fn a_sensor_far_out_still_renders_a_png() {
    let text = std::fs::read_to_string(paper()).unwrap();
    assert!(text.contains("position = [6.5, 1.5]"));
    let text = text
        .replace("position = [6.5, 1.5]", "position = [900000.0, 900000.0]")
        .replace("agents = [\"r3\"]\n", "");
    let p = tmp("farsensor.toml");
    std::fs::write(&p, text).unwrap();
    let (plan, png) = (tmp("farsensor.json"), tmp("farsensor.png"));
    let o = coplan(&[
        "plan",
        p.to_str().unwrap(),
        "-o",
        plan.to_str().unwrap(),
        "--figure",
        png.to_str().unwrap(),
        "--quiet",
    ]);
    assert!(
        matches!(o.status.code(), Some(0) | Some(3)),
        "{}",
        stderr(&o)
    );
    assert!(std::fs::metadata(&png).unwrap().len() > 1000);
}

#[test]
fn a_many_sided_obstacle_keeps_the_visibility_graph_linear_in_its_sides() {
    // 1,000 sides: the graph joins a polygon's own vertices only along its edges
    let polys = vec![coplan::geometry::ConvexPolygon::new(
        &(0..1000)
            .map(|i| {
                let a = std::f64::consts::TAU * i as f64 / 1000.0;
                [5.0 + 1.5 * a.cos(), 5.0 + 1.5 * a.sin()]
            })
            .collect::<Vec<_>>(),
    )
    .unwrap()];
    let g = coplan::geometry::visibility::VisibilityGraph::new(&polys, 0.0);
    let a = coplan::geometry::Vec3::new(2.0, 5.0, 0.0);
    let b = coplan::geometry::Vec3::new(8.0, 5.0, 0.0);
    let (_, len) = g.shortest_path(&a, &b).unwrap();
    // around a radius-1.5 circle from 3.5 m either side: 2 tangents + an arc
    let r: f64 = 1.5;
    let d: f64 = 3.0;
    let tangent = (d * d - r * r).sqrt();
    let arc = r * (std::f64::consts::PI - 2.0 * (r / d).acos());
    let exact = 2.0 * tangent + arc;
    assert!((len - exact).abs() < 1e-3, "{len} vs {exact}");
}

#[test]
fn a_yaml_scenario_is_refused_not_read_as_toml_and_verify_separates_the_verdicts_models() {
    let y = tmp("paper.yaml");
    std::fs::copy(paper(), &y).unwrap();
    assert_input_error(
        &coplan(&["plan", y.to_str().unwrap()]),
        "unsupported scenario format",
    );
    let plan = tmp("na.json");
    coplan(&[
        "plan",
        &paper(),
        "-o",
        plan.to_str().unwrap(),
        "--no-reachability",
        "--quiet",
    ]);
    let o = coplan(&["verify", &paper(), plan.to_str().unwrap()]);
    let text = String::from_utf8_lossy(&o.stdout).to_string();
    let attacks = text.lines().filter(|l| l.starts_with("ATTACK")).count();
    assert!(attacks > 0);
    assert!(
        text.lines()
            .filter(|l| l.starts_with("ATTACK"))
            .all(|l| l.contains("[free]")),
        "{text}"
    );
    assert!(
        stderr(&o).contains(&format!("{attacks} attack(s) found")),
        "{}",
        stderr(&o)
    );
    assert!(!text.contains("-0.000e0"), "{text}");
}

/// Issue 26, class 8: a standard error that cannot be written (`2>/dev/full`) is reported by
/// the exit status, 2, never a panic (exit 101), and the work is still done.
#[cfg(target_os = "linux")]
#[test]
fn a_full_standard_error_is_exit_2_not_a_panic() {
    let full = || {
        std::fs::OpenOptions::new()
            .write(true)
            .open("/dev/full")
            .unwrap()
    };
    let run = |args: &[&str]| {
        Command::new(env!("CARGO_BIN_EXE_coplan"))
            .args(args)
            .stdin(Stdio::null())
            .stdout(Stdio::null())
            .stderr(full())
            .status()
            .unwrap()
            .code()
    };
    let plan = tmp("full-stderr-plan.json");
    let p = plan.to_str().unwrap();
    let _ = std::fs::remove_file(&plan);
    assert_eq!(run(&["plan", &paper(), "-o", p, "--quiet"]), Some(2));
    assert!(plan.exists(), "the plan is still written");
    assert_eq!(run(&["verify", &paper(), p]), Some(2));
    let unscheduled =
        Path::new(env!("CARGO_MANIFEST_DIR")).join("scenarios/paper_unscheduled.toml");
    assert_eq!(
        run(&["schedule", unscheduled.to_str().unwrap(), "-o", "/dev/null"]),
        Some(2)
    );
    // an input error whose message cannot be shown is still exit 2
    assert_eq!(run(&["verify", "no-such-scenario.toml", p]), Some(2));
}

/// Issue 26, class 12: a tolerance the audit would allow every constraint (`inf`, `1e308`, or
/// more than a thousandth of the world's diagonal) is refused before any work, naming `--tol`;
/// a plan that misses a constraint by a few centimetres can no longer be called secure by it.
#[test]
fn an_unbounded_tolerance_is_refused() {
    let plan = tmp("tol-plan.json");
    let p = plan.to_str().unwrap();
    for tol in ["inf", "1e308", "NaN", "-1e-4", "0.5"] {
        let _ = std::fs::remove_file(&plan);
        let flag = format!("--tol={tol}");
        assert_input_error(&coplan(&["plan", &paper(), "-o", p, &flag]), "--tol");
        assert!(!plan.exists(), "--tol {tol}: nothing written");
    }
    let o = coplan(&["plan", &paper(), "-o", p, "--quiet"]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    // a plan whose first robot starts 5 cm off its start is violated at the default tolerance
    let mut v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&plan).unwrap()).unwrap();
    let x = &mut v["agents"][0]["trajectory"][0][0];
    *x = serde_json::json!(x.as_f64().unwrap() + 0.05);
    let moved = tmp("tol-moved.json");
    std::fs::write(&moved, v.to_string()).unwrap();
    let m = moved.to_str().unwrap();
    assert_eq!(coplan(&["verify", &paper(), m]).status.code(), Some(3));
    assert_input_error(&coplan(&["verify", &paper(), m, "--tol", "1e308"]), "--tol");
    assert_input_error(&coplan(&["verify", &paper(), m, "--tol", "inf"]), "--tol");
}

/// Issue 26, classes 5 and 9: the outputs of one command are written together or not at all
/// (a figure in a missing folder leaves no plan; an unwritable scenario leaves no planted
/// plan), and two outputs naming the same file are refused before any work.
#[test]
fn outputs_are_written_together_or_not_at_all() {
    let plan = tmp("together-plan.json");
    let p = plan.to_str().unwrap();
    let _ = std::fs::remove_file(&plan);
    let missing = tmp("no-such-folder").join("f.svg");
    let o = coplan(&[
        "plan",
        &paper(),
        "-o",
        p,
        "--figure",
        missing.to_str().unwrap(),
        "--quiet",
    ]);
    assert_input_error(&o, "f.svg");
    assert!(!plan.exists(), "no plan without its figure");

    // `coplan generate lanes --seed 1 -o SCENARIO --planted PLAN`
    let generate = |scenario: &Path, plan: &Path| {
        coplan(&[
            "generate",
            "lanes",
            "--seed",
            "1",
            "-o",
            scenario.to_str().unwrap(),
            "--planted",
            plan.to_str().unwrap(),
        ])
    };
    let planted = tmp("together-planted.json");
    let _ = std::fs::remove_file(&planted);
    let unwritable = tmp("no-such-folder").join("s.toml");
    assert_input_error(&generate(&unwritable, &planted), "s.toml");
    assert!(!planted.exists(), "no planted plan without its scenario");

    let same = tmp("together-same");
    let _ = std::fs::remove_file(&same);
    let dotted = same
        .parent()
        .unwrap()
        .join(".")
        .join(same.file_name().unwrap());
    assert_input_error(&generate(&same, &dotted), "--planted");
    assert!(!same.exists());
    let svg = tmp("together-same.svg");
    let o = coplan(&[
        "plan",
        &paper(),
        "-o",
        svg.to_str().unwrap(),
        "--figure",
        svg.to_str().unwrap(),
    ]);
    assert_input_error(&o, "--figure");
}

/// A `map.yaml` (with `extra` lines) and its binary PGM of `w × h` cells, dark where `occupied`
/// says, in a fresh folder; the YAML's path.
fn ros_map(
    name: &str,
    w: usize,
    h: usize,
    occupied: impl Fn(usize, usize) -> bool,
    extra: &str,
) -> PathBuf {
    let dir = tmp(name);
    std::fs::create_dir_all(&dir).unwrap();
    let mut pgm = format!("P5\n{w} {h}\n255\n").into_bytes();
    for r in 0..h {
        for c in 0..w {
            pgm.push(if occupied(r, c) { 0 } else { 254 });
        }
    }
    std::fs::write(dir.join("m.pgm"), pgm).unwrap();
    let yaml = dir.join("m.yaml");
    std::fs::write(
        &yaml,
        format!("image: m.pgm\nresolution: 0.05\norigin: [0.0, 0.0, 0.0]\n{extra}"),
    )
    .unwrap();
    yaml
}

/// Issue 26, class 1: `import-map -o` naming the map's image (or a link to it) is refused, and
/// the image is left as it was.
#[test]
fn import_map_never_overwrites_its_image() {
    let yaml = ros_map("map-own-image", 20, 20, |r, _| r == 10, "");
    let image = yaml.with_file_name("m.pgm");
    let before = std::fs::read(&image).unwrap();
    let y = yaml.to_str().unwrap();
    assert_input_error(
        &coplan(&["import-map", y, "-o", image.to_str().unwrap()]),
        "--output",
    );
    #[cfg(unix)]
    {
        let link = yaml.with_file_name("link.toml");
        let _ = std::fs::remove_file(&link);
        std::os::unix::fs::symlink(&image, &link).unwrap();
        assert_input_error(
            &coplan(&["import-map", y, "-o", link.to_str().unwrap()]),
            "--output",
        );
    }
    assert_eq!(std::fs::read(&image).unwrap(), before);
}

/// Issue 26, class 2: a resolution or origin whose map would lie beyond the coordinates a
/// scenario may have (or not be a number at all) is refused, naming the field; what an import
/// writes, coplan reads.
#[test]
fn import_map_refuses_resolutions_and_origins_out_of_range() {
    for (name, yaml, field) in [
        (
            "res-huge",
            "image: m.pgm\nresolution: 1e308\norigin: [0.0, 0.0, 0.0]\n",
            "resolution",
        ),
        (
            "res-tiny",
            "image: m.pgm\nresolution: 1e-320\norigin: [0.0, 0.0, 0.0]\n",
            "resolution",
        ),
        (
            "origin-far",
            "image: m.pgm\nresolution: 0.05\norigin: [1e300, 0.0, 0.0]\n",
            "origin",
        ),
        (
            "origin-edge",
            "image: m.pgm\nresolution: 1000\norigin: [999000.0, 0.0, 0.0]\n",
            "origin",
        ),
    ] {
        let y = ros_map(name, 20, 20, |r, _| r == 10, "");
        std::fs::write(&y, yaml).unwrap();
        assert_input_error(&coplan(&["import-map", y.to_str().unwrap()]), field);
    }
    // at the edge of the range the import loads back as a scenario's world
    let y = ros_map("origin-ok", 20, 20, |r, _| r == 10, "");
    let out = y.with_file_name("world.toml");
    let o = coplan(&[
        "import-map",
        y.to_str().unwrap(),
        "-o",
        out.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
}

/// Issue 26, classes 3, 4 and 7: sizes are checked before the work. A map of one obstacle per
/// cell is refused with the hint to coarsen (it used to run out of memory); a wide image
/// imports in linear time; a YAML of 100,000 keys and an image that is a device are refused
/// before reading.
#[test]
fn import_map_checks_sizes_before_the_work() {
    let checker = ros_map("checker", 700, 700, |r, c| (r + c) % 2 == 0, "");
    let o = coplan(&["import-map", checker.to_str().unwrap()]);
    assert_input_error(&o, "image");
    assert!(stderr(&o).contains("--coarsen"), "{}", stderr(&o));
    let o = coplan(&["import-map", checker.to_str().unwrap(), "--coarsen", "4"]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));

    // 40,000 runs a row over ten rows: the rectangles' merge was quadratic in the runs of a
    // row (hours here), it is one pass now (no timing is asserted: it finishes or hangs)
    let wide = ros_map(
        "wide",
        160_000,
        20,
        |r, c| (5..15).contains(&r) && c % 4 == 0,
        "",
    );
    let o = coplan(&["import-map", wide.to_str().unwrap(), "-o", "/dev/null"]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));

    let keys: String = (0..100_000).map(|i| format!("extra{i}: {i}\n")).collect();
    let many = ros_map("many-keys", 10, 10, |_, _| false, &keys);
    assert_input_error(
        &coplan(&["import-map", many.to_str().unwrap()]),
        "cannot read",
    );

    #[cfg(unix)]
    {
        let dev = ros_map("dev-zero", 10, 10, |_, _| false, "");
        std::fs::write(
            &dev,
            "image: /dev/zero\nresolution: 0.05\norigin: [0.0, 0.0, 0.0]\n",
        )
        .unwrap();
        assert_input_error(&coplan(&["import-map", dev.to_str().unwrap()]), "image");
    }
}

/// Issue 26, class 11: a name longer than a figure can draw (a zone name of a million
/// characters made the PNG figure run for over a minute) is refused at load, naming the field.
#[test]
fn names_longer_than_the_limit_are_refused() {
    let long = "z".repeat(coplan::scenario::MAX_NAME_CHARS + 1);
    let s = variant(
        "long-name.toml",
        &[],
        &format!("\n[[world.forbidden]]\nname = \"{long}\"\npoint = [5.0, 9.0]\n"),
    );
    assert_input_error(
        &coplan(&["verify", s.to_str().unwrap(), "x.json"]),
        "world.forbidden[",
    );
    let ok = variant(
        "long-enough.toml",
        &[],
        &format!(
            "\n[[world.forbidden]]\nname = \"{}\"\npoint = [5.0, 9.0]\n",
            &long[1..]
        ),
    );
    assert!(coplan::scenario::Scenario::from_file(&ok).is_ok());
}

/// Issue 26, class 10: a plan cut short by `--time-limit` is a file coplan reads back: `verify`,
/// `export` and `plan --init` accept it (its solver block had `"primal_residual": null`).
#[test]
fn a_plan_cut_short_by_the_time_limit_reads_back() {
    let plan = tmp("time-limit.json");
    let p = plan.to_str().unwrap();
    let o = coplan(&["plan", &paper(), "-o", p, "--time-limit", "1e-9", "--quiet"]);
    assert!(matches!(o.status.code(), Some(0 | 3)), "{}", stderr(&o));
    let text = std::fs::read_to_string(&plan).unwrap();
    assert!(!text.contains("null"), "no field left unknown");
    for args in [
        vec!["verify", &paper(), p],
        vec!["export", &paper(), p, "--csv", "-o", "/dev/null"],
    ] {
        let o = coplan(&args);
        assert!(
            matches!(o.status.code(), Some(0 | 3)),
            "{args:?}: {}",
            stderr(&o)
        );
    }
    let again = tmp("time-limit-again.json");
    let o = coplan(&[
        "plan",
        &paper(),
        "--init",
        p,
        "-o",
        again.to_str().unwrap(),
        "--quiet",
    ]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
}
