#![allow(clippy::needless_range_loop)]
//! Every malformed scenario under `tests/malformed/` is rejected with one message naming the file
//! and the field, by the library and by the CLI (exit status 2, no output file).

use coplan::scenario::Scenario;
use std::path::Path;
use std::process::Command;

mod common;

/// (file, expected field, a word of the message)
const CASES: &[(&str, &str, &str)] = &[
    ("syntax_error.toml", "-", "syntax"),
    ("missing_name.toml", "-", "name"),
    ("missing_time.toml", "-", "time"),
    ("mistyped_horizon.toml", "time.horizon", "invalid type"),
    ("negative_steps.toml", "time.steps", "positive"),
    ("zero_vmax.toml", "motion.vmax", "positive"),
    ("nan_vmax.toml", "motion.vmax", "finite"),
    ("inf_horizon.toml", "time.horizon", "finite"),
    (
        "unknown_agent_schedule.toml",
        "schedule[0].agents[1]",
        "unknown agent",
    ),
    (
        "unknown_agent_waypoint.toml",
        "waypoints[0].agent",
        "unknown agent",
    ),
    (
        "unknown_agent_sensor.toml",
        "sensors[0].agents[0]",
        "unknown agent",
    ),
    ("duplicate_agent.toml", "agents[1].name", "duplicate"),
    ("mixed_dimensions.toml", "agents[0].start", "dimension"),
    (
        "nonconvex_polygon.toml",
        "world.obstacles[0].polygon",
        "not convex",
    ),
    (
        "self_intersecting_polygon.toml",
        "world.forbidden[0].polygon",
        "intersects itself",
    ),
    (
        "two_vertex_polygon.toml",
        "world.forbidden[0].polygon",
        "at least 3",
    ),
    (
        "zero_area_polygon.toml",
        "world.forbidden[0].polygon",
        "zero area",
    ),
    (
        "repeated_vertex.toml",
        "world.forbidden[0].polygon",
        "coincide",
    ),
    // a 2-D point printed as written, not with a z of 0 (issue 28)
    (
        "start_outside.toml",
        "agents[0].start",
        "[-1, 0.5] is outside",
    ),
    (
        "start_in_obstacle.toml",
        "agents[0].start",
        "inside obstacle",
    ),
    ("window_reversed.toml", "schedule[0].window", "reversed"),
    ("window_outside.toml", "schedule[0].window", "outside"),
    ("window_off_grid.toml", "schedule[0].window", "no step"),
    ("zero_radius.toml", "sensing.observation_radius", "positive"),
    (
        "negative_sensor_radius.toml",
        "sensors[0].radius",
        "positive",
    ),
    ("zone_two_shapes.toml", "world.forbidden[0]", "exactly one"),
    ("unknown_field.toml", "agents[0].vmaxx", "unknown field"),
    ("bad_json.json", "agents[0].start", "coordinates"),
    ("json_syntax.json", "-", "syntax"),
];

fn dir() -> &'static Path {
    Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/tests/malformed"))
}

#[test]
fn every_malformed_file_names_its_field() {
    let files = std::fs::read_dir(dir()).unwrap().count();
    assert_eq!(
        files,
        CASES.len(),
        "every file under tests/malformed has a case"
    );
    for (file, field, word) in CASES {
        let path = dir().join(file);
        let err = Scenario::from_file(&path).expect_err(file);
        assert_eq!(err.field, *field, "{file}: {err}");
        assert!(
            err.message.to_lowercase().contains(word),
            "{file}: `{err}` lacks `{word}`"
        );
        assert!(err.to_string().starts_with(&path.display().to_string()));
    }
}

#[test]
fn cli_exits_2_with_one_line_and_writes_nothing() {
    let out_dir = common::scratch_path("malformed", "outputs");
    std::fs::create_dir_all(&out_dir).unwrap();
    for (file, field, _) in CASES {
        let plan = out_dir.join("plan.json");
        let out = Command::new(env!("CARGO_BIN_EXE_coplan"))
            .args([
                "plan",
                dir().join(file).to_str().unwrap(),
                "-o",
                plan.to_str().unwrap(),
            ])
            .output()
            .unwrap();
        assert_eq!(out.status.code(), Some(2), "{file}");
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert!(stderr.starts_with("error: "), "{file}: {stderr}");
        assert!(stderr.contains(&format!(": {field}: ")), "{file}: {stderr}");
        assert!(!plan.exists(), "{file}: no partial output");
    }
}

#[test]
fn unreadable_file_is_an_input_error() {
    let err = Scenario::from_file(Path::new("/nonexistent/scenario.toml")).unwrap_err();
    assert!(err.message.contains("cannot read"));
}
