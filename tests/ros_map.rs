//! ROS map import against brute force: random occupancy images (binary 8- and 16-bit and ASCII
//! PGM, PNG in every colour type, random thresholds, `negate`, a rotated origin) become rectangles that cover exactly the
//! occupied cells, every cell decided as `map_server` does; bad maps are refused naming the file
//! and the field; an imported map merged into a scenario plans secure.

use coplan::geometry::{ConvexPolygon, Vec3};
use coplan::ros_map::{RosMap, UnknownCells};
use rand::{Rng, SeedableRng};
use std::path::{Path, PathBuf};

mod common;

fn tmp(name: &str) -> PathBuf {
    let d = common::scratch_path("ros-map", name);
    std::fs::create_dir_all(&d).unwrap();
    d
}

struct Image {
    width: usize,
    height: usize,
    max: u32,
    pixels: Vec<u32>,
}

fn write_pgm(path: &Path, im: &Image, ascii: bool) {
    let mut out = Vec::new();
    let magic = if ascii { "P2" } else { "P5" };
    out.extend(
        format!(
            "{magic}\n# made by a test\n{} {}\n{}\n",
            im.width, im.height, im.max
        )
        .bytes(),
    );
    if ascii {
        for row in im.pixels.chunks(im.width) {
            let line: Vec<String> = row.iter().map(u32::to_string).collect();
            out.extend(line.join(" ").bytes());
            out.push(b'\n');
        }
    } else {
        for &v in &im.pixels {
            if im.max < 256 {
                out.push(v as u8);
            } else {
                out.extend([(v >> 8) as u8, v as u8]);
            }
        }
    }
    std::fs::write(path, out).unwrap();
}

/// Writes `yaml` as `dir/map.yaml` and loads it, unknown cells obstacles in even cases and free
/// in odd ones.
fn load_case(dir: &Path, yaml: &str, case: usize) -> (RosMap, UnknownCells) {
    std::fs::write(dir.join("map.yaml"), yaml).unwrap();
    let unknown = if case % 2 == 0 {
        UnknownCells::Obstacle
    } else {
        UnknownCells::Free
    };
    (
        RosMap::load(&dir.join("map.yaml"), unknown).unwrap(),
        unknown,
    )
}

/// `map_server`'s decision, written out again.
fn expected_obstacle(
    v: u32,
    max: u32,
    negate: bool,
    occ: f64,
    free: f64,
    unknown: UnknownCells,
) -> bool {
    let p = if negate {
        v as f64 / max as f64
    } else {
        (max - v) as f64 / max as f64
    };
    if p > occ {
        true
    } else if p < free {
        false
    } else {
        unknown == UnknownCells::Obstacle
    }
}

#[test]
fn random_maps_become_exact_rectangle_covers() {
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
    let dir = tmp("random");
    for case in 0..60 {
        let (width, height) = (rng.random_range(1..30), rng.random_range(1..30));
        // map_saver's 255, 16 bits, and maxima the decoder rescales (1 is a bitmap in grey)
        let max = match case % 5 {
            0 => 255,
            1 => rng.random_range(2..255),
            2 => 65535,
            3 => rng.random_range(256..=64528),
            _ => 1,
        };
        // blobs of dark pixels on light ones, with grey (unknown) noise and any level
        let pixels: Vec<u32> = (0..width * height)
            .map(|_| match rng.random_range(0..10) {
                0..=2 => 0,
                3 => max / 2,
                4 => rng.random_range(0..=max),
                _ => max,
            })
            .collect();
        let im = Image {
            width,
            height,
            max,
            pixels,
        };
        let ascii = case % 4 == 1;
        write_pgm(&dir.join("map.pgm"), &im, ascii);
        let negate = case % 7 == 3;
        let (mut occ, free) = (rng.random_range(0.5..0.9), rng.random_range(0.05..0.4));
        if case % 3 == 0 {
            // a threshold exactly at a level of the file: decided on the file's sample, not
            // on a rescaled one
            let v = im.pixels[rng.random_range(0..width * height)];
            let level = f64::from(max - v) / f64::from(max);
            if level >= free {
                occ = level;
            }
        }
        let (ox, oy, yaw): (f64, f64, f64) = (
            rng.random_range(-5.0..5.0),
            rng.random_range(-5.0..5.0),
            rng.random_range(-3.0..3.0),
        );
        let res = rng.random_range(0.05..0.5);
        let yaml = format!(
            "image: map.pgm  # the image\nresolution: {res}\norigin: [{ox}, {oy}, {yaw}]\nnegate: {}\noccupied_thresh: {occ}\nfree_thresh: {free}\nmode: trinary\n",
            u8::from(negate)
        );
        let (map, unknown) = load_case(&dir, &yaml, case);
        assert_eq!((map.grid.width, map.grid.height), (width, height));
        let rects = map.obstacle_rectangles(1);
        let polys: Vec<ConvexPolygon> = rects
            .iter()
            .map(|r| {
                let c = map.corners(r);
                ConvexPolygon::new(&c.map(|p| [p.x, p.y])).unwrap()
            })
            .collect();
        let (s, c) = yaw.sin_cos();
        for row in 0..height {
            for col in 0..width {
                // the cell's centre, from the ROS conventions directly
                let (u, v) = (
                    (col as f64 + 0.5) * res,
                    ((height - 1 - row) as f64 + 0.5) * res,
                );
                let centre = Vec3::new(ox + c * u - s * v, oy + s * u + c * v, 0.0);
                let want = expected_obstacle(
                    im.pixels[row * width + col],
                    max,
                    negate,
                    occ,
                    free,
                    unknown,
                );
                let covering = polys
                    .iter()
                    .filter(|p| p.signed_distance(&centre) < 0.0)
                    .count();
                assert_eq!(
                    covering,
                    usize::from(want),
                    "case {case}, cell ({row}, {col})"
                );
            }
        }
        // coarsening covers every obstacle cell with fewer rectangles
        let coarse = map.obstacle_rectangles(3);
        assert!(coarse.len() <= rects.len().max(1));
        for r in &rects {
            for row in r.r0..r.r1 {
                for col in r.c0..r.c1 {
                    assert!(coarse
                        .iter()
                        .any(|q| q.r0 <= row && row < q.r1 && q.c0 <= col && col < q.c1));
                }
            }
        }
    }
}

