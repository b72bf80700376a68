//! `swarmcam detect`, `swarmcam map` and `swarmcam fov`: the detection and mapping core on the
//! command line.

use std::path::{Path, PathBuf};

use anyhow::{anyhow, bail, Context, Result};
use clap::Args;
use glam::DVec2;
use serde_json::json;

use swarmcam_core::detect::{Detection, Detector, DetectorConfig};
use swarmcam_core::fov::{self, Trapezoid};
use swarmcam_core::frames::world_from_robot;
use swarmcam_core::gray::GrayImage;
use swarmcam_core::map::{self, CameraMapper, GroundMapper, Observation, PaperModel};
use swarmcam_core::{CameraModel, Pose2, Scene, SceneFile};
use swarmcam_renderer::{assets, Gpu, Renderer, SurfaceOutput};

use crate::output;

/// Reads an image file as grayscale.
pub fn read_gray(path: &Path) -> Result<GrayImage> {
    let img = image::ImageReader::open(path)
        .with_context(|| format!("{}: cannot open", path.display()))?
        .with_guessed_format()
        .with_context(|| format!("{}: cannot read", path.display()))?
        .decode()
        .map_err(|e| {
            anyhow!(
                "{}: not a readable image ({e}); give a PNG or JPEG file",
                path.display()
            )
        })?;
    let rgb = img.to_rgb8();
    Ok(GrayImage::from_rgb(
        rgb.width(),
        rgb.height(),
        rgb.as_raw(),
    )?)
}

/// Arguments of `swarmcam detect`.
#[derive(Args)]
pub struct DetectArgs {
    /// PNG or JPEG image.
    image: PathBuf,
    /// Print JSON (`{"detections": [...]}`).
    #[arg(long)]
    json: bool,
}

/// Every tag in an image.
pub fn detect(args: &DetectArgs) -> Result<()> {
    let gray = read_gray(&args.image)?;
    let mut det = Detector::new(&DetectorConfig::default())?;
    let found: Vec<Detection> = det.detect(&gray);
    if args.json {
        crate::say!(
            "{}",
            serde_json::to_string_pretty(&json!({ "detections": found }))?
        );
    } else {
        crate::say!("{} tags in {}", found.len(), args.image.display());
        for d in &found {
            crate::say!(
                "id {:>3}  centre ({:7.2}, {:7.2})  hamming {}  margin {:6.1}",
                d.id,
                d.center_px[0],
                d.center_px[1],
                d.hamming,
                d.decision_margin
            );
        }
    }
    Ok(())
}

/// Parses `A,B` into two finite numbers.
fn parse_pair(flag: &str, s: &str, what: &str) -> Result<(f64, f64)> {
    let parts: Vec<&str> = s.split(',').map(str::trim).collect();
    if parts.len() != 2 {
        bail!("{flag} `{s}`: expected {what}, for example {flag} 200,160");
    }
    let num = |p: &str| {
        p.parse::<f64>()
            .ok()
            .filter(|x| x.is_finite())
            .ok_or_else(|| anyhow!("{flag} `{s}`: `{p}` is not a finite number"))
    };
    Ok((num(parts[0])?, num(parts[1])?))
}

/// Arguments of `swarmcam map`.
#[derive(Args)]
pub struct MapArgs {
    /// The pixel: row (from the top) and column (from the left), AprilTag convention (pixel
    /// centres at +0.5).
    #[arg(long, value_name = "ROW,COL")]
    pixel: String,
    /// `paper` (the report's eq. 9-12) or `camera` (the inverse of the real camera model).
    #[arg(long, default_value = "paper")]
    model: String,
    /// Rover pose for the world position (default: the origin facing +x).
    #[arg(long, value_name = "X,Y,HEADING_DEG", allow_hyphen_values = true)]
    pose: Option<String>,
    /// Camera preset or ROS camera_info file (for the camera model and the mount).
    #[arg(long, value_name = "NAME|FILE", default_value = "swarmie")]
    camera: String,
    /// Height above the ground of the point seen (camera model only), e.g. 0.025 for a cube
    /// face's tag centre.
    #[arg(long, default_value_t = 0.0)]
    height_m: f64,
    /// Print JSON.
    #[arg(long)]
    json: bool,
}

/// The mapper a `--model` value names.
pub fn mapper(model: &str, cam: &CameraModel) -> Result<Box<dyn GroundMapper>> {
    match model {
        "paper" => Ok(Box::new(PaperModel::default())),
        "camera" => Ok(Box::new(CameraMapper {
            camera: cam.clone(),
        })),
        other => bail!("--model `{other}`: unknown model; use `paper` or `camera`"),
    }
}

