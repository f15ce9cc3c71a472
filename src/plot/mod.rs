//! Figures as PNG files: heat maps of cost landscapes over the pusher position and the
//! sampler's gradient-descent figure, in the style of the report's Figs. 1-16.
//!
//! A sink layer on plain data: it knows nothing of the dynamics, models or tasks; callers pass
//! numbers in plot coordinates with axis descriptions that carry the units. Text uses the
//! embedded DejaVu Sans font (no system font needed). Every figure is drawn in memory and then
//! written in one go; the `*_to_buffer` variants return the RGB pixels instead.

mod axes;
mod figure_grid;
mod font;
mod heatmap;
mod output;
mod overlay;
mod sampler_figure;
pub mod simple;
mod text;
mod theme;
mod ticks;
mod types;

pub use figure_grid::{
    FIGURE_CAPTION_HEIGHT, render_captioned_heatmap_row, render_captioned_heatmap_row_scaled,
    render_sampler_figure_stack,
};
pub use heatmap::{
    ColorScales, Heatmap, MASK_DARK_GREY, MASK_GREY, MaskClass, heatmap_row_layout, render_heatmap,
    render_heatmap_row, render_heatmap_row_scaled_to_buffer, render_heatmap_row_to_buffer,
    render_heatmap_to_buffer, shared_value_range,
};
pub use sampler_figure::{
    CostHistogram, SamplerFigure, render_sampler_figure, render_sampler_figure_to_buffer,
    sampler_figure_layout,
};
pub use types::{Outline, PanelLayout, PixelRect, PlotError};