/// A PNG map in every colour type (grey 8 and 16 bit, grey + alpha, RGB, RGBA, a palette, and
/// grey at 1, 2 and 4 bits) reads as `map_server` reads it: each pixel the mean of its colour
/// samples over the samples' maximum, the alpha ignored, decided by the thresholds.
#[test]
fn png_maps_read_as_map_server_does() {
    use png::{BitDepth, ColorType};
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(11);
    let dir = tmp("png");
    let kinds = [
        (ColorType::Grayscale, BitDepth::Eight),
        (ColorType::Grayscale, BitDepth::Sixteen),
        (ColorType::GrayscaleAlpha, BitDepth::Eight),
        (ColorType::Rgb, BitDepth::Eight),
        (ColorType::Rgba, BitDepth::Sixteen),
        (ColorType::Indexed, BitDepth::Eight),
        (ColorType::Grayscale, BitDepth::One),
        (ColorType::Grayscale, BitDepth::Two),
        (ColorType::Grayscale, BitDepth::Four),
    ];
    for case in 0..45 {
        let (colour, depth) = kinds[case % kinds.len()];
        let (width, height) = (rng.random_range(1..25), rng.random_range(1..25));
        let bits = depth as u32;
        let max = (1u32 << bits) - 1;
        let colours = match colour {
            ColorType::Rgb | ColorType::Rgba => 3,
            _ => 1,
        };
        let palette: Vec<[u8; 3]> = (0..16)
            .map(|_| [0, 1, 2].map(|_| rng.random_range(0..=255u8)))
            .collect();
        // per pixel: its samples (colour channels, then alpha) or its palette index
        let pixels: Vec<Vec<u32>> = (0..width * height)
            .map(|_| match colour {
                ColorType::Indexed => vec![rng.random_range(0..16)],
                _ => (0..colour.samples())
                    .map(|_| rng.random_range(0..=max))
                    .collect(),
            })
            .collect();
        let mut data = Vec::new();
        for row in pixels.chunks(width) {
            let mut bitbuf: (u32, u32) = (0, 0);
            let mut line = Vec::new();
            for v in row.iter().flatten() {
                match bits {
                    16 => line.extend((*v as u16).to_be_bytes()),
                    8 => line.push(*v as u8),
                    _ => {
                        bitbuf = ((bitbuf.0 << bits) | v, bitbuf.1 + bits);
                        if bitbuf.1 == 8 {
                            line.push(bitbuf.0 as u8);
                            bitbuf = (0, 0);
                        }
                    }
                }
            }
            if bitbuf.1 > 0 {
                line.push((bitbuf.0 << (8 - bitbuf.1)) as u8);
            }
            data.extend(line);
        }
        let file = std::fs::File::create(dir.join("map.png")).unwrap();
        let mut encoder =
            png::Encoder::new(std::io::BufWriter::new(file), width as u32, height as u32);
        encoder.set_color(colour);
        encoder.set_depth(depth);
        if colour == ColorType::Indexed {
            encoder.set_palette(palette.concat());
        }
        encoder
            .write_header()
            .unwrap()
            .write_image_data(&data)
            .unwrap();
        let negate = case % 4 == 3;
        let (occ, free) = (rng.random_range(0.5..0.9), rng.random_range(0.05..0.4));
        let yaml = format!(
            "image: map.png\nresolution: 0.1\norigin: [0, 0, 0]\nnegate: {}\noccupied_thresh: {occ}\nfree_thresh: {free}\n",
            u8::from(negate)
        );
        let (map, unknown) = load_case(&dir, &yaml, case);
        assert_eq!((map.grid.width, map.grid.height), (width, height));
        for (i, px) in pixels.iter().enumerate() {
            let (sum, top) = match colour {
                ColorType::Indexed => (
                    palette[px[0] as usize].iter().map(|&c| u32::from(c)).sum(),
                    3 * 255,
                ),
                _ => (px[..colours].iter().sum(), colours as u32 * max),
            };
            let want = expected_obstacle(sum, top, negate, occ, free, unknown);
            assert_eq!(
                map.grid.occupied[i], want,
                "case {case} ({colour:?}, {depth:?}), pixel {i}"
            );
        }
    }
    // a PNG whose header claims more cells than an import takes is refused before decoding
    let file = std::fs::File::create(dir.join("map.png")).unwrap();
    let mut encoder = png::Encoder::new(std::io::BufWriter::new(file), 5000, 5000);
    encoder.set_color(ColorType::Grayscale);
    encoder.set_depth(BitDepth::One);
    encoder
        .write_header()
        .unwrap()
        .write_image_data(&vec![0; 625 * 5000])
        .unwrap();
    std::fs::write(
        dir.join("map.yaml"),
        "image: map.png\nresolution: 0.1\norigin: [0, 0, 0]\n",
    )
    .unwrap();
    let err = RosMap::load(&dir.join("map.yaml"), UnknownCells::Obstacle)
        .unwrap_err()
        .to_string();
    assert!(
        err.contains("map.png") && err.contains("5000 x 5000 pixels"),
        "{err}"
    );
}

