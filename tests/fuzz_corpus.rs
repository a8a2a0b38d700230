//! Every input of the committed fuzz corpora (`fuzz/corpus/TARGET/`) replayed through its fuzz
//! target's own check, on the stable toolchain, in every `cargo test`: the inputs libFuzzer
//! found (crashes once fixed, and the coverage it reached) stay regression tests even where the
//! coverage-guided run itself (nightly, `cargo +nightly fuzz run TARGET`) does not run.

use std::path::Path;

#[path = "../fuzz/fuzz_targets/convex_parts.rs"]
mod convex_parts;
#[path = "../fuzz/fuzz_targets/ellipse_projection.rs"]
mod ellipse_projection;
#[path = "../fuzz/fuzz_targets/grid_planner.rs"]
mod grid_planner;
#[path = "../fuzz/fuzz_targets/monitor_reports.rs"]
mod monitor_reports;
#[path = "../fuzz/fuzz_targets/plan_verify.rs"]
mod plan_verify;
#[path = "../fuzz/fuzz_targets/reachability_maps.rs"]
mod reachability_maps;
#[path = "../fuzz/fuzz_targets/render_names.rs"]
mod render_names;
#[path = "../fuzz/fuzz_targets/ros_map.rs"]
mod ros_map;
#[path = "../fuzz/fuzz_targets/scenario_load.rs"]
mod scenario_load;
#[path = "../fuzz/fuzz_targets/write_paths.rs"]
mod write_paths;

/// Runs `check` on every file of the target's corpus; the number of inputs.
fn replay(target: &str, check: fn(&[u8])) -> usize {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("fuzz/corpus")
        .join(target);
    let mut files: Vec<_> = std::fs::read_dir(&dir)
        .unwrap_or_else(|e| panic!("{}: {e}", dir.display()))
        .map(|e| e.expect("a directory entry").path())
        .collect();
    files.sort();
    for f in &files {
        let data = std::fs::read(f).unwrap_or_else(|e| panic!("{}: {e}", f.display()));
        let run = std::panic::catch_unwind(|| check(&data));
        assert!(run.is_ok(), "{target}: {} breaks its check", f.display());
    }
    assert!(!files.is_empty(), "{target}: the corpus is empty");
    files.len()
}

#[test]
fn the_scenario_loader_corpus_replays() {
    replay("scenario_load", scenario_load::check);
}

#[test]
fn the_plan_verifier_corpus_replays() {
    replay("plan_verify", plan_verify::check);
}

#[test]
fn the_ellipse_projection_corpus_replays() {
    replay("ellipse_projection", ellipse_projection::check);
}

#[test]
fn the_reachability_maps_corpus_replays() {
    replay("reachability_maps", reachability_maps::check);
}

#[test]
fn the_grid_planner_corpus_replays() {
    replay("grid_planner", grid_planner::check);
}

#[test]
fn the_ros_map_corpus_replays() {
    replay("ros_map", ros_map::check);
}

#[test]
fn the_convex_parts_corpus_replays() {
    replay("convex_parts", convex_parts::check);
}

#[test]
fn the_render_names_corpus_replays() {
    let n = replay("render_names", render_names::check);
    let rendered = render_names::RENDERED.load(std::sync::atomic::Ordering::Relaxed);
    assert!(
        rendered >= n / 2,
        "{rendered} of {n} inputs reached the figures"
    );
}

#[test]
fn the_write_paths_corpus_replays() {
    replay("write_paths", write_paths::check);
}

#[test]
fn the_monitor_reports_corpus_replays() {
    replay("monitor_reports", monitor_reports::check);
}
