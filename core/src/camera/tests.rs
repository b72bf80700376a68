//! The camera models' tests: presets, projection and its inverse, distortion, camera_info files.

use super::*;

#[test]
fn pixel_rays_are_each_pixel_centres_ray() {
    let cam = CameraModel::swarmie();
    let rays = cam.pixel_rays();
    assert_eq!(
        (rays.width, rays.height, rays.rays.len()),
        (320, 240, 320 * 240)
    );
    for (x, y) in [(0, 0), (319, 0), (160, 120), (7, 233), (319, 239)] {
        let want = cam.ray(DVec2::new(x as f64 + 0.5, y as f64 + 0.5)).ok();
        assert_eq!(rays.rays[y * 320 + x], want, "({x}, {y})");
    }
    // The centre pixel looks along the optical axis, to within its offset from cx, cy.
    let r = rays.rays[120 * 320 + 160].unwrap();
    assert!(r.z > 0.999 && (r.length() - 1.0).abs() < 1e-12, "{r}");
}

/// Issue 16: the sensor belongs to the camera file, not to its name: the gazebo preset
/// written out and read back under another name keeps the gazebo sensor, and a plain ROS
/// file (no `swarmcam_sensor`) has the webcam's.
#[test]
fn issue_16_the_sensor_comes_with_the_camera_file() {
    let yaml = CameraModel::gazebo()
        .to_camera_info_yaml()
        .replace("camera_name: gazebo", "camera_name: my_sim_camera");
    assert!(yaml.contains("swarmcam_sensor"), "{yaml}");
    let renamed = CameraModel::from_camera_info_str(&yaml, Path::new("renamed.yaml")).unwrap();
    assert_eq!(renamed.name, "my_sim_camera");
    assert_eq!(renamed.sensor, SensorModel::Gazebo);
    assert_eq!(
        crate::sensor::Sensor::of(renamed.sensor),
        crate::sensor::Sensor::gazebo()
    );
    let plain: String = CameraModel::swarmie()
        .to_camera_info_yaml()
        .lines()
        .take_while(|l| !l.starts_with("swarmcam_"))
        .map(|l| format!("{l}\n"))
        .collect();
    let cam = CameraModel::from_camera_info_str(&plain, Path::new("plain.yaml")).unwrap();
    assert_eq!(cam.sensor, SensorModel::Webcam);
    let bad = yaml.replace("model: gazebo", "model: ccd");
    let e = CameraModel::from_camera_info_str(&bad, Path::new("bad.yaml")).unwrap_err();
    assert!(e.to_string().contains("bad.yaml"), "{e}");
}

/// Issue 21: the `swarmie` camera is the colour webcam (by its earlier name
/// `swarmie-colour` too, as a preset, a dataset's preset and a camera file's
/// `webcam_colour`); `swarmie-rgb` is the same camera without its colour filter array.
#[test]
fn issue_21_the_swarmie_camera_sees_colour() {
    use crate::sensor::Sensor;
    let cam = CameraModel::swarmie();
    assert!(Sensor::of(cam.sensor).colour.is_some());
    assert_eq!(CameraModel::preset("swarmie-colour").unwrap(), cam);
    let preset: CameraPreset = serde_json::from_str("\"swarmie-colour\"").unwrap();
    assert_eq!(preset, CameraPreset::Swarmie);
    let rgb = CameraModel::preset("swarmie-rgb").unwrap();
    assert_eq!(rgb, CameraModel::swarmie_rgb());
    assert!(Sensor::of(rgb.sensor).colour.is_none());
    let yaml = cam
        .to_camera_info_yaml()
        .replace("model: webcam", "model: webcam_colour");
    assert!(yaml.contains("webcam_colour"), "{yaml}");
    let back = CameraModel::from_camera_info_str(&yaml, Path::new("old.yaml")).unwrap();
    assert_eq!(back.sensor, SensorModel::Webcam);
    let yaml = rgb.to_camera_info_yaml();
    let back = CameraModel::from_camera_info_str(&yaml, Path::new("rgb.yaml")).unwrap();
    assert_eq!(back.sensor, SensorModel::WebcamRgb);
}

#[test]
fn swarmie_pitch_reproduces_report_edges() {
    let cam = CameraModel::swarmie();
    let pitch_deg = cam.mount.pitch_rad.to_degrees();
    // shared/REFERENCE.md: "a pitch of about 25.7 deg ... reproduces the near and far edges".
    assert!((pitch_deg - 25.7).abs() < 0.3, "pitch {pitch_deg}");
    let col = cam.intrinsics.cx_px + 0.5;
    let near = cam
        .ground_distance(DVec2::new(col, 240.0), cam.mount.pitch_rad)
        .unwrap();
    let far = cam
        .ground_distance(DVec2::new(col, 0.0), cam.mount.pitch_rad)
        .unwrap();
    // The report's tape measure reads to about a centimetre near and 5 cm far.
    assert!((near - REPORT_NEAR_M).abs() < 0.01, "near {near}");
    assert!((far - REPORT_FAR_M).abs() < 0.08, "far {far}");
}

