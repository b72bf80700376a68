//! `swarmcam detect`, `map` and `fov`: the detection core on an image, the mapping models on
//! a pixel, and the visible ground measured from a render.

use std::path::{Path, PathBuf};

use anyhow::{anyhow, bail, Result};
use clap::Args;
use glam::DVec2;
use serde_json::json;

use swarmcam_app::vision::{read_gray, render_ground_points};
use swarmcam_app::{files, plot};
use swarmcam_core::blob::{find_blobs, BlobConfig};
use swarmcam_core::deblur::{DeblurSettings, Deblurrer};
use swarmcam_core::detect::{Detection, Detector, DetectorConfig};
use swarmcam_core::fov::{self, Trapezoid};
use swarmcam_core::gray::GrayImage;
use swarmcam_core::map::{self, MapModel, Observation};
use swarmcam_core::motion::Motion;
use swarmcam_core::{CameraModel, Pose2};
use swarmcam_renderer::{assets, Gpu, Renderer};

use crate::args::{check_extension, parse_pose, GpuArgs};

/// Arguments of `swarmcam detect`.
#[derive(Args)]
pub struct DetectArgs {
    /// PNG or JPEG image (several with `--jsonl`; none with `--serve`).
    #[arg(required_unless_present = "serve", num_args = 1..)]
    images: Vec<PathBuf>,
    /// Print JSON (`{"detections": [...]}`, and `"blobs": [...]` with `--blobs`).
    #[arg(long, conflicts_with = "jsonl")]
    json: bool,
    /// Print one JSON line a detection, in the detections format `swarmcam score` reads
    /// (docs/detectors.md): `image`, `id`, `corners_px`, `family`, `score` (the decision
    /// margin), `hamming`; one image or many.
    #[arg(long, conflicts_with = "blobs")]
    jsonl: bool,
    /// Serve detection as `sweep --detector-cmd` and `detector-bench --detector-cmd` ask: read
    /// a request a line on standard input (`{"image": PATH, ...}`) and answer each with one
    /// line, a JSON array of detections in the detections format; stop at the end of input.
    #[arg(long, conflicts_with_all = ["images", "json", "jsonl", "blobs", "deblur"])]
    serve: bool,
    /// Also list the tag candidates of the cheap blob detector (dark square blobs inside a
    /// light margin; `swarmcam_core::blob`), each with its box, centre, fill and margin.
    #[arg(long)]
    blobs: bool,
    /// Deblur the image first from the rover's known motion during the exposure (`--speed`,
    /// `--turn`, `--exposure-ms`, through the camera model: `swarmcam_core::deblur`), then
    /// detect on the deblurred image.
    #[arg(long, requires = "exposure_ms")]
    deblur: bool,
    /// With `--deblur`: the rover's forward speed during the exposure, m/s.
    #[arg(
        long,
        default_value_t = 0.0,
        requires = "deblur",
        allow_negative_numbers = true
    )]
    speed: f64,
    /// With `--deblur`: its turn rate, deg/s counter-clockwise.
    #[arg(
        long,
        default_value_t = 0.0,
        requires = "deblur",
        allow_negative_numbers = true
    )]
    turn: f64,
    /// With `--deblur`: the exposure, ms (a frame's labels give it as `shot.exposure_ms`).
    #[arg(long, requires = "deblur", allow_negative_numbers = true)]
    exposure_ms: Option<f64>,
    /// With `--deblur`: the Wiener filter's noise-to-signal ratio (default: the image's noise
    /// over a tag's contrast, plus 0.003 for what the blur model misses).
    #[arg(long, requires = "deblur", allow_negative_numbers = true)]
    deblur_nsr: Option<f64>,
    /// With `--deblur`: the camera that took the image (its lens and mount give the blur).
    #[arg(
        long,
        value_name = "NAME|FILE",
        default_value = "swarmie",
        requires = "deblur"
    )]
    camera: String,
    /// With `--deblur`: also write the deblurred image here.
    #[arg(long, value_name = "FILE.png", requires = "deblur")]
    deblur_out: Option<PathBuf>,
}

/// The image deblurred as `detect --deblur` asks, written where `--deblur-out` says.
fn deblurred(args: &DetectArgs, image: &Path, gray: GrayImage) -> Result<GrayImage> {
    if !args.deblur {
        return Ok(gray);
    }
    if let Some(p) = &args.deblur_out {
        check_extension(p, "png", "--deblur-out")?;
    }
    let camera = CameraModel::from_name_or_file(&args.camera)?;
    let settings = DeblurSettings {
        motion: Motion::new(args.speed, args.turn)?,
        exposure_s: args.exposure_ms.unwrap_or(f64::NAN) / 1e3,
        nsr: args.deblur_nsr,
    };
    let sharp = Deblurrer::new(&camera)
        .deblur(&gray, &settings)
        .map_err(|e| anyhow!("{}: {e}", image.display()))?;
    if let Some(p) = &args.deblur_out {
        let img = image::GrayImage::from_raw(sharp.width(), sharp.height(), sharp.data().to_vec())
            .ok_or_else(|| anyhow!("deblurred image of the wrong size"))?;
        let mut png = Vec::new();
        img.write_to(&mut std::io::Cursor::new(&mut png), image::ImageFormat::Png)?;
        files::write_all_or_nothing(&[(p.clone(), png)])?;
    }
    Ok(sharp)
}

