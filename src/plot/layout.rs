//! The arithmetic of a multi-panel figure's layout: how many rows its panels take, how
//! large each panel is (a plotting area plus its legend column, taller when a legend needs
//! it) and how large the whole PNG is.

/// The width of a panel's plotting area, axes' labels included (pixels).
pub const PLOT_W: u32 = 540;
/// The height of a panel, its caption included, when its legend fits (pixels).
pub const PANEL_H: u32 = 420;
/// The height of the figure's title band (pixels).
pub const TITLE_H: u32 = 44;
/// Where a legend starts below its panel's caption (pixels).
pub const LEGEND_TOP: i32 = 12;
/// The space between a legend and the inset under it (pixels).
pub const INSET_GAP: i32 = 14;
/// The narrowest legend column of a figure with an inset (the inset is drawn in it).
pub const INSET_SIDE_WIDTH: u32 = 280;
/// What a panel needs besides its legend: the caption above it and a margin below.
const PANEL_CHROME: u32 = 60;

/// The grid of a figure: `rows × cols` panels, each `panel_w × panel_h`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Grid {
    pub rows: usize,
    pub cols: usize,
    pub panel_w: u32,
    pub panel_h: u32,
}

impl Grid {
    /// `n` panels in `cols` columns (at least one of each), each with a legend column
    /// `side_w` wide whose tallest legend is `legend_h` pixels.
    pub fn new(n: usize, cols: usize, side_w: u32, legend_h: i32) -> Self {
        let cols = cols.max(1);
        let legend_h = legend_h.max(0) as u32 + LEGEND_TOP as u32;
        Self {
            rows: n.div_ceil(cols).max(1),
            cols,
            panel_w: PLOT_W + side_w,
            panel_h: PANEL_H.max(legend_h + PANEL_CHROME),
        }
    }

    /// The PNG's size: the panels under the title band, at least `title_w` wide (plus a
    /// margin) so that the title is never cut.
    pub fn size(&self, title_w: u32) -> (u32, u32) {
        let w = (self.panel_w * self.cols as u32).max(title_w + 40);
        (w, self.panel_h * self.rows as u32 + TITLE_H)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn panels_fill_rows_of_the_given_columns() {
        let g = Grid::new(6, 3, 200, 100);
        assert_eq!((g.rows, g.cols), (2, 3));
        assert_eq!((g.panel_w, g.panel_h), (PLOT_W + 200, PANEL_H));
        assert_eq!(g.size(0), (3 * (PLOT_W + 200), 2 * PANEL_H + TITLE_H));
        assert_eq!(Grid::new(7, 3, 200, 0).rows, 3);
        assert_eq!(Grid::new(0, 0, 200, 0).rows, 1);
        assert_eq!(Grid::new(1, 0, 200, 0).cols, 1);
    }

    #[test]
    fn a_tall_legend_makes_the_panel_taller_and_a_long_title_the_figure_wider() {
        let g = Grid::new(2, 2, 150, 600);
        assert_eq!(g.panel_h, 600 + LEGEND_TOP as u32 + PANEL_CHROME);
        assert_eq!(g.size(5000).0, 5040);
    }
}
