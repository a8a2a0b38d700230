//! Figures of a plan: SVG (the map to scale, zones, trajectories, observation links, reachability
//! ellipses coloured by margin, attack witnesses), PNG rasterized from it with an embedded font,
//! and a self-contained animated HTML page.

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
