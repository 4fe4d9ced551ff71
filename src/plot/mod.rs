//! Every PNG qgail draws, headless (plotters' bitmap backend) with an embedded DejaVu Sans
//! font (assets/fonts), so no system font library is needed.
//!
//! - [`curves`]: a run's learning curve (`learning_curve.png`).
//! - [`charts`]: multi-panel figures with bands, reference levels and insets (the paper's
//!   figures in `reproduce`).
//! - [`sensing`]: values against the number of qubits (`qgail sensor scaling`).
//! - [`style`], [`legend`], [`layout`]: the one look every figure shares (tick labels,
//!   grid, fonts, bands), legends in their own column, and the panel grid's arithmetic.
//!
//! The robustness figure of `device` draws with the same font through [`register_font`].

pub mod charts;
pub mod curves;
pub mod layout;
pub mod legend;
pub mod sensing;
pub mod style;

use std::sync::Once;

use plotters::style::FontStyle;

static FONT: &[u8] = include_bytes!("../../assets/fonts/DejaVuSans.ttf");
static REGISTER: Once = Once::new();

/// Register the embedded font once (every figure calls this before drawing).
pub fn register_font() {
    REGISTER.call_once(|| {
        // The font is embedded at compile time; failure would be a build defect.
        plotters::style::register_font("sans-serif", FontStyle::Normal, FONT)
            .map_err(|_| ())
            .expect("embedded DejaVu Sans is a valid TTF");
    });
}

/// Draw a `size` (width, height) PNG with `draw` into memory, then write it to `path` with
/// the library's one writer ([`qgail_core::output::write`]: atomically, or straight through
/// a special file), so that a failure (a full disk) never leaves a truncated PNG behind.
pub fn save_png(
    path: &std::path::Path,
    size: (u32, u32),
    draw: impl for<'a> FnOnce(
        plotters::drawing::DrawingArea<plotters::backend::BitMapBackend<'a>, plotters::coord::Shift>,
    ) -> anyhow::Result<()>,
) -> anyhow::Result<()> {
    use plotters::drawing::IntoDrawingArea as _;
    let (w, h) = size;
    let mut rgb = vec![0u8; w as usize * h as usize * 3];
    draw(plotters::backend::BitMapBackend::with_buffer(&mut rgb, size).into_drawing_area())?;
    let mut bytes = Vec::new();
    let err = |e: png::EncodingError| anyhow::anyhow!("cannot encode {}: {e}", path.display());
    {
        let mut enc = png::Encoder::new(&mut bytes, w, h);
        enc.set_color(png::ColorType::Rgb);
        enc.set_depth(png::BitDepth::Eight);
        let mut writer = enc.write_header().map_err(err)?;
        writer.write_image_data(&rgb).map_err(err)?;
        writer.finish().map_err(err)?;
    }
    qgail_core::output::write_file(path, &bytes)
}

/// Whether `path` holds a whole PNG: the signature at its start and the `IEND` chunk at its
/// end (a truncated or emptied plot fails this, and is drawn again).
pub fn is_whole_png(path: &std::path::Path) -> bool {
    const SIGNATURE: &[u8] = b"\x89PNG\r\n\x1a\n";
    const IEND: &[u8] = b"\0\0\0\0IEND\xae\x42\x60\x82";
    std::fs::read(path).is_ok_and(|b| b.starts_with(SIGNATURE) && b.ends_with(IEND))
}