#[test]
fn bad_maps_name_the_file_and_the_field() {
    let dir = tmp("bad");
    let im = Image {
        width: 4,
        height: 3,
        max: 255,
        pixels: vec![255; 12],
    };
    write_pgm(&dir.join("ok.pgm"), &im, false);
    let check = |yaml: &str, field: &str, words: &str| {
        std::fs::write(dir.join("m.yaml"), yaml).unwrap();
        let e = RosMap::load(&dir.join("m.yaml"), UnknownCells::Obstacle).unwrap_err();
        assert!(
            e.file.ends_with("m.yaml") || e.file.ends_with(".pgm"),
            "{e}"
        );
        assert_eq!(e.field, field, "{e}");
        assert!(e.message.contains(words), "{e}");
    };
    check(
        "image: ok.pgm\norigin: [0, 0, 0]\n",
        "resolution",
        "missing",
    );
    check(
        "image: ok.pgm\nresolution: -1\norigin: [0, 0, 0]\n",
        "resolution",
        "expected metres per cell from",
    );
    check(
        "image: ok.pgm\nresolution: 0.1\norigin: [0, 0]\n",
        "origin",
        "[x, y, yaw]",
    );
    check(
        "image: ok.pgm\nresolution: 0.1\norigin: [0, x, 0]\n",
        "origin[1]",
        "not a number",
    );
    check(
        "image: ok.pgm\nresolution: 0.1\nresolution: 0.2\norigin: [0, 0, 0]\n",
        "resolution",
        "twice",
    );
    check(
        "image: ok.pgm\nresolution: 0.1\norigin: [0, 0, 0]\nmode: raw\n",
        "mode",
        "not supported",
    );
    check(
        "image: missing.pgm\nresolution: 0.1\norigin: [0, 0, 0]\n",
        "image",
        "cannot read",
    );
    check(
        "image: ok.pgm\nresolution: 0.1\norigin: [0, 0, 0]\nnegate: 2\n",
        "negate",
        "0 or 1",
    );
    // YAML that is not a flat map.yaml: the key or the line is named
    check(
        "image: ok.pgm\nresolution: 0.1\norigin: {x: 0, y: 0}\n",
        "origin",
        "nested mapping",
    );
    check(
        "image: ok.pgm\nresolution: &r 0.1\norigin: [0, 0, 0]\nfree_thresh: *r\n",
        "free_thresh",
        "alias",
    );
    check("image: ok.pgm\nresolution: [0.1\n", "line 3", "not YAML");
    check("- image\n- ok.pgm\n", "line 1", "flat mapping");
    // an alias bomb (each level ten times the last) is refused, never expanded
    let mut bomb = String::from("a: &a [x, x, x, x, x, x, x, x, x, x]\n");
    for level in 1..9 {
        let prev = (b'a' + level - 1) as char;
        let name = (b'a' + level) as char;
        let refs = vec![format!("*{prev}"); 10].join(", ");
        bomb.push_str(&format!("{name}: &{name} [{refs}]\n"));
    }
    check(
        &format!("image: ok.pgm\n{bomb}"),
        "b",
        "expected a list of numbers",
    );
    // real YAML that the line-by-line reader refused: block lists, flow mappings, quotes
    for yaml in [
        "image: ok.pgm\nresolution: 0.1\norigin:\n  - 1.0\n  - 2.0\n  - 0.0\n",
        "{image: 'ok.pgm', resolution: 0.1, origin: [1.0, 2.0, 0.0]}\n",
        "---\nimage: \"ok.pgm\"  # the image\nresolution: 0.1\norigin: [1.0, 2.0, 0.0]\n...\n",
    ] {
        std::fs::write(dir.join("m.yaml"), yaml).unwrap();
        let m = RosMap::load(&dir.join("m.yaml"), UnknownCells::Obstacle).expect(yaml);
        assert_eq!(m.info.origin, [1.0, 2.0, 0.0], "{yaml}");
        assert_eq!(m.info.resolution, 0.1, "{yaml}");
    }
    // broken images: the image file is named
    std::fs::write(dir.join("short.pgm"), b"P5\n4 3\n255\n\x00\x00").unwrap();
    check(
        "image: short.pgm\nresolution: 0.1\norigin: [0, 0, 0]\n",
        "-",
        "ends before its 4 x 3 pixels",
    );
    std::fs::write(dir.join("png.pgm"), b"\x89PNG....").unwrap();
    check(
        "image: png.pgm\nresolution: 0.1\norigin: [0, 0, 0]\n",
        "-",
        "not a PGM",
    );
    std::fs::write(dir.join("bad.pgm"), b"P2\n2 1\n255\n3 x\n").unwrap();
    check(
        "image: bad.pgm\nresolution: 0.1\norigin: [0, 0, 0]\n",
        "-",
        "cannot decode",
    );
}

