//! PNG output: the SVG pictures ctbt draws, rendered by resvg (pure Rust,
//! no system libraries). Text uses the machine's fonts; where there are
//! none the shapes still render and the text is left out.

/// Pixels per SVG unit: twice the SVG size, so labels stay legible.
pub const SCALE: f32 = 2.0;

/// `svg` rendered to PNG bytes at `SCALE`.
pub fn svg_to_png(svg: &str) -> Result<Vec<u8>, String> {
    use resvg::{tiny_skia, usvg};
    let mut options = usvg::Options::default();
    let fonts = options.fontdb_mut();
    fonts.load_system_fonts();
    // fontdb maps `sans-serif` to Arial, often absent on Linux: fall back to
    // a sans face the machine has.
    let has = |name: &str| {
        fonts
            .faces()
            .any(|f| f.families.iter().any(|(family, _)| family == name))
    };
    if !has("Arial") {
        if let Some(family) = ["DejaVu Sans", "Liberation Sans", "Noto Sans", "FreeSans"]
            .into_iter()
            .find(|f| has(f))
        {
            fonts.set_sans_serif_family(family);
        }
    }
    let tree =
        usvg::Tree::from_str(svg, &options).map_err(|e| format!("the SVG did not parse: {e}"))?;
    let size = tree
        .size()
        .to_int_size()
        .scale_by(SCALE)
        .ok_or("the picture is empty")?;
    let mut pixmap = tiny_skia::Pixmap::new(size.width(), size.height())
        .ok_or_else(|| format!("a {}×{} picture is too large", size.width(), size.height()))?;
    resvg::render(
        &tree,
        tiny_skia::Transform::from_scale(SCALE, SCALE),
        &mut pixmap.as_mut(),
    );
    pixmap
        .encode_png()
        .map_err(|e| format!("PNG encoding failed: {e}"))
}
