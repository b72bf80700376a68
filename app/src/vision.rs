//! Images in and out of the detection core, and the ground truth of the camera's view.

use std::path::Path;

use glam::DVec2;

use swarmcam_core::frames::world_from_robot;
use swarmcam_core::gray::GrayImage;
use swarmcam_core::{CameraModel, Pose2, Scene, SceneFile};
use swarmcam_renderer::{Renderer, SurfaceOutput};

use crate::error::{Error, Result};

/// Reads an image file (PNG or JPEG, by its contents) as 8-bit RGB.
pub fn read_rgb(path: &Path) -> Result<image::RgbImage> {
    let img = image::ImageReader::open(path)
        .map_err(Error::io("open", path))?
        .with_guessed_format()
        .map_err(Error::io("read", path))?
        .decode()
        .map_err(|e| Error::BadFile {
            path: path.to_path_buf(),
            message: format!("not a readable image ({e}); give a PNG or JPEG file"),
        })?;
    Ok(img.to_rgb8())
}

/// Reads an image file as grayscale.
pub fn read_gray(path: &Path) -> Result<GrayImage> {
    let rgb = read_rgb(path)?;
    Ok(GrayImage::from_rgb(
        rgb.width(),
        rgb.height(),
        rgb.as_raw(),
    )?)
}

/// The ground seen at each pixel centre of a render of bare ground (robot frame, as the
/// rasteriser found it; `None` where no ground is seen).
pub fn render_ground_points(renderer: &Renderer, cam: &CameraModel) -> Result<Vec<Option<DVec2>>> {
    let scene: Scene = SceneFile::default().validate("bare ground")?;
    let gpu_scene = renderer.upload_scene(&scene)?;
    let target = renderer.target_with(cam, SurfaceOutput::World)?;
    let pose = Pose2::new_deg(0.0, 0.0, 0.0);
    let frame = renderer.render(&gpu_scene, &target, &pose)?;
    let robot_from_world = world_from_robot(&pose, &cam.mount).inverse();
    let world = frame.world_m.ok_or_else(|| {
        swarmcam_renderer::RenderError::Gpu("the renderer returned no world positions".into())
    })?;
    Ok(world
        .iter()
        .map(|p| {
            let v = glam::DVec3::new(p[0] as f64, p[1] as f64, p[2] as f64);
            // Ground only: anything else (nothing, here) is not a ground point.
            (v.is_finite() && v.z.abs() < 1e-3)
                .then(|| robot_from_world.transform_point3(v).truncate())
        })
        .collect())
}