/// The other Netpbm images map_server reads: a bitmap (`P1`, `P4`: 1 is black) and colour
/// (`P3`, `P6`: the mean of the three samples), and a sample above the header's maximum,
/// which the decoder clamps to it.
#[test]
fn bitmaps_and_colour_netpbm_maps_read_as_map_server_does() {
    let dir = tmp("netpbm");
    let cases: [(&str, &[u8], &[bool]); 5] = [
        ("p1", b"P1\n3 1\n1 0 1\n", &[true, false, true]),
        ("p4", b"P4\n3 1\n\xa0", &[true, false, true]),
        // means 0, 170, 85 of 255: occupancy 1, 1/3, 2/3
        (
            "p3",
            b"P3\n3 1\n255\n0 0 0 255 255 0 0 255 0\n",
            &[true, true, true],
        ),
        (
            "p6",
            b"P6\n2 1\n255\n\x00\x00\x00\xff\xff\xff",
            &[true, false],
        ),
        ("over", b"P2\n2 1\n10\n3 11\n", &[true, false]),
    ];
    for (name, image, want) in cases {
        std::fs::write(dir.join(format!("{name}.pnm")), image).unwrap();
        // thresholds that make the grey of P3 (1/3 and 2/3) unknown, read as obstacles
        std::fs::write(
            dir.join("m.yaml"),
            format!("image: {name}.pnm\nresolution: 0.1\norigin: [0, 0, 0]\n"),
        )
        .unwrap();
        let map = RosMap::load(&dir.join("m.yaml"), UnknownCells::Obstacle)
            .unwrap_or_else(|e| panic!("{name}: {e}"));
        assert_eq!(map.grid.occupied, want, "{name}");
    }
}

