//! ROS maps (`map_server`'s `map.yaml` + a PGM or PNG occupancy image) as a workspace boundary and convex
//! obstacles: what `coplan import-map` does.
//!
//! - **The YAML** (`RosMapInfo`): the keys `map_server` reads, `image`, `resolution`,
//!   `origin: [x, y, yaw]`, `negate`, `occupied_thresh`, `free_thresh` and `mode`
//!   (`trinary` or `scale`; `raw` is refused). It is read by a YAML parser (`yaml-rust2`'s
//!   event parser: comments, quotes, block or flow lists and mappings as YAML has them), and
//!   must be a flat mapping of scalars and lists of scalars; aliases are refused, never
//!   expanded.
//! - **The image** (`OccupancyGrid`): PGM (`P5` binary 8 or 16 bit, `P2` ASCII) or the other
//!   Netpbm formats `map_server` reads (bitmaps `P1`/`P4`, colour `P3`/`P6`, `P7`), or PNG
//!   (told apart by the file's first bytes), decoded by the `image` crate, the dimensions
//!   checked from the header before the pixels are decoded. Grey, grey + alpha, RGB, RGBA or
//!   palette, 1-16 bit: a pixel's value is the mean of its colour samples, the alpha ignored,
//!   as `map_server` does. A pixel `v` of the file's maximum `M` (its own sample, not the
//!   decoder's rescaled one: `GreyImage::from_decoder`) has occupancy `p = (M − v)/M`
//!   (`p = v/M` with `negate: 1`); it is occupied when `p > occupied_thresh`, free when
//!   `p < free_thresh`, unknown otherwise, as `map_server` decides. Unknown cells are
//!   obstacles unless asked otherwise (a robot should not plan through space nobody has
//!   seen). In `scale` mode the cells between the thresholds are partly occupied rather than
//!   unknown; coplan treats them as unknown all the same.
//! - **The obstacles** (`occupied_rectangles`): occupied cells merged into disjoint rectangles:
//!   runs of occupied cells along each image row, then runs with the same columns on
//!   consecutive rows. Their union is exactly the occupied cells. `coarsen = k` first merges
//!   `k × k` blocks (a block is occupied when any of its cells is), fewer and larger obstacles
//!   that still cover every occupied cell.
//! - **Coordinates**: `origin` is the pose of the image's lower-left corner; pixel row 0 is the
//!   top. A cell at column `c`, row `r` of an `H`-row image covers `[c, c + 1] × [H − r − 1,
//!   H − r]` cells from the corner, rotated by `yaw` about it. The boundary is the whole image.

use crate::geometry::Vec3;
use crate::scenario::InputError;
use std::path::{Path, PathBuf};

/// Most cells of an imported map (a 4000 × 4000 image at 5 cm is 200 m square).
pub const MAX_MAP_CELLS: usize = 16_000_000;

/// Most obstacles an import writes (rectangles after `--coarsen`): a noisy scan or a
/// checkerboard makes one per cell, and each becomes a polygon of the scenario.
pub const MAX_MAP_OBSTACLES: usize = 100_000;

/// The largest `map.yaml` read (map_server's are a few hundred bytes; checked before reading).
pub const MAX_YAML_BYTES: u64 = 64 << 10;

/// The largest image file read: a `P2` (ASCII) PGM of [`MAX_MAP_CELLS`] cells at up to four
/// characters a cell, with its header (checked before reading).
pub const MAX_IMAGE_BYTES: u64 = 4 * MAX_MAP_CELLS as u64 + 4096;

/// The range of `resolution` accepted, metres per cell.
pub const RESOLUTION_RANGE: (f64, f64) = (1e-6, 1e4);

/// What a `map.yaml` says.
#[derive(Clone, Debug, PartialEq)]
pub struct RosMapInfo {
    /// The image file, relative to the YAML's folder unless absolute.
    pub image: PathBuf,
    /// Metres per cell.
    pub resolution: f64,
    /// The lower-left corner's pose: `x`, `y` (metres) and `yaw` (radians).
    pub origin: [f64; 3],
    /// Whether white means occupied.
    pub negate: bool,
    /// Occupancy above which a cell is occupied.
    pub occupied_thresh: f64,
    /// Occupancy below which a cell is free.
    pub free_thresh: f64,
}

