//! Image files (contract, `spotcal detect`): PNG, TIFF, PGM, BMP, JPEG; 8 or 16 bit.

use std::path::Path;

use super::IoError;

/// Read and decode an image file (PNG, TIFF, PGM, BMP, JPEG; 8 or 16 bit; colour is
/// converted to gray).
pub fn read_frame(path: &Path) -> Result<spotcal_spots::Frame, IoError> {
    let bytes = super::read_bytes(path)?;
    spotcal_spots::Frame::decode(&bytes).map_err(|e| IoError::Parse {
        path: path.to_owned(),
        message: e.to_string(),
    })
}
