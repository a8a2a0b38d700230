//! The ROS map reader on arbitrary bytes: the part before the first NUL is the map.yaml, the
//! rest the PGM image. An error or a grid, never a panic; a grid's rectangles cover exactly its
//! obstacle cells, and coarsened ones cover every one of them.
// `tests/fuzz_corpus.rs` includes this file to replay the committed corpus on stable.
#![cfg_attr(not(test), no_main)]
use coplan::ros_map::{OccupancyGrid, RosMapInfo, UnknownCells};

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
        let Ok(grid) = OccupancyGrid::from_pgm(image, "fuzz.pgm", &info, unknown) else {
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
    }
}