/// What an occupied-or-not decision does with unknown cells.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum UnknownCells {
    /// Unknown cells are obstacles (the default).
    Obstacle,
    /// Unknown cells are free.
    Free,
}

/// A map's cells: `occupied[r * width + c]`, row 0 at the image's top.
#[derive(Clone, Debug, PartialEq)]
pub struct OccupancyGrid {
    /// Columns.
    pub width: usize,
    /// Rows.
    pub height: usize,
    /// Whether each cell is an obstacle.
    pub occupied: Vec<bool>,
}

/// A rectangle of cells: columns `[c0, c1)`, rows `[r0, r1)`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct CellRectangle {
    /// First column.
    pub c0: usize,
    /// One past the last column.
    pub c1: usize,
    /// First row (from the top).
    pub r0: usize,
    /// One past the last row.
    pub r1: usize,
}

/// A map read from disk: its description, the image it names and its cells.
#[derive(Clone, Debug)]
pub struct RosMap {
    /// The YAML's content.
    pub info: RosMapInfo,
    /// The image's path as opened.
    pub image_path: PathBuf,
    /// The cells.
    pub grid: OccupancyGrid,
}

impl RosMap {
    /// Reads `map.yaml` and its image; unknown cells as `unknown` says.
    pub fn load(yaml: &Path, unknown: UnknownCells) -> Result<RosMap, InputError> {
        let file = yaml.display().to_string();
        let bytes = read_bounded(yaml, MAX_YAML_BYTES)
            .map_err(|e| InputError::new(&file, "-", format!("cannot read the file: {e}")))?;
        let text = String::from_utf8(bytes)
            .map_err(|_| InputError::new(&file, "-", "is not UTF-8 text"))?;
        let info = RosMapInfo::parse(&text, &file)?;
        let image_path = if info.image.is_absolute() {
            info.image.clone()
        } else {
            yaml.parent().unwrap_or(Path::new(".")).join(&info.image)
        };
        let image_file = image_path.display().to_string();
        let bytes = read_bounded(&image_path, MAX_IMAGE_BYTES).map_err(|e| {
            InputError::new(&file, "image", format!("cannot read {image_file}: {e}"))
        })?;
        let grid = OccupancyGrid::from_image(&bytes, &image_file, &info, unknown)?;
        info.check_extent(&file, grid.width, grid.height)?;
        Ok(RosMap {
            info,
            image_path,
            grid,
        })
    }

    /// A cell-corner coordinate `(u, v)` (cells from the lower-left corner) in the map frame.
    pub fn to_world(&self, u: f64, v: f64) -> Vec3 {
        let [x, y, yaw] = self.info.origin;
        let (s, c) = yaw.sin_cos();
        let (u, v) = (u * self.info.resolution, v * self.info.resolution);
        Vec3::new(x + c * u - s * v, y + s * u + c * v, 0.0)
    }

    /// The corners of a rectangle of cells, counter-clockwise, in the map frame.
    pub fn corners(&self, r: &CellRectangle) -> [Vec3; 4] {
        let h = self.grid.height as f64;
        let (u0, u1) = (r.c0 as f64, r.c1 as f64);
        let (v0, v1) = (h - r.r1 as f64, h - r.r0 as f64);
        [
            self.to_world(u0, v0),
            self.to_world(u1, v0),
            self.to_world(u1, v1),
            self.to_world(u0, v1),
        ]
    }

    /// The whole image's outline (the workspace boundary), counter-clockwise.
    pub fn outline(&self) -> [Vec3; 4] {
        self.corners(&CellRectangle {
            c0: 0,
            c1: self.grid.width,
            r0: 0,
            r1: self.grid.height,
        })
    }
}

