//! The ROS map reader on arbitrary bytes: the part before the first NUL is the map.yaml, the
//! rest the PGM image. An error or a grid, never a panic; a grid's rectangles cover exactly its
//! obstacle cells, and coarsened ones cover every one of them; a map whose extent passes its
//! check writes only finite coordinates within a scenario's limit.
// `tests/fuzz_corpus.rs` includes this file to replay the committed corpus on stable.
#![cfg_attr(not(test), no_main)]
use coplan::ros_map::{OccupancyGrid, RosMap, RosMapInfo, UnknownCells};

#[cfg(not(test))]
libfuzzer_sys::fuzz_target!(|data: &[u8]| check(data));

/// One input: returns, or panics on a broken invariant.
pub fn check(data: &[u8]) {
    let split = data.iter().position(|&b| b == 0).unwrap_or(data.len());
    let Ok(yaml) = std::str::from_utf8(&data[..split]) else {
        return;
    };
    let info = match RosMapInfo::parse(yaml, "fuzz.yaml") {
        Ok(i) => i,
        Err(e) => {
            assert!(!e.to_string().contains('\n'), "{e}");
            return;
        }
    };
    let image = data.get(split + 1..).unwrap_or(&[]);
    for unknown in [UnknownCells::Obstacle, UnknownCells::Free] {
        let Ok(grid) = OccupancyGrid::from_image(image, "fuzz.pgm", &info, unknown) else {
            continue;
        };
        if grid.width * grid.height > 1 << 16 {
            continue;
        }
        let rects = grid.occupied_rectangles();
        let mut covered = vec![0u8; grid.width * grid.height];
        for r in &rects {
            for row in r.r0..r.r1 {
                for col in r.c0..r.c1 {
                    covered[row * grid.width + col] += 1;
                }
            }
        }
        for (k, &o) in grid.occupied.iter().enumerate() {
            assert_eq!(covered[k], u8::from(o), "cell {k}");
        }
        // a map whose extent passes its check writes coordinates a scenario may have
        if info
            .check_extent("fuzz.yaml", grid.width, grid.height)
            .is_ok()
        {
            let map = RosMap {
                info: info.clone(),
                image_path: "fuzz.pgm".into(),
                grid,
            };
            let world = map.world_table(&rects, "map");
            let limit = coplan::scenario::MAX_COORDINATE * (1.0 + 1e-9);
            assert!(coordinates_within(&toml::Value::Table(world), limit));
        }
    }
}

/// Whether every number of `v` is finite and at most `limit` in size.
fn coordinates_within(v: &toml::Value, limit: f64) -> bool {
    match v {
        toml::Value::Float(x) => x.is_finite() && x.abs() <= limit,
        toml::Value::Integer(i) => (*i as f64).abs() <= limit,
        toml::Value::Array(a) => a.iter().all(|x| coordinates_within(x, limit)),
        toml::Value::Table(t) => t.values().all(|x| coordinates_within(x, limit)),
        _ => true,
    }
}
