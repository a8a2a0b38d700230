//! Figures of a plan: SVG (the map to scale, zones, trajectories, observation links, reachability
//! ellipses coloured by margin, attack witnesses), PNG rasterized from it with an embedded font,
//! and a self-contained animated HTML page.

/// The ten colours of the first ten agents (matplotlib's `tab10`, the Python plot's too).
const FIRST_COLOURS: [&str; 10] = [
    "#1f77b4", "#d62728", "#2ca02c", "#9467bd", "#ff7f0e", "#17becf", "#8c564b", "#e377c2",
    "#7f7f7f", "#bcbd22",
];

/// Agent `i`'s colour, distinct for every agent of a fleet: the ten of `tab10`, then hues a
/// golden angle apart at two lightnesses (with 12 robots, r1 and r11 were both blue).
pub(crate) fn agent_colour(i: usize) -> String {
    if let Some(c) = FIRST_COLOURS.get(i) {
        return (*c).to_string();
    }
    let k = i - FIRST_COLOURS.len();
    let hue = (k as f64 * 137.507_764 + 15.0) % 360.0;
    let lightness = if k % 2 == 0 { 0.38 } else { 0.55 };
    hsl_hex(hue, 0.7, lightness)
}

/// `#rrggbb` of a hue (degrees), saturation and lightness (both in [0, 1]).
fn hsl_hex(h: f64, s: f64, l: f64) -> String {
    let c = (1.0 - (2.0 * l - 1.0).abs()) * s;
    let x = c * (1.0 - ((h / 60.0) % 2.0 - 1.0).abs());
    let (r, g, b) = match (h / 60.0) as u32 {
        0 => (c, x, 0.0),
        1 => (x, c, 0.0),
        2 => (0.0, c, x),
        3 => (0.0, x, c),
        4 => (x, 0.0, c),
        _ => (c, 0.0, x),
    };
    let m = l - c / 2.0;
    let byte = |v: f64| ((v + m).clamp(0.0, 1.0) * 255.0).round() as u8;
    format!("#{:02x}{:02x}{:02x}", byte(r), byte(g), byte(b))
}

pub(crate) mod html;
#[cfg(feature = "png")]
pub mod png;
pub(crate) mod svg;

use crate::plan::PlanFile;
use crate::scenario::Scenario;
use crate::verify::attack::Witness;

/// Why a figure could not be made.
#[derive(Clone, Debug, thiserror::Error)]
pub enum RenderError {
    /// The output's extension is not .svg, .png or .html.
    #[error("unknown figure type `.{0}` (expected .svg, .png or .html)")]
    UnknownType(String),
    /// A PNG width of zero.
    #[error("the PNG width must be positive")]
    ZeroWidth,
    /// The SVG has no width.
    #[error("the SVG has no width (a renderer bug)")]
    NoWidth,
    /// The rasterizer failed.
    #[error("rasterizing the SVG: {0}")]
    Raster(String),
    /// A PNG from a build without the `png` feature.
    #[error(
        "this build has no PNG figures (built without the `png` feature); write .svg or .html"
    )]
    NoPng,
}

/// The figure for an output path, chosen by its extension (`svg`, `png`, `html`); `attacks` are
/// witness paths drawn dashed.
///
/// ```
/// let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR"));
/// let mut s = coplan::scenario::Scenario::from_file(&dir.join("scenarios/paper.toml")).unwrap();
/// let settings = coplan::solve::Settings::for_scenario(&s);
/// let planned = coplan::pipeline::plan(&mut s, &settings, None, 1e-4, |_| {}).unwrap();
/// let svg = coplan::render::figure(&s, &planned.file, &[], "svg").unwrap();
/// assert!(String::from_utf8(svg).unwrap().starts_with("<svg"));
/// ```
pub fn figure(
    s: &Scenario,
    plan: &PlanFile,
    attacks: &[Witness],
    extension: &str,
) -> Result<Vec<u8>, RenderError> {
    figure_sized(s, plan, attacks, extension, None)
}

/// [`figure`] with the PNG's width in pixels (default: twice the SVG's width).
pub fn figure_sized(
    s: &Scenario,
    plan: &PlanFile,
    attacks: &[Witness],
    extension: &str,
    png_width: Option<u32>,
) -> Result<Vec<u8>, RenderError> {
    match extension {
        "svg" => Ok(svg::render_with_attacks(s, plan, attacks).into_bytes()),
        #[cfg(feature = "png")]
        "png" => png::svg_to_png_width(&svg::render_with_attacks(s, plan, attacks), png_width),
        #[cfg(not(feature = "png"))]
        "png" => {
            let _ = png_width;
            Err(RenderError::NoPng)
        }
        "html" => Ok(html::render(s, plan, attacks).into_bytes()),
        other => Err(RenderError::UnknownType(other.to_string())),
    }
}
