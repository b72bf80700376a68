//! Writing output files: never a half-written file, never one of two files without the other;
//! PNG and OpenEXR in memory.

use std::path::{Path, PathBuf};

use crate::error::{Error, Result};

/// Whether `dir` exists and holds anything.
pub fn non_empty(dir: &Path) -> Result<bool> {
    match std::fs::read_dir(dir) {
        Ok(mut it) => Ok(it.next().is_some()),
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(false),
        Err(e) => Err(Error::io("read", dir)(e)),
    }
}

/// A PNG in memory.
pub fn encode_png(img: &image::RgbImage) -> Result<Vec<u8>> {
    let mut buf = std::io::Cursor::new(Vec::new());
    img.write_to(&mut buf, image::ImageFormat::Png)?;
    Ok(buf.into_inner())
}

/// A grey image (8 or 16 bits a pixel, as `P` is) as PNG; `pixels` must hold `width` x
/// `height` values.
pub fn encode_gray_png<P>(width: u32, height: u32, pixels: Vec<P::Subpixel>) -> Result<Vec<u8>>
where
    P: image::Pixel + image::PixelWithColorType,
    [P::Subpixel]: image::EncodableLayout,
{
    let mismatch = || {
        image::ImageError::Parameter(image::error::ParameterError::from_kind(
            image::error::ParameterErrorKind::DimensionMismatch,
        ))
    };
    let img = image::ImageBuffer::<P, Vec<P::Subpixel>>::from_raw(width, height, pixels)
        .ok_or_else(mismatch)?;
    let mut buf = std::io::Cursor::new(Vec::new());
    img.write_to(&mut buf, image::ImageFormat::Png)?;
    Ok(buf.into_inner())
}

/// The hidden temporary name a file is written to before it is renamed into place.
pub(crate) fn temp_name(path: &Path) -> PathBuf {
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    path.with_file_name(format!(".{name}.tmp{}", std::process::id()))
}

/// Writes every file to a temporary name beside it, then renames them all into place; on any
/// failure removes what it wrote and names the file that failed.
pub fn write_all_or_nothing(files: &[(PathBuf, Vec<u8>)]) -> Result<()> {
    let mut temps = Vec::new();
    let result = (|| -> Result<()> {
        for (path, data) in files {
            let tmp = temp_name(path);
            // Listed first, so that a write failing part-way (a full disk) is removed too.
            temps.push((tmp.clone(), path.clone()));
            std::fs::write(&tmp, data).map_err(Error::io("write", path))?;
        }
        Ok(())
    })();
    if let Err(e) = result {
        for (tmp, _) in &temps {
            let _ = std::fs::remove_file(tmp);
        }
        return Err(e);
    }
    for (tmp, path) in &temps {
        if let Err(e) = std::fs::rename(tmp, path) {
            for (t, _) in &temps {
                let _ = std::fs::remove_file(t);
            }
            return Err(Error::io("write", path)(e));
        }
    }
    Ok(())
}

/// The HDR channels of a frame as an OpenEXR file in memory: `R`, `G`, `B` linear radiance
/// (cd/m^2, before the sensor), `Z` depth along the optical axis (metres; infinity where nothing
/// was hit) and `id`, the instance id (model + 1) << 24 | object index (0 for nothing).
pub fn encode_exr(
    width: u32,
    height: u32,
    radiance: &[[f32; 3]],
    z_m: Vec<f32>,
    instance: &[u32],
) -> Result<Vec<u8>> {
    use exr::prelude::*;
    let plane = |k: usize| FlatSamples::F32(radiance.iter().map(|p| p[k]).collect());
    let channels = AnyChannels::sort(SmallVec::from_vec(vec![
        AnyChannel::new("R", plane(0)),
        AnyChannel::new("G", plane(1)),
        AnyChannel::new("B", plane(2)),
        AnyChannel::new("Z", FlatSamples::F32(z_m)),
        AnyChannel::new("id", FlatSamples::U32(instance.to_vec())),
    ]));
    // Chunks in increasing order: the encoder compresses them on several threads, and in the
    // order they finish (the preset's `Unspecified`) the same frame gave different bytes.
    let encoding = Encoding {
        line_order: LineOrder::Increasing,
        ..Encoding::FAST_LOSSLESS
    };
    let layer = Layer::new(
        (width as usize, height as usize),
        LayerAttributes::named("swarmcam"),
        encoding,
        channels,
    );
    let mut buf = std::io::Cursor::new(Vec::new());
    Image::from_layer(layer).write().to_buffered(&mut buf)?;
    Ok(buf.into_inner())
}

#[cfg(test)]
mod tests {
    /// The same frame encodes to the same bytes every time (the encoder's worker threads must
    /// not decide the chunks' order).
    #[test]
    fn exr_bytes_are_the_same_every_time() {
        let (w, h) = (320u32, 240u32);
        let n = (w * h) as usize;
        let hash = |i: usize| (i as u32).wrapping_mul(2_654_435_761) >> 8;
        let radiance: Vec<[f32; 3]> = (0..n)
            .map(|i| {
                let v = hash(i) as f32 / 1e4;
                [v, 0.5 * v, 0.25 * v]
            })
            .collect();
        let z: Vec<f32> = (0..n)
            .map(|i| 0.1 + (i % w as usize) as f32 * 0.01)
            .collect();
        let ids: Vec<u32> = (0..n).map(hash).collect();
        let first = super::encode_exr(w, h, &radiance, z.clone(), &ids).unwrap();
        for _ in 0..8 {
            let again = super::encode_exr(w, h, &radiance, z.clone(), &ids).unwrap();
            assert!(again == first, "EXR bytes differ between two encodings");
        }
    }
}
