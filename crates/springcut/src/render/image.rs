//! An RGBA8 image read back from the GPU, and its PNG file.

use std::path::Path;

use crate::error::Error;
use crate::gpu::context::GpuContext;

/// Pixels in rows from the top, 4 bytes (sRGB RGBA) each.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Image {
    /// Width in pixels.
    pub width: u32,
    /// Height in pixels.
    pub height: u32,
    /// `width × height × 4` bytes.
    pub rgba: Vec<u8>,
}

impl Image {
    /// The pixel at (x, y).
    pub fn pixel(&self, x: u32, y: u32) -> [u8; 4] {
        let i = ((y * self.width + x) * 4) as usize;
        [self.rgba[i], self.rgba[i + 1], self.rgba[i + 2], self.rgba[i + 3]]
    }

    /// Writes a PNG.
    pub fn save_png(&self, path: impl AsRef<Path>) -> Result<(), Error> {
        let path = path.as_ref();
        let io = |e: std::io::Error| Error::io(crate::error::IoOperation::WriteImage, path, e);
        let file = std::fs::File::create(path).map_err(io)?;
        let mut encoder = png::Encoder::new(std::io::BufWriter::new(file), self.width, self.height);
        encoder.set_color(png::ColorType::Rgba);
        encoder.set_depth(png::BitDepth::Eight);
        let mut writer = encoder.write_header().map_err(|e| io(std::io::Error::other(e)))?;
        writer.write_image_data(&self.rgba).map_err(|e| io(std::io::Error::other(e)))?;
        Ok(())
    }
}

/// Copies an RGBA8 texture back to the host (rows padded to 256 bytes on the way).
pub(crate) fn read_texture(ctx: &GpuContext, texture: &wgpu::Texture, width: u32, height: u32) -> Result<Image, Error> {
    let row = width * 4;
    let padded = row.div_ceil(256) * 256;
    let buffer = ctx.device.create_buffer(&wgpu::BufferDescriptor {
        label: Some("image readback"),
        size: padded as u64 * height as u64,
        usage: wgpu::BufferUsages::COPY_DST | wgpu::BufferUsages::MAP_READ,
        mapped_at_creation: false,
    });
    let mut encoder = ctx.device.create_command_encoder(&Default::default());
    encoder.copy_texture_to_buffer(
        texture.as_image_copy(),
        wgpu::TexelCopyBufferInfo {
            buffer: &buffer,
            layout: wgpu::TexelCopyBufferLayout {
                offset: 0,
                bytes_per_row: Some(padded),
                rows_per_image: Some(height),
            },
        },
        wgpu::Extent3d { width, height, depth_or_array_layers: 1 },
    );
    ctx.queue.submit([encoder.finish()]);
    let (tx, rx) = std::sync::mpsc::channel();
    buffer.map_async(wgpu::MapMode::Read, .., move |r| {
        let _ = tx.send(r);
    });
    ctx.device.poll(wgpu::PollType::wait_indefinitely()).map_err(|e| Error::gpu_because("waiting for the GPU", e))?;
    rx.recv()
        .map_err(|_| Error::gpu("reading the image back: the readback never completed"))?
        .map_err(|e| Error::gpu_because("mapping the image", e))?;
    let mut rgba = Vec::with_capacity((row * height) as usize);
    {
        let view = buffer.get_mapped_range(..).map_err(|e| Error::gpu_because("reading the image", e))?;
        for y in 0..height as usize {
            rgba.extend_from_slice(&view[y * padded as usize..][..row as usize]);
        }
    }
    buffer.unmap();
    Ok(Image { width, height, rgba })
}