/// A threshold exactly at a level of a file whose maximum is not 255 is decided on the file's
/// sample (the decoder's rescaled `round(35 · 255/100) = 89` would read as occupancy
/// 0.651 > 0.65).
#[test]
fn a_threshold_at_a_level_is_decided_on_the_files_sample() {
    let dir = tmp("level");
    std::fs::write(dir.join("m.pgm"), b"P5\n2 1\n100\n\x23\x22").unwrap();
    std::fs::write(
        dir.join("m.yaml"),
        "image: m.pgm\nresolution: 0.1\norigin: [0, 0, 0]\noccupied_thresh: 0.65\n",
    )
    .unwrap();
    // 35 of 100 is occupancy 0.65 exactly: not above 0.65, so unknown (free here); 34 is 0.66
    let map = RosMap::load(&dir.join("m.yaml"), UnknownCells::Free).unwrap();
    assert_eq!(map.grid.occupied, [false, true]);
}

/// A warehouse map (a 10 m square at 0.25 m, two racks and a wall stub) imported into a
/// scenario with two robots and a meeting: the merged file loads and plans with every
/// constraint met, and no trajectory point is in an occupied cell.
#[test]
fn an_imported_map_plans_secure() {
    let dir = tmp("e2e");
    let (w, h) = (40usize, 40usize);
    let mut pixels = vec![254u32; w * h];
    let mut block = |c0: usize, c1: usize, r0: usize, r1: usize| {
        for r in r0..r1 {
            for c in c0..c1 {
                pixels[r * w + c] = 0;
            }
        }
    };
    block(8, 12, 8, 30); // a rack (rows from the top)
    block(24, 28, 10, 32); // another
    block(14, 22, 36, 40); // a stub of wall at the bottom edge
    let im = Image {
        width: w,
        height: h,
        max: 255,
        pixels,
    };
    write_pgm(&dir.join("warehouse.pgm"), &im, false);
    std::fs::write(
        dir.join("warehouse.yaml"),
        "image: warehouse.pgm\nresolution: 0.25\norigin: [0.0, 0.0, 0.0]\nnegate: 0\noccupied_thresh: 0.65\nfree_thresh: 0.196\n",
    )
    .unwrap();
    let base = "name = \"warehouse-map\"\n[time]\nhorizon = 30.0\nsteps = 60\n[motion]\nvmax = 0.6\n[sensing]\nobservation_radius = 1.5\n[[agents]]\nname = \"a\"\nstart = [1, 1]\ngoal = [1, 9]\n[[agents]]\nname = \"b\"\nstart = [9, 1]\ngoal = [9, 9]\n[[schedule]]\nagents = [\"a\", \"b\"]\nwindow = [12.0, 18.0]\n";
    std::fs::write(dir.join("robots.toml"), base).unwrap();
    let out = dir.join("scenario.toml");
    let _ = std::fs::remove_file(&out);
    let run = std::process::Command::new(env!("CARGO_BIN_EXE_coplan"))
        .arg("import-map")
        .arg(dir.join("warehouse.yaml"))
        .arg("--into")
        .arg(dir.join("robots.toml"))
        .arg("-o")
        .arg(&out)
        .output()
        .unwrap();
    assert!(
        run.status.success(),
        "{}",
        String::from_utf8_lossy(&run.stderr)
    );
    let mut s = coplan::scenario::Scenario::from_file(&out).unwrap();
    assert_eq!(s.obstacles.len(), 3);
    let settings = coplan::solve::Settings::for_scenario(&s);
    let planned = coplan::pipeline::plan(&mut s, &settings, None, 1e-4, |_| {}).unwrap();
    assert!(
        planned.secure(),
        "{:?}",
        planned.report.failures().collect::<Vec<_>>()
    );
    let n = s.steps + 1;
    for p in &planned.solution.positions {
        let (c, r) = (
            (p.x / 0.25).floor() as usize,
            h - 1 - (p.y / 0.25).floor().min(39.0) as usize,
        );
        assert_ne!(
            im.pixels[r * w + c.min(39)],
            0,
            "{p:?} is in an occupied cell"
        );
    }
    assert_eq!(planned.solution.positions.len(), 2 * n);
    // a start in a rack is refused by the scenario loader, naming the agent
    std::fs::write(
        dir.join("robots.toml"),
        base.replace("start = [1, 1]", "start = [2.5, 5]"),
    )
    .unwrap();
    let run = std::process::Command::new(env!("CARGO_BIN_EXE_coplan"))
        .args(["import-map"])
        .arg(dir.join("warehouse.yaml"))
        .arg("--into")
        .arg(dir.join("robots.toml"))
        .arg("-o")
        .arg(dir.join("refused.toml"))
        .output()
        .unwrap();
    assert_eq!(run.status.code(), Some(2));
    let err = String::from_utf8_lossy(&run.stderr);
    assert!(
        err.contains("agents[0].start") && err.contains("map-"),
        "{err}"
    );
    assert!(!dir.join("refused.toml").exists());
}