/// A pixel to the robot frame and the world.
pub fn map_pixel(args: &MapArgs) -> Result<()> {
    let (row, col) = parse_pair("--pixel", &args.pixel, "ROW,COL")?;
    let cam = CameraModel::from_name_or_file(&args.camera)?;
    let m = mapper(&args.model, &cam)?;
    let pose = match &args.pose {
        Some(p) => crate::parse_pose(p)?,
        None => Pose2::new_deg(0.0, 0.0, 0.0),
    };
    if !args.height_m.is_finite() || args.height_m < 0.0 {
        bail!(
            "--height-m {}: use a height of 0 or more metres",
            args.height_m
        );
    }
    let obs = Observation {
        pixel: DVec2::new(col, row),
        height_m: args.height_m,
        corners_px: None,
    };
    let r = m
        .robot_point(&obs)
        .map_err(|e| anyhow!("--pixel {}: {e}", args.pixel))?;
    let w = map::world_point(&pose, &cam, r);
    if args.json {
        let v = json!({
            "model": m.name(),
            "pixel": {"row": row, "col": col},
            "robot": {"x_m": r.x, "y_m": r.y},
            "world": {"x_m": w.x, "y_m": w.y},
        });
        crate::say!("{}", serde_json::to_string_pretty(&v)?);
    } else {
        crate::say!(
            "{}: robot x {:.4} m, y {:.4} m; world x {:.4} m, y {:.4} m",
            m.name(),
            r.x,
            r.y,
            w.x,
            w.y
        );
    }
    Ok(())
}

