//! The readback: the 8-bit image and the surface output (and, for HDR, the instance ids and
//! the radiance) copied into one buffer in the frame's submission, a region a view, then
//! mapped once and unpacked into a [`Frame`] a view on the host.

use swarmcam_core::labels::RangeImage;

use crate::error::{RenderError, Result};
use crate::renderer::{Frame, Hdr, RenderTarget, SurfaceOutput, NO_HIT_M};

/// Byte offsets in a view's region of the readback buffer of the image, the surface output,
/// the instance ids, the radiance and a colour sensor's photosites.
fn offsets(target: &RenderTarget) -> [u64; 5] {
    let h = target.camera.resolution.height;
    let mut offsets = [0u64; 5];
    for i in 1..5 {
        offsets[i] = offsets[i - 1] + (target.row_bytes[i - 1] * h) as u64;
    }
    offsets
}

/// What a frame reads back beside its image and surface output.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) struct Wanted {
    /// The instance ids.
    pub(crate) ids: bool,
    /// The linear radiance.
    pub(crate) radiance: bool,
    /// A colour sensor's photosites.
    pub(crate) photosites: bool,
}

/// Records the copies of the frame's outputs into view `view`'s region of `buffer` (the
/// target's readback buffer): the image, the surface output, and what is `wanted`.
pub(crate) fn record(
    enc: &mut wgpu::CommandEncoder,
    target: &RenderTarget,
    (buffer, view): (&wgpu::Buffer, usize),
    wanted: Wanted,
) {
    let (w, h) = (
        target.camera.resolution.width,
        target.camera.resolution.height,
    );
    let base = view as u64 * target.view_readback_bytes();
    let offsets = offsets(target).map(|o| base + o);
    let copies = [
        Some(&target.output),
        Some(&target.range),
        wanted.ids.then_some(&target.instance),
        wanted.radiance.then_some(&target.radiance),
        wanted.photosites.then_some(&target.photosites),
    ];
    for (i, texture) in copies.iter().enumerate() {
        let Some(texture) = texture else { continue };
        enc.copy_texture_to_buffer(
            wgpu::TexelCopyTextureInfo {
                texture,
                mip_level: 0,
                origin: wgpu::Origin3d::ZERO,
                aspect: wgpu::TextureAspect::All,
            },
            wgpu::TexelCopyBufferInfo {
                buffer,
                layout: wgpu::TexelCopyBufferLayout {
                    offset: offsets[i],
                    bytes_per_row: Some(target.row_bytes[i]),
                    rows_per_image: Some(h),
                },
            },
            wgpu::Extent3d {
                width: w,
                height: h,
                depth_or_array_layers: 1,
            },
        );
    }
}

/// Waits for the submitted frames, maps the regions of `buffer` (the target's readback
/// buffer) of as many views as `wanted` has, once, and unpacks each view's; `check` reports
/// the device's errors since the last check.
pub(crate) fn read(
    device: &wgpu::Device,
    check: impl Fn() -> Result<()>,
    (target, buffer): (&RenderTarget, &wgpu::Buffer),
    wanted: &[Wanted],
) -> Result<Vec<Frame>> {
    let bytes = target.view_readback_bytes();
    let slice = buffer.slice(..bytes * wanted.len() as u64);
    let (tx, rx) = std::sync::mpsc::channel();
    slice.map_async(wgpu::MapMode::Read, move |r| {
        let _ = tx.send(r);
    });
    let gpu = |e: &dyn std::fmt::Display| RenderError::Gpu(e.to_string());
    device
        .poll(wgpu::PollType::wait_indefinitely())
        .map_err(|e| gpu(&e))?;
    check()?;
    rx.recv().map_err(|e| gpu(&e))?.map_err(|e| gpu(&e))?;
    let frames = {
        let data = slice.get_mapped_range().map_err(|e| gpu(&e))?;
        wanted
            .iter()
            .zip(data.chunks_exact(bytes as usize))
            .map(|(w, region)| unpack(region, target, *w))
            .collect()
    };
    buffer.unmap();
    Ok(frames)
}

/// The frame in the mapped readback buffer `data`.
fn unpack(data: &[u8], target: &RenderTarget, wanted: Wanted) -> Frame {
    let (w, h) = (
        target.camera.resolution.width,
        target.camera.resolution.height,
    );
    let offsets = offsets(target);
    let [rb0, rb1, rb2, rb3, rb4] = target.row_bytes.map(|b| b as usize);
    let world = target.surface == SurfaceOutput::World;
    let mut rgb = Vec::with_capacity((w * h * 3) as usize);
    let mut range_m = Vec::with_capacity((w * h) as usize);
    let mut world_m = Vec::with_capacity(if world { (w * h) as usize } else { 0 });
    let rows = |k: usize, bytes_a_row: usize, texel: usize| {
        (0..h as usize).flat_map(move |y| {
            let off = offsets[k] as usize + y * bytes_a_row;
            data[off..off + w as usize * texel].chunks_exact(texel)
        })
    };
    let ids = wanted.ids.then(|| {
        rows(2, rb2, 4)
            .map(|v| u32::from_le_bytes([v[0], v[1], v[2], v[3]]))
            .collect()
    });
    let half = |b: &[u8]| half::f16::from_le_bytes([b[0], b[1]]).to_f32();
    let hdr_out = wanted.radiance.then(|| Hdr {
        radiance: rows(3, rb3, 8)
            .map(|v| [half(&v[0..]), half(&v[2..]), half(&v[4..])])
            .collect(),
        photosites: wanted.photosites.then(|| {
            rows(4, rb4, 8)
                .map(|v| [0, 2, 4, 6].map(|k| half(&v[k..])))
                .collect()
        }),
    });
    let f = |b: &[u8]| f32::from_le_bytes([b[0], b[1], b[2], b[3]]);
    for y in 0..h as usize {
        let row = &data[y * rb0..y * rb0 + w as usize * 4];
        for px in row.chunks_exact(4) {
            rgb.extend_from_slice(&px[..3]);
        }
        let off = offsets[1] as usize + y * rb1;
        let texel = if world { 16 } else { 4 };
        for v in data[off..off + w as usize * texel].chunks_exact(texel) {
            let r = f(v);
            let hit = r <= NO_HIT_M;
            range_m.push(if hit { r } else { f32::INFINITY });
            if world {
                world_m.push(if hit {
                    [f(&v[4..]), f(&v[8..]), f(&v[12..])]
                } else {
                    [f32::NAN; 3]
                });
            }
        }
    }
    Frame {
        width: w,
        height: h,
        rgb,
        range: RangeImage {
            width: w,
            height: h,
            range_m,
        },
        world_m: world.then_some(world_m),
        hdr: hdr_out,
        ids,
    }
}