impl RosMapInfo {
    /// Parses the `map_server` keys (see the module's documentation); `file` names the YAML in
    /// errors.
    pub fn parse(text: &str, file: &str) -> Result<RosMapInfo, InputError> {
        let y = MapYaml {
            entries: flat_yaml(text, file)?,
            file,
        };
        let image = match y.get("image") {
            Some(YamlValue::Scalar(s)) if !s.is_empty() => PathBuf::from(s),
            Some(_) => return Err(y.err("image", "expected a file name")),
            None => return Err(y.err("image", "missing (map_server needs it)")),
        };
        let resolution = y.number("resolution", None)?;
        let (lo, hi) = RESOLUTION_RANGE;
        if !(lo..=hi).contains(&resolution) {
            return Err(y.err(
                "resolution",
                format!("is {resolution}, expected metres per cell from {lo:e} to {hi:e}"),
            ));
        }
        let origin = y.origin()?;
        let negate = y.number("negate", Some(0.0))?;
        if negate != 0.0 && negate != 1.0 {
            return Err(y.err("negate", format!("is {negate}, expected 0 or 1")));
        }
        let occupied_thresh = y.number("occupied_thresh", Some(0.65))?;
        let free_thresh = y.number("free_thresh", Some(0.196))?;
        if !(0.0..=1.0).contains(&free_thresh)
            || !(0.0..=1.0).contains(&occupied_thresh)
            || free_thresh > occupied_thresh
        {
            return Err(y.err("free_thresh", format!("free_thresh = {free_thresh} and occupied_thresh = {occupied_thresh}: expected 0 ≤ free_thresh ≤ occupied_thresh ≤ 1")));
        }
        y.mode()?;
        Ok(RosMapInfo {
            image,
            resolution,
            origin,
            negate: negate == 1.0,
            occupied_thresh,
            free_thresh,
        })
    }
}

/// A regular file's bytes, refused before reading when it is larger than `max` (or not a
/// regular file: `/dev/zero` or a pipe would be read without end).
fn read_bounded(path: &Path, max: u64) -> std::io::Result<Vec<u8>> {
    use std::io::Read;
    let refuse = |m: String| std::io::Error::new(std::io::ErrorKind::InvalidInput, m);
    let f = std::fs::File::open(path)?;
    let meta = f.metadata()?;
    if !meta.is_file() {
        return Err(refuse("not a regular file".into()));
    }
    if meta.len() > max {
        return Err(refuse(format!(
            "{} bytes, more than the {max} an import reads",
            meta.len()
        )));
    }
    let mut bytes = Vec::with_capacity(meta.len() as usize);
    f.take(max + 1).read_to_end(&mut bytes)?;
    if bytes.len() as u64 > max {
        return Err(refuse(format!("more than the {max} bytes an import reads")));
    }
    Ok(bytes)
}

impl RosMapInfo {
    /// Refuses a map whose corners, `origin + (width, height) · resolution`, lie beyond
    /// [`crate::scenario::MAX_COORDINATE`]: the scenario it makes would not load.
    pub fn check_extent(&self, file: &str, width: usize, height: usize) -> Result<(), InputError> {
        let limit = crate::scenario::MAX_COORDINATE;
        let span = (width as f64).hypot(height as f64) * self.resolution;
        let reach = self.origin[0].abs().max(self.origin[1].abs()) + span;
        if !(reach <= limit) {
            return Err(InputError::new(
                file,
                "origin",
                format!("origin ({}, {}) with {width} x {height} cells of {} m reaches {reach:.3e} m, beyond the {limit:e} m coordinates a scenario may have", self.origin[0], self.origin[1], self.resolution),
            ));
        }
        Ok(())
    }
}

/// The parsed `key: value` lines of a map.yaml, and the file's name for errors.
struct MapYaml<'a> {
    entries: Vec<(String, YamlValue)>,
    file: &'a str,
}

