//! Figures of a plan: SVG (the map to scale, zones, trajectories, observation links, reachability
//! ellipses coloured by margin, attack witnesses), PNG rasterized from it with an embedded font,
//! and a self-contained animated HTML page.

pub mod html;
pub mod png;
pub mod svg;

use crate::geometry::Vec3;
use crate::plan::PlanFile;
use crate::scenario::Scenario;

/// Why a figure could not be made.
#[derive(Clone, Debug, thiserror::Error)]
pub enum RenderError {
    #[error("unknown figure type `.{0}` (expected .svg, .png or .html)")]
    UnknownType(String),
    #[error("the PNG width must be positive")]
    ZeroWidth,
    #[error("the SVG has no width (a renderer bug)")]
    NoWidth,
    #[error("rasterizing the SVG: {0}")]
    Raster(String),
}

/// The figure for an output path, chosen by its extension (`svg`, `png`, `html`); `attacks` are
/// witness paths drawn dashed.
pub fn figure(
    s: &Scenario,
    plan: &PlanFile,
    attacks: &[Vec<Vec3>],
    extension: &str,
) -> Result<Vec<u8>, RenderError> {
    figure_sized(s, plan, attacks, extension, None)
}

/// [`figure`] with the PNG's width in pixels (default: twice the SVG's width).
pub fn figure_sized(
    s: &Scenario,
    plan: &PlanFile,
    attacks: &[Vec<Vec3>],
    extension: &str,
    png_width: Option<u32>,
) -> Result<Vec<u8>, RenderError> {
    match extension {
        "svg" => Ok(svg::render_with_attacks(s, plan, attacks).into_bytes()),
        "png" => png::svg_to_png_width(&svg::render_with_attacks(s, plan, attacks), png_width),
        "html" => Ok(html::render(s, plan).into_bytes()),
        other => Err(RenderError::UnknownType(other.to_string())),
    }
}
