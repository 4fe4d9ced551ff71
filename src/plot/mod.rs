//! Every PNG qgail draws, headless (plotters' bitmap backend) with an embedded DejaVu Sans
//! font (assets/fonts), so no system font library is needed.
//!
//! - [`curves`]: a run's learning curve (`learning_curve.png`).
//! - [`charts`]: multi-panel figures with bands, reference levels and insets (the paper's
//!   figures in `reproduce`).
//!
//! The robustness figure of `device` draws with the same font through [`register_font`].

pub mod charts;
pub mod curves;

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