impl MapYaml<'_> {
    fn get(&self, key: &str) -> Option<&YamlValue> {
        self.entries.iter().find(|(k, _)| k == key).map(|(_, v)| v)
    }

    fn err(&self, field: impl Into<String>, message: impl Into<String>) -> InputError {
        InputError::new(self.file, field, message)
    }

    /// A finite number (`default` when absent; required when `None`).
    fn number(&self, key: &str, default: Option<f64>) -> Result<f64, InputError> {
        match self.get(key) {
            None => default.ok_or_else(|| self.err(key, "missing (map_server needs it)")),
            Some(YamlValue::Scalar(s)) => self.parse_number(key, s),
            Some(YamlValue::List(_)) => Err(self.err(key, "is a list, expected a number")),
        }
    }

    fn parse_number(&self, field: &str, s: &str) -> Result<f64, InputError> {
        s.parse::<f64>()
            .ok()
            .filter(|v| v.is_finite())
            .ok_or_else(|| self.err(field, format!("`{s}` is not a number")))
    }

    /// `origin: [x, y, yaw]`.
    fn origin(&self) -> Result<[f64; 3], InputError> {
        match self.get("origin") {
            Some(YamlValue::List(v)) if v.len() == 3 => {
                let mut o = [0.0; 3];
                for (k, s) in v.iter().enumerate() {
                    o[k] = self.parse_number(&format!("origin[{k}]"), s)?;
                }
                Ok(o)
            }
            Some(_) => Err(self.err("origin", "expected [x, y, yaw]")),
            None => Err(self.err("origin", "missing (map_server needs it)")),
        }
    }

    /// `mode`: `trinary` (the default) or `scale`, which read the same way here.
    fn mode(&self) -> Result<(), InputError> {
        match self.get("mode") {
            None => Ok(()),
            Some(YamlValue::Scalar(m)) if m == "trinary" || m == "scale" => Ok(()),
            Some(YamlValue::Scalar(m)) => Err(self.err(
                "mode",
                format!("`{m}` is not supported (coplan reads `trinary` and `scale` maps)"),
            )),
            Some(YamlValue::List(_)) => Err(self.err("mode", "expected a word")),
        }
    }
}

/// A value of the flat YAML subset.
#[derive(Clone, Debug, PartialEq)]
enum YamlValue {
    Scalar(String),
    List(Vec<String>),
}

/// The top-level `key: value` entries of a map.yaml, read with a YAML parser (`yaml-rust2`'s
/// event parser, linear in the text): the first document must be a mapping whose values are
/// scalars or lists of scalars, as map_server's are. Refused, each with the key or line named:
/// text that is not YAML, a document that is not a mapping, a nested mapping or list, an alias
/// (never expanded: a few bytes of aliases can stand for gigabytes), a key given twice.
fn flat_yaml(text: &str, file: &str) -> Result<Vec<(String, YamlValue)>, InputError> {
    use yaml_rust2::parser::{Event, Parser};
    let mut parser = Parser::new_from_str(text);
    let mut next = || -> Result<(Event, usize), InputError> {
        parser
            .next_token()
            .map(|(e, m)| (e, m.line()))
            .map_err(|e| {
                let at = format!("line {}", e.marker().line());
                InputError::new(file, at, format!("not YAML: {}", e.info()))
            })
    };
    let at = |line: usize| format!("line {line}");
    // the stream's start, the first document's start and its mapping
    loop {
        match next()? {
            (Event::StreamStart | Event::DocumentStart, _) => {}
            (Event::MappingStart(..), _) => break,
            (Event::StreamEnd, _) => return Ok(Vec::new()),
            (_, line) => {
                return Err(InputError::new(
                    file,
                    at(line),
                    "expected `key: value` entries (map_server's map.yaml is a flat mapping)",
                ))
            }
        }
    }
    let mut out: Vec<(String, YamlValue)> = Vec::new();
    let mut seen = std::collections::HashSet::new();
    loop {
        let key = match next()? {
            (Event::MappingEnd, _) => return Ok(out),
            (Event::Scalar(key, ..), _) => key,
            (_, line) => return Err(InputError::new(file, at(line), "expected a key (a word)")),
        };
        let value = match next()? {
            (Event::Scalar(v, ..), _) => YamlValue::Scalar(v.trim().to_string()),
            (Event::SequenceStart(..), _) => YamlValue::List(scalar_list(&mut next, file, &key)?),
            (Event::Alias(_), _) => {
                return Err(InputError::new(
                    file,
                    key,
                    "an alias (`*name`): write the value itself",
                ))
            }
            _ => {
                let m = "a nested mapping: expected a number, a word or a list (map_server's map.yaml is flat)";
                return Err(InputError::new(file, key, m));
            }
        };
        if !seen.insert(key.clone()) {
            return Err(InputError::new(file, key, "appears twice"));
        }
        out.push((key, value));
    }
}

