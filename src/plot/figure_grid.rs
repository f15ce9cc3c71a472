//! Composite figures: several existing pictures in one PNG under a caption line, like the
//! report's multi-panel figures (a row of landscapes, or several descent figures stacked, one
//! per parameter value).

use std::path::Path;

use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, VPos};

use super::heatmap::{ColorScales, Heatmap, render_heatmap_row_scaled_to_buffer};
use super::output::{draw_to_buffer, drawing, write_png};
use super::sampler_figure::{SamplerFigure, render_sampler_figure_to_buffer};
use super::text::{self, Direction};
use super::theme::Theme;
use super::types::PlotError;

/// Height of the caption strip above a composite figure (pixels).
pub const FIGURE_CAPTION_HEIGHT: u32 = 44;

/// The caption strip: `caption` centred on a white `width` x [`FIGURE_CAPTION_HEIGHT`] image,
/// in the figure-title size when it fits on one line, else wrapped onto two lines and set
/// smaller as far as it takes (measured with the font metrics, [`text::fit`]).
fn caption_strip(path: &Path, caption: &str, width: u32) -> Result<Vec<u8>, PlotError> {
    draw_to_buffer(path, (width, FIGURE_CAPTION_HEIGHT), |area| {
        area.fill(&WHITE).map_err(drawing)?;
        let theme = Theme::for_panel(450, 450);
        let fitted = text::fit(caption, &theme.title(), width.saturating_sub(20), 2, 8.0);
        let gap = 4;
        let line_h = text::height(&fitted.style) as i32;
        let n = fitted.lines.len() as i32;
        let mut y = (FIGURE_CAPTION_HEIGHT as i32 - (n * line_h + (n - 1) * gap)) / 2;
        for line in &fitted.lines {
            let at = (width as i32 / 2, y);
            text::draw(area, line, &fitted.style, at, (HPos::Center, VPos::Top), Direction::Right)?;
            y += line_h + gap;
        }
        Ok(())
    })
}

/// The error of an in-memory rendering, naming the output `path` instead.
fn at(e: PlotError, path: &Path) -> PlotError {
    let path = path.to_path_buf();
    match e {
        PlotError::InvalidFigure { reason, .. } => PlotError::InvalidFigure { path, reason },
        PlotError::Draw { reason, .. } => PlotError::Draw { path, reason },
        PlotError::Write { reason, .. } => PlotError::Write { path, reason },
    }
}

/// Writes `parts` (RGB images of the same `width`, each `3 * width * height` bytes) below the
/// caption strip as one PNG; returns the image size.
fn stack(path: &Path, caption: &str, width: u32, parts: Vec<Vec<u8>>) -> Result<(u32, u32), PlotError> {
    let mut rgb = caption_strip(path, caption, width)?;
    for p in parts {
        rgb.extend_from_slice(&p);
    }
    let height = (rgb.len() / (3 * width as usize)) as u32;
    write_png(path, (width, height), &rgb)?;
    Ok((width, height))
}

/// Renders heat maps side by side, each `panel` = (width, height) pixels, under a caption line,
/// as one PNG at `path`: the image is `maps.len() * panel.0` wide and `FIGURE_CAPTION_HEIGHT +
/// panel.1` high (returned). Each panel needs at least 240 x 180 pixels.
pub fn render_captioned_heatmap_row(
    path: &Path,
    caption: &str,
    maps: &[Heatmap],
    panel: (u32, u32),
) -> Result<(u32, u32), PlotError> {
    render_captioned_heatmap_row_scaled(path, caption, maps, panel, ColorScales::PerPanel)
}

/// [`render_captioned_heatmap_row`] with the colour scales `scales`: each panel its own, or one
/// range shared by every panel (for panels meant to be compared; say so in the caption).
pub fn render_captioned_heatmap_row_scaled(
    path: &Path,
    caption: &str,
    maps: &[Heatmap],
    panel: (u32, u32),
    scales: ColorScales,
) -> Result<(u32, u32), PlotError> {
    let width = panel.0.saturating_mul(maps.len() as u32);
    let row = render_heatmap_row_scaled_to_buffer(maps, (width, panel.1), scales).map_err(|e| at(e, path))?;
    stack(path, caption, width, vec![row])
}

/// Renders sampler figures stacked top to bottom, each `row` = (width, height) pixels, under a
/// caption line, as one PNG at `path`: the image is `row.0` wide and `FIGURE_CAPTION_HEIGHT +
/// figs.len() * row.1` high (returned). Each figure needs at least 600 x 200 pixels.
pub fn render_sampler_figure_stack(
    path: &Path,
    caption: &str,
    figs: &[SamplerFigure],
    row: (u32, u32),
) -> Result<(u32, u32), PlotError> {
    if figs.is_empty() {
        return Err(PlotError::InvalidFigure {
            path: path.to_path_buf(),
            reason: "no figure to draw".into(),
        });
    }
    let parts = figs
        .iter()
        .map(|f| render_sampler_figure_to_buffer(f, row).map_err(|e| at(e, path)))
        .collect::<Result<Vec<_>, _>>()?;
    stack(path, caption, row.0, parts)
}
