//! Pictures to files: an animated GIF (every browser and viewer plays it, and it needs no
//! codec) and a PNG still.

use std::io::Write;
use std::path::Path;

#[derive(Debug, thiserror::Error)]
#[error("{file}: {message}")]
pub struct WriteError {
    pub file: String,
    pub message: String,
}

fn failed(path: &Path) -> impl Fn(&dyn std::fmt::Display) -> WriteError + '_ {
    move |e| WriteError { file: path.display().to_string(), message: e.to_string() }
}

/// An animated GIF being written, one frame at a time.
pub struct Gif {
    encoder: gif::Encoder<std::io::BufWriter<std::fs::File>>,
    width: u16,
    height: u16,
    /// Each frame's delay, in hundredths of a second.
    delay: u16,
    path: std::path::PathBuf,
}

impl Gif {
    /// A GIF of `width` × `height` pixels at `fps` frames per second, looping.
    pub fn create(path: &Path, width: usize, height: usize, fps: f64) -> Result<Self, WriteError> {
        let fail = failed(path);
        let file = std::fs::File::create(path).map_err(|e| fail(&e))?;
        let (w, h) = (width as u16, height as u16);
        let mut encoder = gif::Encoder::new(std::io::BufWriter::new(file), w, h, &[]).map_err(|e| fail(&e))?;
        encoder.set_repeat(gif::Repeat::Infinite).map_err(|e| fail(&e))?;
        let delay = (100.0 / fps).round().clamp(2.0, 65535.0) as u16;
        Ok(Self { encoder, width: w, height: h, delay, path: path.to_path_buf() })
    }

    /// Appends one picture (`height` rows of `width` RGB pixels), its palette of 256 colours
    /// chosen for it.
    pub fn add(&mut self, rgb: &[u8]) -> Result<(), WriteError> {
        // Speed 10 of 1–30: a palette good enough for flat-shaded shapes at a few ms a frame.
        let mut frame = gif::Frame::from_rgb_speed(self.width, self.height, rgb, 10);
        frame.delay = self.delay;
        self.encoder.write_frame(&frame).map_err(|e| failed(&self.path)(&e))
    }

    /// Finishes the file.
    pub fn finish(self) -> Result<(), WriteError> {
        let path = self.path.clone();
        let mut writer = self.encoder.into_inner().map_err(|e| failed(&path)(&e))?;
        writer.flush().map_err(|e| failed(&path)(&e))
    }
}

/// Writes one picture as a PNG.
pub fn write_png(path: &Path, rgb: &[u8], width: usize, height: usize) -> Result<(), WriteError> {
    let fail = failed(path);
    let file = std::fs::File::create(path).map_err(|e| fail(&e))?;
    let mut encoder = png::Encoder::new(std::io::BufWriter::new(file), width as u32, height as u32);
    encoder.set_color(png::ColorType::Rgb);
    encoder.set_depth(png::BitDepth::Eight);
    let mut writer = encoder.write_header().map_err(|e| fail(&e))?;
    writer.write_image_data(rgb).map_err(|e| fail(&e))?;
    writer.finish().map_err(|e| fail(&e))
}