/// The scalars of a list up to its end (after its `SequenceStart`); `key` names it in errors.
fn scalar_list(
    next: &mut impl FnMut() -> Result<(yaml_rust2::parser::Event, usize), InputError>,
    file: &str,
    key: &str,
) -> Result<Vec<String>, InputError> {
    use yaml_rust2::parser::Event;
    let mut items = Vec::new();
    loop {
        match next()?.0 {
            Event::SequenceEnd => return Ok(items),
            Event::Scalar(v, ..) => items.push(v.trim().to_string()),
            _ => {
                return Err(InputError::new(
                    file,
                    key,
                    "expected a list of numbers or words",
                ))
            }
        }
    }
}

/// A greyscale image: each pixel the sum of its colour samples, `max` the largest such sum.
struct GreyImage {
    width: usize,
    height: usize,
    max: u32,
    pixels: Vec<u32>,
}

/// PNG's eight-byte signature.
const PNG_SIGNATURE: &[u8] = b"\x89PNG\r\n\x1a\n";

/// Whether `width × height` is an image size an import accepts.
fn size_accepted(width: usize, height: usize) -> bool {
    width > 0 && height > 0 && width.saturating_mul(height) <= MAX_MAP_CELLS
}

impl GreyImage {
    /// A PNG image (the bytes start with its signature) or a Netpbm one (PGM, and PBM, PPM or
    /// PAM, which `map_server` reads too), decoded by the `image` crate.
    fn decode(bytes: &[u8], file: &str) -> Result<GreyImage, InputError> {
        let bad = |m: String| InputError::new(file, "-", m);
        if bytes.starts_with(PNG_SIGNATURE) {
            let decoder = image::codecs::png::PngDecoder::new(std::io::Cursor::new(bytes))
                .map_err(|e| bad(format!("not a readable PNG image: {e}")))?;
            GreyImage::from_decoder(decoder, None, file)
        } else {
            let decoder = image::codecs::pnm::PnmDecoder::new(bytes).map_err(|e| {
                bad(format!(
                    "not a PGM (or other Netpbm) or PNG image: {}",
                    first_line(&e)
                ))
            })?;
            let file_max = decoder.header().maximal_sample();
            GreyImage::from_decoder(decoder, Some(file_max), file)
        }
    }