#[test]
fn field_of_view_matches_reference() {
    let fov = CameraModel::swarmie().field_of_view_rad().unwrap();
    // shared/REFERENCE.md: about 46 deg horizontal and 35.4 deg vertical.
    assert!(
        (fov.x.to_degrees() - 46.0).abs() < 0.6,
        "{}",
        fov.x.to_degrees()
    );
    assert!(
        (fov.y.to_degrees() - 35.4).abs() < 0.6,
        "{}",
        fov.y.to_degrees()
    );
    let g = CameraModel::gazebo().field_of_view_rad().unwrap();
    assert!((g.x - GAZEBO_HFOV_RAD).abs() < 1e-9);
}

#[test]
fn undistort_inverts_distort_over_the_image() {
    let cam = CameraModel::swarmie();
    for y in (0..=240).step_by(20) {
        for x in (0..=320).step_by(20) {
            let px = DVec2::new(x as f64, y as f64);
            let u = cam.undistort(px).unwrap();
            let back = cam.project(DVec3::new(u.x, u.y, 1.0)).unwrap();
            assert!((back - px).length() < 1e-8, "{px} -> {back}");
        }
    }
}

#[test]
fn folded_back_points_are_refused() {
    let cam = CameraModel::swarmie();
    let r = cam.distortion.max_radius();
    assert!(r > 0.6 && r < 1.0, "{r}");
    // 45 deg off axis would land inside the image with this polynomial: refuse it.
    assert_eq!(
        cam.project(DVec3::new(1.0, 0.0, 1.0)),
        Err(ProjectionError::BeyondDistortion)
    );
    assert_eq!(
        cam.project(DVec3::new(0.0, 0.0, -1.0)),
        Err(ProjectionError::BehindCamera)
    );
}

#[test]
fn fold_back_radius_matches_a_fine_scan() {
    for (k1, k2, k3) in [
        (-0.2, -0.726, 0.0),
        (-0.3, 0.1, 0.0),
        (0.1, 0.05, -0.02),
        (-0.1, 0.3, -0.5),
        (0.1, 0.2, 0.3),
        (0.0, 0.0, 0.0),
    ] {
        let d = Distortion {
            k1,
            k2,
            k3,
            p1: 0.0,
            p2: 0.0,
        };
        let slope = |r: f64| 1.0 + 3.0 * k1 * r * r + 5.0 * k2 * r.powi(4) + 7.0 * k3 * r.powi(6);
        let scan = (0..=100_000)
            .map(|i| i as f64 * 1e-4)
            .find(|r| slope(*r) <= 0.0)
            .unwrap_or(10.0);
        let r = d.max_radius();
        // The second call is answered from the thread's cache: the same value.
        assert_eq!(d.max_radius().to_bits(), d.max_radius_uncached().to_bits());
        assert!(
            (r - scan.min(10.0)).abs() < 2e-4,
            "{k1} {k2} {k3}: {r} vs {scan}"
        );
        assert!(slope(r) >= 0.0);
    }
}

#[test]
fn camera_info_round_trips() {
    for name in CameraModel::PRESETS {
        let cam = CameraModel::preset(name).unwrap();
        let yaml = cam.to_camera_info_yaml();
        let back = CameraModel::from_camera_info_str(&yaml, Path::new("x.yaml")).unwrap();
        // The whole camera, but for the pitch: the file gives it in degrees, and radians to
        // degrees and back can move it by a unit in its last place (the Gazebo preset's
        // comes back one lower: some radians are no degree's image; fuzz target
        // `camera_info_yaml`).
        let mut pitched = back.clone();
        pitched.mount.pitch_rad = cam.mount.pitch_rad;
        assert_eq!(pitched, cam);
        assert!((back.mount.pitch_rad - cam.mount.pitch_rad).abs() <= 2.0 * f64::EPSILON);
    }
}

#[test]
fn camera_info_errors_name_the_key() {
    let yaml = CameraModel::swarmie()
        .to_camera_info_yaml()
        .replace("plumb_bob", "equidistant");
    let e = CameraModel::from_camera_info_str(&yaml, Path::new("c.yaml")).unwrap_err();
    assert!(e.to_string().contains("distortion_model"), "{e}");
    let e = CameraModel::from_camera_info_str("image_widht: 3\n", Path::new("c.yaml")).unwrap_err();
    assert!(e.to_string().contains("c.yaml"), "{e}");
    assert!(matches!(
        CameraModel::preset("swarmy"),
        Err(Error::UnknownCamera(_))
    ));
    // A principal point off the image is named as such, not as distortion that folds back.
    let yaml = CameraModel::swarmie()
        .to_camera_info_yaml()
        .replace("- 159.282944", "- 5000.0");
    let e = CameraModel::from_camera_info_str(&yaml, Path::new("c.yaml")).unwrap_err();
    assert!(
        e.to_string().contains("`camera_matrix cx` = 5000") && e.to_string().contains("0 to 320"),
        "{e}"
    );
}
