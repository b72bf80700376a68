//! ROS `camera_info` YAML files (the base code's `head_camera.yaml` format), in and out.

use std::path::Path;

use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};
use crate::sensor::SensorModel;

use super::{
    CameraModel, Distortion, Intrinsics, Mount, Resolution, SWARMIE_FORWARD_M, SWARMIE_HEIGHT_M,
    SWARMIE_LEFT_M,
};

/// A ROS matrix block: `rows`, `cols`, `data`.
#[derive(Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct RosMatrix {
    rows: usize,
    cols: usize,
    data: Vec<f64>,
}

/// The camera's mount, an addition of swarmcam's own to the `camera_info` format (ROS readers
/// ignore keys they do not know).
#[derive(Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct MountFile {
    forward_m: f64,
    left_m: f64,
    height_m: f64,
    pitch_deg: f64,
}

/// The camera's sensor, an addition of swarmcam's own like the mount.
#[derive(Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct SensorFile {
    /// `webcam` or `gazebo`.
    model: SensorModel,
}

/// `head_camera.yaml` as ROS `camera_calibration_parsers` writes it.
#[derive(Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct CameraInfoFile {
    image_width: u32,
    image_height: u32,
    camera_name: String,
    camera_matrix: RosMatrix,
    distortion_model: String,
    distortion_coefficients: RosMatrix,
    rectification_matrix: RosMatrix,
    projection_matrix: RosMatrix,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    swarmcam_mount: Option<MountFile>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    swarmcam_sensor: Option<SensorFile>,
}

fn check_matrix(path: &Path, key: &str, m: &RosMatrix, rows: usize, cols: usize) -> Result<()> {
    if m.rows != rows || m.cols != cols || m.data.len() != rows * cols {
        return Err(Error::invalid(
            path.display().to_string(),
            key,
            format!("{}x{} with {} values", m.rows, m.cols, m.data.len()),
            format!(
                "expected rows: {rows}, cols: {cols} and {} values",
                rows * cols
            ),
        ));
    }
    Ok(())
}

impl CameraModel {
    /// Reads a ROS `camera_info` YAML file (`plumb_bob`). Without a `swarmcam_mount` block the
    /// camera sits where the Swarmie's does, pitched to fit the report's edges with this
    /// calibration; without a `swarmcam_sensor` block it has the Swarmie's webcam sensor.
    pub fn from_camera_info_file(path: &Path) -> Result<Self> {
        let text = std::fs::read_to_string(path).map_err(|reason| Error::Io {
            path: path.to_path_buf(),
            reason,
        })?;
        Self::from_camera_info_str(&text, path)
    }

    /// Parses `camera_info` YAML text; `path` names it in messages.
    pub fn from_camera_info_str(text: &str, path: &Path) -> Result<Self> {
        let f: CameraInfoFile = serde_yaml::from_str(text).map_err(|e| Error::Yaml {
            path: path.to_path_buf(),
            message: crate::error::one_line(&e.to_string()),
        })?;
        let ctx = path.display().to_string();
        check_matrix(path, "camera_matrix", &f.camera_matrix, 3, 3)?;
        check_matrix(path, "rectification_matrix", &f.rectification_matrix, 3, 3)?;
        check_matrix(path, "projection_matrix", &f.projection_matrix, 3, 4)?;
        if f.distortion_model != "plumb_bob" {
            return Err(Error::invalid(
                ctx,
                "distortion_model",
                &f.distortion_model,
                "only `plumb_bob` (k1, k2, p1, p2, k3) is supported",
            ));
        }
        let dc = &f.distortion_coefficients;
        if dc.rows != 1 || !(dc.data.len() == 5 && dc.cols == 5) {
            return Err(Error::invalid(
                ctx,
                "distortion_coefficients",
                format!("{}x{} with {} values", dc.rows, dc.cols, dc.data.len()),
                "plumb_bob takes rows: 1, cols: 5 and 5 values",
            ));
        }
        let k = &f.camera_matrix.data;
        let p = &f.projection_matrix.data;
        let d = &dc.data;
        let mut cam = CameraModel {
            name: f.camera_name.clone(),
            resolution: Resolution {
                width: f.image_width,
                height: f.image_height,
            },
            intrinsics: Intrinsics {
                fx_px: k[0],
                fy_px: k[4],
                cx_px: k[2],
                cy_px: k[5],
            },
            distortion: Distortion {
                k1: d[0],
                k2: d[1],
                p1: d[2],
                p2: d[3],
                k3: d[4],
            },
            projection: Intrinsics {
                fx_px: p[0],
                fy_px: p[5],
                cx_px: p[2],
                cy_px: p[6],
            },
            mount: Mount {
                forward_m: SWARMIE_FORWARD_M,
                left_m: SWARMIE_LEFT_M,
                height_m: SWARMIE_HEIGHT_M,
                pitch_rad: 0.0,
            },
            sensor: f
                .swarmcam_sensor
                .as_ref()
                .map(|s| s.model)
                .unwrap_or_default(),
        };
        // Validate the optics first: the pitch fit undistorts image edges.
        cam.validate(&ctx)?;
        match f.swarmcam_mount {
            Some(m) => {
                cam.mount = Mount {
                    forward_m: m.forward_m,
                    left_m: m.left_m,
                    height_m: m.height_m,
                    pitch_rad: m.pitch_deg.to_radians(),
                };
                cam.validate(&ctx)?;
            }
            None => cam.mount.pitch_rad = cam.fit_pitch_to_report(),
        }
        Ok(cam)
    }

    /// This camera as ROS `camera_info` YAML, with its mount under `swarmcam_mount`.
    pub fn to_camera_info_yaml(&self) -> String {
        let k = &self.intrinsics;
        let p = &self.projection;
        let d = &self.distortion;
        let f = CameraInfoFile {
            image_width: self.resolution.width,
            image_height: self.resolution.height,
            camera_name: self.name.clone(),
            camera_matrix: RosMatrix {
                rows: 3,
                cols: 3,
                data: vec![k.fx_px, 0.0, k.cx_px, 0.0, k.fy_px, k.cy_px, 0.0, 0.0, 1.0],
            },
            distortion_model: "plumb_bob".into(),
            distortion_coefficients: RosMatrix {
                rows: 1,
                cols: 5,
                data: vec![d.k1, d.k2, d.p1, d.p2, d.k3],
            },
            rectification_matrix: RosMatrix {
                rows: 3,
                cols: 3,
                data: vec![1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0],
            },
            projection_matrix: RosMatrix {
                rows: 3,
                cols: 4,
                data: vec![
                    p.fx_px, 0.0, p.cx_px, 0.0, 0.0, p.fy_px, p.cy_px, 0.0, 0.0, 0.0, 1.0, 0.0,
                ],
            },
            swarmcam_mount: Some(MountFile {
                forward_m: self.mount.forward_m,
                left_m: self.mount.left_m,
                height_m: self.mount.height_m,
                pitch_deg: self.mount.pitch_rad.to_degrees(),
            }),
            swarmcam_sensor: Some(SensorFile { model: self.sensor }),
        };
        // Serialising plain numbers and strings cannot fail.
        serde_yaml::to_string(&f).unwrap_or_default()
    }
}