    /// The pixels of a decoder, as `map_server` reads an image: each pixel the sum of its
    /// colour samples (a mean once divided by `max`, the samples' maximum times their count),
    /// alpha ignored. The dimensions are checked against [`MAX_MAP_CELLS`] from the header,
    /// before the pixels are decoded.
    ///
    /// **Samples as the file wrote them.** The decoder rescales a Netpbm file's samples of
    /// maximum `M` (`file_max`) to the full range `T` = 255 or 65535: `v' = round(v·T/M)` in
    /// single precision. Since `T/M ≥ 1` the map is one-to-one and `v = round(v'·M/T)` recovers
    /// the file's sample whenever `|v' − v·T/M|·M/T < 1/2`: always for 8-bit samples (the
    /// single-precision error is below 2e-5 there), and for 16-bit ones when `M ≤ 64528`
    /// (the error is below 0.008 of a level); above that the value is within one level in
    /// 65535 of the file's. So a pixel's occupancy is the exact `(M − v)/M` of the file, not the
    /// rescaled one, whatever `M`. A sample above `M` (which the format forbids) is clamped to
    /// `M` by the decoder.
    fn from_decoder(
        decoder: impl image::ImageDecoder,
        file_max: Option<u32>,
        file: &str,
    ) -> Result<GreyImage, InputError> {
        use image::ColorType;
        let bad = |m: String| InputError::new(file, "-", m);
        let (w, h) = decoder.dimensions();
        let (width, height) = (w as usize, h as usize);
        if !size_accepted(width, height) {
            return Err(bad(format!(
                "{width} x {height} pixels: expected 1 to {MAX_MAP_CELLS} cells"
            )));
        }
        let colour = decoder.color_type();
        let colours = match colour {
            ColorType::L8 | ColorType::La8 | ColorType::L16 | ColorType::La16 => 1,
            ColorType::Rgb8 | ColorType::Rgba8 | ColorType::Rgb16 | ColorType::Rgba16 => 3,
            other => return Err(bad(format!("pixels of type {other:?} are not supported"))),
        };
        let wide = colour.bytes_per_pixel() / colour.channel_count() == 2;
        let pixel_bytes = usize::from(colour.bytes_per_pixel());
        let mut buf = vec![0u8; width * height * pixel_bytes];
        decoder.read_image(&mut buf).map_err(|e| match e {
            image::ImageError::IoError(e) if e.kind() == std::io::ErrorKind::UnexpectedEof => bad(
                format!("the image ends before its {width} x {height} pixels"),
            ),
            e => bad(format!("cannot decode the image: {}", first_line(&e))),
        })?;
        let decoded_max: u32 = if wide { 65535 } else { 255 };
        let file_max = file_max.unwrap_or(decoded_max);
        let as_written = |v: u32| -> u32 {
            if file_max == decoded_max {
                v
            } else {
                (f64::from(v) * f64::from(file_max) / f64::from(decoded_max)).round() as u32
            }
        };
        let sample = |px: &[u8], k: usize| -> u32 {
            if wide {
                u32::from(u16::from_ne_bytes([px[2 * k], px[2 * k + 1]]))
            } else {
                u32::from(px[k])
            }
        };
        let pixels = buf
            .chunks_exact(pixel_bytes)
            .map(|px| (0..colours).map(|k| as_written(sample(px, k))).sum())
            .collect();
        Ok(GreyImage {
            width,
            height,
            max: file_max * colours as u32,
            pixels,
        })
    }

    /// `map_server`'s trinary decision per pixel.
    fn occupancy(&self, info: &RosMapInfo, unknown: UnknownCells) -> OccupancyGrid {
        let m = f64::from(self.max);
        let occupied = self
            .pixels
            .iter()
            .map(|&v| {
                let v = f64::from(v);
                let p = if info.negate { v / m } else { (m - v) / m };
                if p > info.occupied_thresh {
                    true
                } else if p < info.free_thresh {
                    false
                } else {
                    unknown == UnknownCells::Obstacle
                }
            })
            .collect();
        OccupancyGrid {
            width: self.width,
            height: self.height,
            occupied,
        }
    }
}

/// A decoder's message on one line (errors are printed one to a line).
fn first_line(e: &image::ImageError) -> String {
    e.to_string().lines().next().unwrap_or_default().to_string()
}

impl OccupancyGrid {
    /// The cells of a PNG or Netpbm image (PNG when the bytes start with its signature; `file`
    /// names it in errors) as `map_server` reads them with `info`'s thresholds.
    pub fn from_image(
        bytes: &[u8],
        file: &str,
        info: &RosMapInfo,
        unknown: UnknownCells,
    ) -> Result<OccupancyGrid, InputError> {
        Ok(GreyImage::decode(bytes, file)?.occupancy(info, unknown))
    }

    /// The grid with `k × k` blocks merged: a block is occupied when any of its cells is (the
    /// last row and column of blocks may be smaller). `k = 1` is the grid itself.
    pub fn coarsened(&self, k: usize) -> OccupancyGrid {
        let k = k.max(1);
        let (w, h) = (self.width.div_ceil(k), self.height.div_ceil(k));
        let mut occupied = vec![false; w * h];
        for r in 0..self.height {
            for c in 0..self.width {
                if self.occupied[r * self.width + c] {
                    occupied[(r / k) * w + c / k] = true;
                }
            }
        }
        OccupancyGrid {
            width: w,
            height: h,
            occupied,
        }
    }

