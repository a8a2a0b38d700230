//! PNG: the SVG figure rasterized by resvg with an embedded DejaVu Sans (no system fonts).

use super::RenderError;

/// DejaVu Sans (Bitstream Vera license, `assets/DejaVuSans-LICENSE.txt`).
static FONT: &[u8] = include_bytes!("../../assets/DejaVuSans.ttf");

/// Rasterizes `svg` to PNG bytes `width` pixels wide (default: twice the SVG's width), the
/// height in proportion.
pub fn svg_to_png_width(svg: &str, width: Option<u32>) -> Result<Vec<u8>, RenderError> {
    let w = svg_width(svg).ok_or(RenderError::NoWidth)?;
    let scale = match width {
        Some(px) if px > 0 => px as f32 / w,
        Some(_) => return Err(RenderError::ZeroWidth),
        None => 2.0,
    };
    svg_to_png(svg, scale)
}

fn svg_width(svg: &str) -> Option<f32> {
    svg.split("width=\"")
        .nth(1)?
        .split('"')
        .next()?
        .parse()
        .ok()
}

/// Rasterizes `svg` to PNG bytes, `scale` pixels per SVG unit.
pub fn svg_to_png(svg: &str, scale: f32) -> Result<Vec<u8>, RenderError> {
    use resvg::{tiny_skia, usvg};
    let mut opt = usvg::Options {
        font_family: "DejaVu Sans".into(),
        ..Default::default()
    };
    let db = opt.fontdb_mut();
    db.load_font_data(FONT.to_vec());
    db.set_sans_serif_family("DejaVu Sans");
    let tree =
        usvg::Tree::from_str(svg, &opt).map_err(|e| RenderError::Raster(format!("SVG: {e}")))?;
    let size = tree.size();
    let (w, h) = (
        (size.width() * scale).ceil() as u32,
        (size.height() * scale).ceil() as u32,
    );
    let mut pixmap =
        tiny_skia::Pixmap::new(w, h).ok_or(RenderError::Raster("empty figure".into()))?;
    pixmap.fill(tiny_skia::Color::WHITE);
    resvg::render(
        &tree,
        tiny_skia::Transform::from_scale(scale, scale),
        &mut pixmap.as_mut(),
    );
    pixmap
        .encode_png()
        .map_err(|e| RenderError::Raster(format!("PNG: {e}")))
}