/// Arguments of `swarmcam fov`.
#[derive(Args)]
pub struct FovArgs {
    /// Camera preset or ROS camera_info file.
    #[arg(long, value_name = "NAME|FILE", default_value = "swarmie")]
    camera: String,
    /// Print JSON.
    #[arg(long)]
    json: bool,
    /// Draw the trapezoid from above with the report's points.
    #[arg(long, value_name = "FILE.png")]
    plot: Option<PathBuf>,
    #[command(flatten)]
    gpu: crate::GpuArgs,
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
    let world = frame
        .world_m
        .ok_or_else(|| anyhow!("the renderer returned no world positions"))?;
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

fn trapezoid_json(t: &Trapezoid) -> serde_json::Value {
    json!({
        "near_m": t.near_m,
        "far_m": t.far_m,
        "half_width_near_m": t.half_width_near_m,
        "half_width_at_1_27_m": t.half_width_at_1_27_m,
    })
}

fn diff(a: &Trapezoid, b: &Trapezoid) -> serde_json::Value {
    json!({
        "near_m": a.near_m - b.near_m,
        "far_m": a.far_m - b.far_m,
        "half_width_near_m": a.half_width_near_m - b.half_width_near_m,
        "half_width_at_1_27_m": a.half_width_at_1_27_m.zip(b.half_width_at_1_27_m).map(|(x, y)| x - y),
    })
}

/// The visible ground, measured from a render.
pub fn fov_cmd(args: &FovArgs) -> Result<()> {
    let cam = CameraModel::from_name_or_file(&args.camera)?;
    if let Some(p) = &args.plot {
        output::check_extension(p, "png", "--plot")?;
    }
    let gpu = Gpu::new(args.gpu.adapter.as_deref())?;
    let renderer = Renderer::new(&gpu, &assets::default_dir())?;
    let adapter = renderer.adapter_name().to_string();
    let pts = render_ground_points(&renderer, &cam)?;
    let (w, h) = (cam.resolution.width, cam.resolution.height);
    let sampler = fov::grid_sampler(w, h, &pts);
    let measured = fov::measure(w, h, &sampler)?;
    let analytic = fov::analytic(&cam)?;
    let v = json!({
        "camera": cam.name,
        "adapter": adapter,
        "near_m": measured.near_m,
        "far_m": measured.far_m,
        "half_width_near_m": measured.half_width_near_m,
        "half_width_at_1_27_m": measured.half_width_at_1_27_m,
        "report": trapezoid_json(&fov::REPORT),
        "deviation_from_report": diff(&measured, &fov::REPORT),
        "analytic": trapezoid_json(&analytic),
        "render_minus_analytic": diff(&measured, &analytic),
    });
    if let Some(p) = &args.plot {
        let png = plot(&pts, w, h, &measured)?;
        output::write_all_or_nothing(&[(p.clone(), png)])?;
    }
    if args.json {
        crate::say!("{}", serde_json::to_string_pretty(&v)?);
    } else {
        let r = fov::REPORT;
        crate::say!("camera {} on {adapter}", cam.name);
        crate::say!(
            "{:<22} {:>9} {:>9} {:>9}",
            "",
            "render",
            "report",
            "analytic"
        );
        let row = |name: &str, a: f64, b: f64, c: f64| {
            crate::say!("{name:<22} {a:>9.4} {b:>9.4} {c:>9.4}");
        };
        row("near_m", measured.near_m, r.near_m, analytic.near_m);
        row("far_m", measured.far_m, r.far_m, analytic.far_m);
        row(
            "half_width_near_m",
            measured.half_width_near_m,
            r.half_width_near_m,
            analytic.half_width_near_m,
        );
        if let (Some(a), Some(c)) = (measured.half_width_at_1_27_m, analytic.half_width_at_1_27_m) {
            row("half_width_at_1_27_m", a, 0.56, c);
        }
    }
    Ok(())
}

/// The view from above: the rendered footprint (the image border's ground points) in blue,
/// the measured trapezoid's points in green, the report's tape-measure points and trapezoid in
/// red, a 0.1 m grid in grey. x^r runs right, y^r up; 1 px = 2.5 mm.
fn plot(pts: &[Option<DVec2>], w: u32, h: u32, t: &Trapezoid) -> Result<Vec<u8>> {
    use image::{Rgb, RgbImage};
    use imageproc::drawing::{draw_filled_circle_mut, draw_line_segment_mut};
    const SIZE: u32 = 640;
    const M_PER_PX: f64 = 0.0025;
    let mut img = RgbImage::from_pixel(SIZE, SIZE, Rgb([255, 255, 255]));
    let to_px = |p: DVec2| {
        (
            (SIZE as f64 / 2.0 + p.x / M_PER_PX) as f32,
            (SIZE as f64 - 20.0 - p.y / M_PER_PX) as f32,
        )
    };
    let grey = Rgb([220, 220, 220]);
    for i in -8..=8 {
        let x = i as f64 * 0.1;
        draw_line_segment_mut(
            &mut img,
            to_px(DVec2::new(x, 0.0)),
            to_px(DVec2::new(x, 1.6)),
            grey,
        );
    }
    for i in 0..=16 {
        let y = i as f64 * 0.1;
        draw_line_segment_mut(
            &mut img,
            to_px(DVec2::new(-0.8, y)),
            to_px(DVec2::new(0.8, y)),
            grey,
        );
    }
    // Footprint: the pixel-centre ground points along the image border.
    let idx = |x: u32, y: u32| pts[(y * w + x) as usize];
    let mut border: Vec<DVec2> = Vec::new();
    border.extend((0..w).filter_map(|x| idx(x, h - 1)));
    border.extend((0..h).rev().filter_map(|y| idx(w - 1, y)));
    border.extend((0..w).rev().filter_map(|x| idx(x, 0)));
    border.extend((0..h).filter_map(|y| idx(0, y)));
    let blue = Rgb([30, 90, 220]);
    for pair in border.windows(2) {
        draw_line_segment_mut(&mut img, to_px(pair[0]), to_px(pair[1]), blue);
    }
    let red = Rgb([220, 30, 30]);
    let r = fov::REPORT;
    let hw = r.half_width_at_1_27_m.unwrap_or(0.56);
    let report_pts = [
        DVec2::new(-r.half_width_near_m, r.near_m),
        DVec2::new(r.half_width_near_m, r.near_m),
        DVec2::new(hw, 1.27),
        DVec2::new(-hw, 1.27),
    ];
    for i in 0..4 {
        draw_line_segment_mut(
            &mut img,
            to_px(report_pts[i]),
            to_px(report_pts[(i + 1) % 4]),
            red,
        );
        let (x, y) = to_px(report_pts[i]);
        draw_filled_circle_mut(&mut img, (x as i32, y as i32), 4, red);
    }
    let (x, y) = to_px(DVec2::new(0.0, r.far_m));
    draw_filled_circle_mut(&mut img, (x as i32, y as i32), 4, red);
    let green = Rgb([20, 160, 60]);
    let mut ours = vec![
        DVec2::new(0.0, t.near_m),
        DVec2::new(0.0, t.far_m),
        DVec2::new(-t.half_width_near_m, t.near_m),
        DVec2::new(t.half_width_near_m, t.near_m),
    ];
    if let Some(hw) = t.half_width_at_1_27_m {
        ours.push(DVec2::new(-hw, 1.27));
        ours.push(DVec2::new(hw, 1.27));
    }
    for p in ours {
        let (x, y) = to_px(p);
        draw_filled_circle_mut(&mut img, (x as i32, y as i32), 3, green);
    }
    output::encode_png(&img)
}
