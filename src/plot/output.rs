//! Where figures go: every figure is drawn into an RGB buffer in memory first, then written as
//! a PNG file, so a failure never leaves a half-drawn file behind.

use std::path::Path;

use plotters::coord::Shift;
use plotters::prelude::*;

use super::font;
use super::types::PlotError;

/// The drawing area of a whole in-memory image.
pub(crate) type Area<'a> = DrawingArea<BitMapBackend<'a>, Shift>;

/// The path named by errors of in-memory rendering.
pub(crate) const MEMORY: &str = "<in-memory buffer>";

/// The largest accepted image side (pixels).
const MAX_SIDE: u32 = 16_384;

/// Checks an image size against a minimum that leaves room for the layout.
pub(crate) fn check_size(path: &Path, size: (u32, u32), min: (u32, u32)) -> Result<(), PlotError> {
    if size.0 < min.0 || size.1 < min.1 || size.0 > MAX_SIDE || size.1 > MAX_SIDE {
        return Err(PlotError::InvalidFigure {
            path: path.to_path_buf(),
            reason: format!(
                "image size {}x{} px is outside {}x{} ..= {MAX_SIDE}x{MAX_SIDE} px",
                size.0, size.1, min.0, min.1
            ),
        });
    }
    Ok(())
}

/// Draws onto a white `size` image in memory; returns the pixels as RGB bytes, row-major from
/// the top-left corner (`3 * width * height` bytes).
pub(crate) fn draw_to_buffer<F>(path: &Path, size: (u32, u32), draw: F) -> Result<Vec<u8>, PlotError>
where
    F: FnOnce(&Area<'_>) -> Result<(), String>,
{
    let failed = |reason: String| PlotError::Draw { path: path.to_path_buf(), reason };
    font::ensure_registered().map_err(failed)?;
    let mut buffer = vec![255u8; 3 * size.0 as usize * size.1 as usize];
    {
        let root = BitMapBackend::with_buffer(&mut buffer, size).into_drawing_area();
        draw(&root).map_err(failed)?;
        root.present().map_err(|e| failed(e.to_string()))?;
    }
    Ok(buffer)
}

/// Writes RGB bytes of a `size` image as a PNG file at `path` (whose name must end in `.png`).
pub(crate) fn write_png(path: &Path, size: (u32, u32), rgb: &[u8]) -> Result<(), PlotError> {
    let failed = |reason: String| PlotError::Write { path: path.to_path_buf(), reason };
    let is_png = path.extension().and_then(|e| e.to_str()).is_some_and(|e| e.eq_ignore_ascii_case("png"));
    if !is_png {
        return Err(failed("the file name must end in .png".into()));
    }
    // The encoder's own errors print as Rust debug text (`ImageError(IoError(Os { .. }))`): check
    // the folder and open the file first, so that the usual failures read as one sentence.
    let parent = path.parent().filter(|p| !p.as_os_str().is_empty()).unwrap_or(Path::new("."));
    if !parent.is_dir() {
        return Err(failed(format!("the folder {} does not exist", parent.display())));
    }
    std::fs::File::create(path).map_err(|e| failed(e.to_string()))?;
    let encoder = |_| failed("the PNG encoder could not write the image".into());
    let mut backend = BitMapBackend::new(path, size);
    backend.blit_bitmap((0, 0), size, rgb).map_err(encoder)?;
    backend.present().map_err(encoder)
}

/// Converts a plotters drawing error into the message of a [`PlotError::Draw`].
pub(crate) fn drawing<E: std::error::Error + Send + Sync>(e: DrawingAreaErrorKind<E>) -> String {
    e.to_string()
}