/// Every tag in an image.
pub fn detect(args: &DetectArgs) -> Result<()> {
    let mut det = Detector::new(&DetectorConfig::default())?;
    if args.serve {
        return serve(&mut det);
    }
    if args.jsonl {
        return detect_lines(args, &mut det);
    }
    let [image] = args.images.as_slice() else {
        bail!(
            "detect: {} images given: give one, or --jsonl for several",
            args.images.len()
        );
    };
    let gray = deblurred(args, image, read_gray(image)?)?;
    let found: Vec<Detection> = det.detect(&gray);
    let blobs = if args.blobs {
        Some(find_blobs(&gray, &BlobConfig::default())?)
    } else {
        None
    };
    if args.json {
        let mut v = json!({ "detections": found });
        if let Some(b) = &blobs {
            v["blobs"] = serde_json::to_value(b)?;
        }
        crate::say!("{}", serde_json::to_string_pretty(&v)?);
    } else {
        crate::say!("{} tags in {}", found.len(), image.display());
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
        for b in blobs.iter().flatten() {
            let [x0, y0, x1, y1] = b.bbox_px;
            crate::say!(
                "candidate  box ({x0}, {y0})-({x1}, {y1})  centre ({:7.2}, {:7.2})  fill {:.2}  margin {:.1}x",
                b.center_px[0],
                b.center_px[1],
                b.fill,
                b.margin_ratio
            );
        }
    }
    Ok(())
}

/// A detection as a line of the detections format (without its image).
fn detection_line(d: &Detection) -> serde_json::Value {
    json!({
        "id": d.id,
        "corners_px": d.corners_px,
        "family": swarmcam_core::labels::TAG_FAMILY,
        "score": d.decision_margin,
        "hamming": d.hamming,
    })
}

/// `detect --serve`: a reply a request, until the end of standard input.
fn serve(det: &mut Detector) -> Result<()> {
    use std::io::{BufRead, Write};
    let stdin = std::io::stdin();
    let mut out = std::io::stdout().lock();
    for (n, line) in stdin.lock().lines().enumerate() {
        let line = line?;
        if line.trim().is_empty() {
            continue;
        }
        let request: serde_json::Value = serde_json::from_str(&line)
            .map_err(|e| anyhow!("detect --serve: request {}: {e}", n + 1))?;
        let Some(image) = request["image"].as_str() else {
            bail!(
                "detect --serve: request {}: no \"image\" (give {{\"image\": PATH}})",
                n + 1
            );
        };
        let found = det.detect(&read_gray(Path::new(image))?);
        let reply: Vec<serde_json::Value> = found.iter().map(detection_line).collect();
        writeln!(out, "{}", serde_json::Value::Array(reply))?;
        out.flush()?;
    }
    Ok(())
}

/// `detect --jsonl`: a line a detection of every image, in `score`'s detections format.
fn detect_lines(args: &DetectArgs, det: &mut Detector) -> Result<()> {
    if args.images.len() > 1 && args.deblur_out.is_some() {
        bail!("--deblur-out: give one image to write one deblurred image");
    }
    for image in &args.images {
        let gray = deblurred(args, image, read_gray(image)?)?;
        for d in det.detect(&gray) {
            let mut line = detection_line(&d);
            line["image"] = image.display().to_string().into();
            crate::say!("{line}");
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
    #[arg(long, value_enum, default_value_t = MapModel::Paper)]
    model: MapModel,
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

/// A pixel to the robot frame and the world.
pub fn map_pixel(args: &MapArgs) -> Result<()> {
    let (row, col) = parse_pair("--pixel", &args.pixel, "ROW,COL")?;
    let cam = CameraModel::from_name_or_file(&args.camera)?;
    let m = args.model.mapper(&cam);
    let pose = match &args.pose {
        Some(p) => parse_pose(p)?,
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
    gpu: GpuArgs,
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
pub fn fov(args: &FovArgs) -> Result<()> {
    let cam = CameraModel::from_name_or_file(&args.camera)?;
    if let Some(p) = &args.plot {
        check_extension(p, "png", "--plot")?;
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
        let png = plot::fov(&pts, w, h, &measured)?;
        files::write_all_or_nothing(&[(p.clone(), png)])?;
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
