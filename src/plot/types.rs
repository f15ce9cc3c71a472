//! Types shared by every figure: overlay polylines and the error type.

use std::path::{Path, PathBuf};

pub use super::axes::PixelRect;

/// Where the parts of a panel landed in the image (absolute pixel coordinates), for checks of
/// the layout without reading pixels.
#[derive(Clone, Debug, PartialEq)]
pub struct PanelLayout {
    /// The plotting area (the data is drawn inside it, clipped to it).
    pub plot: PixelRect,
    /// The legend box, `None` without legend entries.
    pub legend: Option<PixelRect>,
    /// The legend's entries, in order.
    pub legend_labels: Vec<String>,
}

/// A polyline drawn over a figure, e.g. the outline of the box at its current pose (solid black)
/// or at its goal pose (dashed green).
#[derive(Clone, Debug, PartialEq)]
pub struct Outline {
    /// Vertices in plot coordinates (the same units as the figure's axes, e.g. metres). Points
    /// with a non-finite coordinate split the polyline.
    pub points: Vec<[f64; 2]>,
    /// Whether the last vertex joins back to the first.
    pub closed: bool,
    /// Line colour (RGB, 0-255).
    pub color: [u8; 3],
    /// Dashed instead of solid.
    pub dashed: bool,
    /// Legend entry; `None` leaves the outline out of the legend.
    pub label: Option<String>,
}

impl Outline {
    /// The vertices in drawing order, the first one repeated at the end when `closed`.
    pub fn path(&self) -> Vec<[f64; 2]> {
        let mut path = self.points.clone();
        if self.closed && self.points.len() > 2 {
            path.push(self.points[0]);
        }
        path
    }
}

/// A figure that could not be produced. Every variant names the output path (or
/// `<in-memory buffer>` when rendering into memory).
#[derive(Debug, thiserror::Error)]
pub enum PlotError {
    /// The figure description is inconsistent: mismatched lengths, non-finite or empty axis
    /// ranges, an index out of range, an image size too small to lay out, and the like.
    #[error("plot {}: invalid figure: {reason}", path.display())]
    InvalidFigure {
        /// The output path.
        path: PathBuf,
        /// What is wrong.
        reason: String,
    },
    /// Drawing failed inside plotters (e.g. the embedded font could not be loaded).
    #[error("plot {}: drawing failed: {reason}", path.display())]
    Draw {
        /// The output path.
        path: PathBuf,
        /// The underlying error.
        reason: String,
    },
    /// The PNG file could not be written (missing directory, no permission, a file name that
    /// does not end in `.png`, ...).
    #[error("plot {}: cannot write the PNG file: {reason}", path.display())]
    Write {
        /// The output path.
        path: PathBuf,
        /// The underlying error.
        reason: String,
    },
}

impl PlotError {
    /// The output path the error is about.
    pub fn path(&self) -> &Path {
        match self {
            PlotError::InvalidFigure { path, .. }
            | PlotError::Draw { path, .. }
            | PlotError::Write { path, .. } => path,
        }
    }
}