    /// Disjoint rectangles whose union is exactly the occupied cells (see the module's
    /// documentation).
    pub fn occupied_rectangles(&self) -> Vec<CellRectangle> {
        let mut done: Vec<CellRectangle> = Vec::new();
        // rectangles still growing downwards, keyed by their columns
        let mut open: Vec<CellRectangle> = Vec::new();
        for r in 0..self.height {
            let row = &self.occupied[r * self.width..(r + 1) * self.width];
            let mut runs = Vec::new();
            let mut c = 0;
            while c < self.width {
                if row[c] {
                    let c0 = c;
                    while c < self.width && row[c] {
                        c += 1;
                    }
                    runs.push((c0, c));
                } else {
                    c += 1;
                }
            }
            // `open` and `runs` are both sorted by first column: one merge pass (a rectangle
            // continues when a run has exactly its columns)
            let mut next = Vec::with_capacity(runs.len());
            let mut previous = std::mem::take(&mut open).into_iter().peekable();
            for (c0, c1) in runs {
                while previous.peek().is_some_and(|o| o.c0 < c0) {
                    done.extend(previous.next());
                }
                match previous.next_if(|o| o.c0 == c0 && o.c1 == c1) {
                    Some(mut o) => {
                        o.r1 = r + 1;
                        next.push(o);
                    }
                    None => next.push(CellRectangle {
                        c0,
                        c1,
                        r0: r,
                        r1: r + 1,
                    }),
                }
            }
            done.extend(previous);
            open = next;
        }
        done.append(&mut open);
        done.sort_by_key(|o| (o.r0, o.c0));
        done
    }
}

impl RosMap {
    /// The obstacles' rectangles in cells of the map (after merging `coarsen × coarsen`
    /// blocks, see [`OccupancyGrid::coarsened`]).
    pub fn obstacle_rectangles(&self, coarsen: usize) -> Vec<CellRectangle> {
        let k = coarsen.max(1);
        let (w, h) = (self.grid.width, self.grid.height);
        self.grid
            .coarsened(k)
            .occupied_rectangles()
            .into_iter()
            .map(|r| CellRectangle {
                c0: r.c0 * k,
                c1: (r.c1 * k).min(w),
                r0: r.r0 * k,
                r1: (r.r1 * k).min(h),
            })
            .collect()
    }

    /// The `[world]` table of a scenario: `boundary` (the image's outline) and one
    /// `[[world.obstacles]]` polygon per rectangle, named `PREFIX-1`, `PREFIX-2`, ...
    pub fn world_table(&self, rects: &[CellRectangle], prefix: &str) -> toml::Table {
        let point = |p: &Vec3| toml::Value::Array(vec![p.x.into(), p.y.into()]);
        let polygon = |corners: &[Vec3; 4]| toml::Value::Array(corners.iter().map(point).collect());
        let obstacles = rects
            .iter()
            .enumerate()
            .map(|(i, r)| {
                let mut t = toml::Table::new();
                t.insert("name".into(), format!("{prefix}-{}", i + 1).into());
                t.insert("polygon".into(), polygon(&self.corners(r)));
                toml::Value::Table(t)
            })
            .collect();
        let mut world = toml::Table::new();
        world.insert("boundary".into(), polygon(&self.outline()));
        world.insert("obstacles".into(), toml::Value::Array(obstacles));
        world
    }
}

/// `base` (a scenario's TOML text, `file` naming it) with the map's obstacles appended to
/// `[[world.obstacles]]` and its outline as `world.boundary` unless the scenario gives a
/// boundary. The result is checked by loading it as a scenario.
pub fn merge_into_scenario(
    base: &str,
    file: &str,
    world: toml::Table,
) -> Result<String, InputError> {
    let mut doc: toml::Table = base.parse().map_err(|e: toml::de::Error| {
        InputError::new(file, "-", format!("TOML syntax error: {}", e.message()))
    })?;
    let entry = doc
        .entry("world")
        .or_insert_with(|| toml::Value::Table(toml::Table::new()));
    let toml::Value::Table(target) = entry else {
        return Err(InputError::new(file, "world", "is not a table"));
    };
    let has_boundary = target.contains_key("boundary") || target.contains_key("boundary_box");
    for (key, value) in world {
        match (key.as_str(), target.get_mut(&key)) {
            ("boundary", _) if has_boundary => {}
            ("obstacles", Some(toml::Value::Array(existing))) => {
                if let toml::Value::Array(new) = value {
                    existing.extend(new);
                }
            }
            ("obstacles", Some(_)) => {
                return Err(InputError::new(
                    file,
                    "world.obstacles",
                    "is not an array of tables",
                ))
            }
            _ => {
                target.insert(key, value);
            }
        }
    }
    let text = toml::to_string(&doc).expect("a TOML table serializes");
    crate::scenario::Scenario::from_str(&text, file, false)?;
    Ok(text)
}

/// What [`import`] makes of a map.
pub struct Imported {
    /// The scenario text (TOML): the map's `[world]` alone, or merged into the given scenario.
    pub text: String,
    /// The map read.
    pub map: RosMap,
    /// The obstacle rectangles written.
    pub obstacles: usize,
}

/// `coplan import-map` as a library call: the map at `yaml` (unknown cells as `unknown`,
/// `coarsen × coarsen` cells merged first, obstacles named `prefix` and a number) as a
/// `[world]` table, merged into `into` (a scenario's text and its file name) when given.
/// Refused: `coarsen` 0, more than [`MAX_MAP_OBSTACLES`] rectangles, and everything
/// [`RosMap::load`] and [`merge_into_scenario`] refuse.
pub fn import(
    yaml: &Path,
    unknown: UnknownCells,
    coarsen: usize,
    prefix: &str,
    into: Option<(&str, &str)>,
) -> Result<Imported, InputError> {
    let file = yaml.display().to_string();
    if coarsen == 0 {
        return Err(InputError::new(&file, "coarsen", "must be at least 1"));
    }
    let map = RosMap::load(yaml, unknown)?;
    let rects = map.obstacle_rectangles(coarsen);
    if rects.len() > MAX_MAP_OBSTACLES {
        return Err(InputError::new(
            &file,
            "image",
            format!(
                "{} obstacle rectangles, more than the {MAX_MAP_OBSTACLES} an import writes; --coarsen K merges K x K cells first",
                rects.len()
            ),
        ));
    }
    let world = map.world_table(&rects, prefix);
    let text = match into {
        Some((base, base_file)) => merge_into_scenario(base, base_file, world)?,
        None => {
            let mut doc = toml::Table::new();
            doc.insert("world".into(), toml::Value::Table(world));
            toml::to_string(&doc).expect("a TOML table serializes")
        }
    };
    Ok(Imported {
        text,
        map,
        obstacles: rects.len(),
    })
}

#[cfg(test)]
mod tests {
    use super::GreyImage;

    /// A binary PGM of maximum `max` whose pixels are `0, 1, …, max`.
    fn every_level(max: u32) -> Vec<u8> {
        let mut pgm = format!("P5\n{} 1\n{max}\n", max + 1).into_bytes();
        for v in 0..=max {
            if max < 256 {
                pgm.push(v as u8);
            } else {
                pgm.extend((v as u16).to_be_bytes());
            }
        }
        pgm
    }

    /// The decoder rescales samples to the full range; every sample of the file is recovered
    /// exactly for every 8-bit maximum and for 16-bit maxima up to 64528, and to within one
    /// level above (what `GreyImage::from_decoder`'s comment claims).
    #[test]
    fn every_sample_of_the_file_is_recovered_from_the_decoders_rescaled_one() {
        let mut maxima: Vec<u32> = (1..=255).collect();
        maxima.extend((256..=64528).step_by(997));
        maxima.extend([257, 4095, 32767, 64527, 64528, 64529, 65000, 65534, 65535]);
        for max in maxima {
            let image = GreyImage::decode(&every_level(max), "t.pgm").unwrap();
            assert_eq!(image.max, max);
            for (v, &got) in image.pixels.iter().enumerate() {
                let off = (i64::from(got) - v as i64).abs();
                let bound = if max <= 64528 { 0 } else { 1 };
                assert!(off <= bound, "maximum {max}: sample {v} read as {got}");
            }
        }
    }
}
