//! `swarmcam sweep`: how detection and mapping degrade as one condition changes, over many
//! rendered frames with seeded poses and layouts.

use std::path::PathBuf;

use anyhow::{anyhow, bail, Context, Result};
use clap::Args;
use glam::DVec2;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::Serialize;

use swarmcam_core::detect::{Detector, DetectorConfig};
use swarmcam_core::gray::GrayImage;
use swarmcam_core::labels::{detection_of, set_blur, tag_labels, TagLabel};
use swarmcam_core::map::{self, CameraMapper, GroundMapper, Observation, CUBE_TAG_CENTRE_HEIGHT_M};
use swarmcam_core::scene::{CubeFile, Lighting, SceneFile, TagObject, CUBE_SIZE_M};
use swarmcam_core::{CameraModel, Pose2, Scene};
use swarmcam_renderer::{assets, Gpu, Renderer};
use swarmcam_sim_bridge::trial::{combined_blur_cells, read_fraction_smeared, VisibilityModel};

use crate::output;

/// Cubes a sweep frame.
const CUBES_A_FRAME: usize = 6;
/// A tag counts as labelled (readable in principle) when it is wholly in view and its image is
/// at least this many pixels on its shorter side.
const MIN_LABELLED_SIDE_PX: f64 = 10.0;

/// Arguments of `swarmcam sweep`.
#[derive(Args)]
pub struct SweepArgs {
    /// The condition swept: `speed` (m/s), `turn` (deg/s), `exposure` (ms), `sun-elevation`
    /// (deg; the lighting's sun, or one of 100,000 lux from azimuth 135 deg) or `sun-bearing`
    /// (deg: the sun's azimuth from the rover's heading, counter-clockwise; 0 is straight ahead)
    /// or `distance` (m: every cube that far ahead of the lens, instead of 0.3 to 1.2 m).
    #[arg(long)]
    param: String,
    /// Comma-separated values of the parameter.
    #[arg(long, value_name = "LIST", allow_hyphen_values = true)]
    values: String,
    /// Frames a value.
    #[arg(long, default_value_t = 20)]
    frames: u32,
    /// Seed of the poses, layouts and noise (each value sees the same frames).
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Forward speed where it is not the swept parameter, m/s.
    #[arg(long, default_value_t = 0.0, allow_hyphen_values = true)]
    speed: f64,
    /// Turn rate where it is not the swept parameter, deg/s.
    #[arg(long, default_value_t = 0.0, allow_hyphen_values = true)]
    turn: f64,
    /// Exposure where it is not the swept parameter, ms (default: auto-exposure).
    #[arg(long)]
    exposure_ms: Option<f64>,
    /// The sensor's shortest exposure, ms, where its auto-exposure stops (default: its own).
    #[arg(long, value_name = "MS", allow_hyphen_values = true)]
    min_exposure_ms: Option<f64>,
    /// Sun elevation where it is not the swept parameter, degrees (default: the lighting's).
    #[arg(long, allow_hyphen_values = true)]
    sun_elevation: Option<f64>,
    /// Lighting of every frame: `indoor` (default), `overcast` or `midday-sun`.
    #[arg(long, value_name = "PRESET", default_value = "indoor")]
    lighting: String,
    /// Camera preset or ROS camera_info file.
    #[arg(long, value_name = "NAME|FILE", default_value = "swarmie")]
    camera: String,
    /// A linear polariser in front of the lens.
    #[arg(long)]
    polarizer: bool,
    /// The detector's Gaussian blur before quad detection, pixels (0, the default; the base
    /// code's AprilTags port used a segmentation sigma of 0.8).
    #[arg(long, default_value_t = 0.0)]
    quad_sigma: f32,
    /// Also tally, over all values, the side tags read by how far the exposure smears them in
    /// units of their cells (the black square is 8 cells), against the trial's visibility
    /// model: each cube's side tag most squarely turned to the lens.
    #[arg(long)]
    by_smear: bool,
    /// Print JSON.
    #[arg(long)]
    json: bool,
    /// Plot the fraction of labelled tags read against the value.
    #[arg(long, value_name = "FILE.png")]
    plot: Option<PathBuf>,
    /// Also write every rendered frame as DIR/VALUE_FRAME.png (the folder is created).
    #[arg(long, value_name = "DIR")]
    frames_out: Option<PathBuf>,
    #[command(flatten)]
    gpu: crate::GpuArgs,
}

#[derive(Serialize)]
struct Point {
    value: f64,
    frames: u32,
    labelled: usize,
    detected: usize,
    fraction_read: f64,
    mean_blur_px: f64,
    mean_world_error_m: Option<f64>,
    mean_exposure_ms: f64,
}

/// Edges of `--by-smear`'s bins, cells; the last bin is open.
const SMEAR_BINS_CELLS: [f64; 11] = [0.0, 0.5, 0.85, 1.0, 1.1, 1.2, 1.3, 1.4, 1.5, 1.7, 2.0];

/// One `--by-smear` bin.
#[derive(Serialize)]
struct SmearBin {
    /// Smear from, to (cells; `None`: open).
    cells: [Option<f64>; 2],
    labelled: usize,
    read: usize,
    fraction_read: f64,
    /// The visibility model's mean chance for the bin's tags, from each tag's smear and cell
    /// size in its label (the smear and the image's own blur in quadrature).
    model: f64,
    /// The tags' mean smear, cells, from their labels (`blur_px` over a cell's side).
    mean_cells: f64,
    /// Their mean smear as the visibility model reckons it (turn x exposure x smear arm).
    mean_model_cells: f64,
    /// The side of their cells in the image, pixels, mean, from their labels.
    mean_cell_px: f64,
    /// The same as the visibility model reckons it ([`VisibilityModel::cell_px`]).
    mean_model_cell_px: f64,
}

/// One bin's sums.
#[derive(Clone, Copy, Default)]
struct SmearSums {
    tags: usize,
    read: usize,
    cells: f64,
    model_cells: f64,
    chance: f64,
    cell_px: f64,
    model_cell_px: f64,
}

/// `--by-smear`'s tallies, a bin each.
#[derive(Default)]
struct SmearTally {
    bins: [SmearSums; SMEAR_BINS_CELLS.len()],
}

/// One side tag as `--by-smear` counts it: from its label, and as the visibility model sees it.
struct SmearTag {
    cells: f64,
    cell_px: f64,
    model_cells: f64,
    model_cell_px: f64,
    read: bool,
}

impl SmearTally {
    fn add(&mut self, t: &SmearTag) {
        let bin = SMEAR_BINS_CELLS
            .iter()
            .rposition(|&e| t.cells >= e)
            .unwrap_or(0);
        let b = &mut self.bins[bin];
        b.tags += 1;
        b.read += t.read as usize;
        b.cells += t.cells;
        b.model_cells += t.model_cells;
        b.chance += read_fraction_smeared(combined_blur_cells(t.cells, t.cell_px));
        b.cell_px += t.cell_px;
        b.model_cell_px += t.model_cell_px;
    }

    fn rows(&self) -> Vec<SmearBin> {
        let mut rows = Vec::new();
        for (i, b) in self.bins.iter().enumerate() {
            if b.tags == 0 {
                continue;
            }
            let n = b.tags as f64;
            rows.push(SmearBin {
                cells: [
                    Some(SMEAR_BINS_CELLS[i]),
                    SMEAR_BINS_CELLS.get(i + 1).copied(),
                ],
                labelled: b.tags,
                read: b.read,
                fraction_read: b.read as f64 / n,
                model: b.chance / n,
                mean_cells: b.cells / n,
                mean_model_cells: b.model_cells / n,
                mean_cell_px: b.cell_px / n,
                mean_model_cell_px: b.model_cell_px / n,
            });
        }
        rows
    }
}

/// The tag's image area, px^2 (its corners' polygon).
fn quad_area(c: &[[f64; 2]; 4]) -> f64 {
    (0..4)
        .map(|i| {
            let (a, b) = (c[i], c[(i + 1) % 4]);
            a[0] * b[1] - b[0] * a[1]
        })
        .sum::<f64>()
        .abs()
        / 2.0
}

/// How far the exposure smears a tag in units of its cells: its centre's motion over the side
/// of a cell (an eighth of the black square's, from its image area).
fn smear_cells(l: &TagLabel) -> f64 {
    l.blur_px / cell_px(l).max(1e-9)
}

/// The side of a tag's cell in the image, pixels: an eighth of its black square's, from its area.
fn cell_px(l: &TagLabel) -> f64 {
    quad_area(&l.corners_px).sqrt() / 8.0
}

/// One frame's scenario: a rover pose and cubes scattered in its view, `ahead_m` (a range) in
/// front of the lens.
fn scenario(
    rng: &mut ChaCha8Rng,
    cam: &CameraModel,
    ahead_m: std::ops::Range<f64>,
) -> (Pose2, Vec<CubeFile>) {
    let pose = Pose2 {
        x_m: rng.random_range(-3.0..3.0),
        y_m: rng.random_range(-3.0..3.0),
        heading_rad: rng.random_range(0.0..std::f64::consts::TAU),
    };
    let mut cubes: Vec<CubeFile> = Vec::new();
    let mut placed: Vec<DVec2> = Vec::new();
    let mut tries = 0;
    while cubes.len() < CUBES_A_FRAME && tries < 200 {
        tries += 1;
        let ahead = if ahead_m.end > ahead_m.start {
            rng.random_range(ahead_m.clone())
        } else {
            ahead_m.start
        };
        let side = rng.random_range(-0.35..0.35) * ahead;
        let (s, c) = pose.heading_rad.sin_cos();
        let fwd = cam.mount.forward_m + ahead;
        let left = cam.mount.left_m + side;
        let p = DVec2::new(pose.x_m + fwd * c - left * s, pose.y_m + fwd * s + left * c);
        if placed.iter().any(|q| q.distance(p) < 0.12) {
            continue;
        }
        placed.push(p);
        cubes.push(CubeFile {
            position_m: [p.x, p.y],
            yaw_deg: rng.random_range(0.0..90.0),
            tag_id: None,
        });
    }
    (pose, cubes)
}

fn labelled(l: &TagLabel) -> bool {
    let c = l.corners_px.map(DVec2::from);
    let short = (c[1] - c[0]).length().min((c[0] - c[3]).length());
    l.visible_fraction == 1.0 && short >= MIN_LABELLED_SIDE_PX
}

/// Runs a sweep.
pub fn run(args: &SweepArgs) -> Result<()> {
    let values: Vec<f64> = args
        .values
        .split(',')
        .map(|v| {
            v.trim()
                .parse::<f64>()
                .ok()
                .filter(|x| x.is_finite())
                .ok_or_else(|| anyhow!("--values `{}`: `{v}` is not a finite number", args.values))
        })
        .collect::<Result<_>>()?;
    if values.is_empty() {
        bail!("--values: give at least one value");
    }
    if !matches!(
        args.param.as_str(),
        "speed" | "turn" | "exposure" | "sun-elevation" | "sun-bearing" | "distance"
    ) {
        bail!(
            "--param `{}`: use speed, turn, exposure, sun-elevation, sun-bearing or distance",
            args.param
        );
    }
    if args.frames == 0 || args.frames > 10_000 {
        bail!("--frames {}: use 1 to 10000", args.frames);
    }
    if let Some(p) = &args.plot {
        output::check_extension(p, "png", "--plot")?;
    }
    if let Some(dir) = &args.frames_out {
        std::fs::create_dir_all(dir)
            .with_context(|| format!("--frames-out {}: cannot create the folder", dir.display()))?;
    }
    let lighting = Lighting::from_name(&args.lighting)?;
    let cam = CameraModel::from_name_or_file(&args.camera)?;
    let gpu = Gpu::new(args.gpu.adapter.as_deref())?;
    let renderer = Renderer::new(&gpu, &assets::default_dir())?;
    let target = renderer.target(&cam)?;
    if !(args.quad_sigma.is_finite() && (0.0..=10.0).contains(&args.quad_sigma)) {
        bail!("--quad-sigma {}: use 0 to 10 pixels", args.quad_sigma);
    }
    let mut detector = Detector::new(&DetectorConfig {
        quad_sigma: args.quad_sigma,
        ..DetectorConfig::default()
    })?;
    let mapper = CameraMapper {
        camera: cam.clone(),
    };
    let mut points = Vec::new();
    let mut smear = SmearTally::default();
    let model = VisibilityModel::of_camera(swarmcam_core::fov::REPORT, &cam);
    for &value in &values {
        let mut rng = ChaCha8Rng::seed_from_u64(args.seed);
        let (mut lab, mut det, mut blur, mut err, mut n_err, mut exp) = (0, 0, 0.0, 0.0, 0, 0.0);
        for frame_index in 0..args.frames {
            let ahead = if args.param == "distance" {
                if !(0.05..=5.0).contains(&value) {
                    bail!("--values: distance {value} m: use 0.05 to 5 m");
                }
                value..value
            } else {
                0.3..1.2
            };
            let (pose, cubes) = scenario(&mut rng, &cam, ahead);
            let mut scene: Scene = SceneFile {
                cubes,
                ..Default::default()
            }
            .validate("sweep frame")?;
            scene.set_lighting(lighting);
            scene.set_sun(args.sun_elevation, None, None)?;
            match args.param.as_str() {
                "sun-elevation" => scene.set_sun(Some(value), None, None)?,
                "sun-bearing" => {
                    scene.set_sun(None, Some(pose.heading_rad.to_degrees() + value), None)?
                }
                _ => {}
            }
            let (mut speed, mut turn, mut exposure_ms) = (args.speed, args.turn, args.exposure_ms);
            match args.param.as_str() {
                "speed" => speed = value,
                "turn" => turn = value,
                "exposure" => exposure_ms = Some(value),
                _ => {}
            }
            let shot = crate::build_shot(
                &scene,
                &cam,
                pose,
                &crate::ShotSpec {
                    polarizer: args.polarizer,
                    speed_mps: speed,
                    turn_degps: turn,
                    exposure_ms,
                    min_exposure_ms: args.min_exposure_ms,
                    seed: args
                        .seed
                        .wrapping_mul(1_000_003)
                        .wrapping_add(frame_index as u64),
                    ..crate::ShotSpec::default()
                },
            )?;
            exp += shot.exposure.exposure_s * 1e3;
            let gpu_scene = renderer.upload_scene(&scene)?;
            let frame = renderer.render_shot(&gpu_scene, &target, &shot)?;
            let mut labels = tag_labels(&scene, &cam, &pose, &frame.range);
            set_blur(
                &mut labels,
                &scene,
                &cam,
                &pose,
                &shot.motion,
                shot.exposure.exposure_s,
            );
            if let Some(dir) = &args.frames_out {
                let img = image::RgbImage::from_raw(frame.width, frame.height, frame.rgb.clone())
                    .ok_or_else(|| anyhow!("frame buffer has the wrong size"))?;
                let path = dir.join(format!("{value}_{frame_index:04}.png"));
                output::write_all_or_nothing(&[(path, output::encode_png(&img)?)])?;
            }
            let gray = GrayImage::from_rgb(frame.width, frame.height, &frame.rgb)?;
            let found = detector.detect(&gray);
            let faces = scene.tag_faces();
            let read_as = |l: &TagLabel| detection_of(l, &found);
            if args.by_smear {
                // Per cube, as the visibility model counts: the side tag most squarely turned to
                // the lens (the largest image).
                let model = VisibilityModel {
                    exposure_s: shot.exposure.exposure_s,
                    ..model
                };
                let sides: Vec<&TagLabel> = labels
                    .iter()
                    .filter(|l| labelled(l) && l.face != "+z")
                    .collect();
                for l in &sides {
                    let frontal = sides
                        .iter()
                        .filter(|o| o.object == l.object)
                        .all(|o| quad_area(&o.corners_px) <= quad_area(&l.corners_px));
                    let face = faces
                        .iter()
                        .find(|f| f.object == l.object && f.face == l.face);
                    if let (true, Some(f), TagObject::Cube { index }) = (frontal, face, l.object) {
                        let cube = scene.cubes[index].position_m.extend(CUBE_SIZE_M / 2.0);
                        let normal = (f.center - cube).normalize();
                        let arm = model.smear_arm_m(&pose, f.center, normal);
                        smear.add(&SmearTag {
                            cells: smear_cells(l),
                            cell_px: cell_px(l),
                            model_cells: model.blur_cells(turn.to_radians(), arm),
                            model_cell_px: model.cell_px(&pose, f.center, normal),
                            read: read_as(l).is_some(),
                        });
                    }
                }
            }
            for l in labels.iter().filter(|l| labelled(l)) {
                lab += 1;
                blur += l.blur_px;
                let Some(d) = read_as(l) else {
                    continue;
                };
                det += 1;
                if l.face == "+z" {
                    continue;
                }
                let truth = faces
                    .iter()
                    .find(|f| f.object == l.object && f.face == l.face)
                    .map(|f| f.center.truncate());
                let obs = Observation {
                    pixel: DVec2::from(d.center_px),
                    height_m: CUBE_TAG_CENTRE_HEIGHT_M,
                    corners_px: None,
                };
                if let (Some(t), Ok(r)) = (truth, mapper.robot_point(&obs)) {
                    err += map::world_point(&pose, &cam, r).distance(t);
                    n_err += 1;
                }
            }
        }
        points.push(Point {
            value,
            frames: args.frames,
            labelled: lab,
            detected: det,
            fraction_read: if lab > 0 {
                det as f64 / lab as f64
            } else {
                0.0
            },
            mean_blur_px: if lab > 0 { blur / lab as f64 } else { 0.0 },
            mean_world_error_m: (n_err > 0).then(|| err / n_err as f64),
            mean_exposure_ms: exp / args.frames as f64,
        });
    }
    if let Some(p) = &args.plot {
        output::write_all_or_nothing(&[(p.clone(), plot(&points)?)])?;
    }
    if args.json {
        let mut v = serde_json::json!({
            "param": args.param,
            "camera": cam.name,
            "adapter": renderer.adapter_name(),
            "seed": args.seed,
            "base": {"speed_mps": args.speed, "turn_degps": args.turn, "exposure_ms": args.exposure_ms,
                "min_exposure_ms": args.min_exposure_ms, "lighting": args.lighting, "sun_elevation_deg": args.sun_elevation, "polarizer": args.polarizer},
            "points": points,
        });
        if args.by_smear {
            v["by_smear"] = serde_json::to_value(smear.rows())?;
        }
        crate::say!("{}", serde_json::to_string_pretty(&v)?);
    } else {
        crate::say!(
            "{:>10} {:>9} {:>9} {:>9} {:>9} {:>12} {:>12}",
            args.param,
            "labelled",
            "read",
            "fraction",
            "blur_px",
            "error_m",
            "exposure_ms"
        );
        for p in &points {
            crate::say!(
                "{:>10} {:>9} {:>9} {:>9.3} {:>9.2} {:>12} {:>12.3}",
                p.value,
                p.labelled,
                p.detected,
                p.fraction_read,
                p.mean_blur_px,
                p.mean_world_error_m
                    .map(|e| format!("{e:.4}"))
                    .unwrap_or_else(|| "-".into()),
                p.mean_exposure_ms
            );
        }
        if args.by_smear {
            crate::say!(
                "\n{:>11} {:>9} {:>9} {:>9} {:>9}",
                "smear_cells",
                "labelled",
                "read",
                "fraction",
                "model"
            );
            for b in smear.rows() {
                let cells = match b.cells {
                    [Some(lo), Some(hi)] => format!("{lo}-{hi}"),
                    [Some(lo), None] => format!("> {lo}"),
                    _ => "-".into(),
                };
                crate::say!(
                    "{:>11} {:>9} {:>9} {:>9.3} {:>9.3}",
                    cells,
                    b.labelled,
                    b.read,
                    b.fraction_read,
                    b.model
                );
            }
        }
    }
    Ok(())
}

/// Fraction read (0 to 1, up) against the value (left to right), a point a value, on a grid of
/// tenths.
fn plot(points: &[Point]) -> Result<Vec<u8>> {
    use image::{Rgb, RgbImage};
    use imageproc::drawing::{draw_filled_circle_mut, draw_line_segment_mut};
    let (w, h, m) = (480u32, 320u32, 30.0f32);
    let mut img = RgbImage::from_pixel(w, h, Rgb([255, 255, 255]));
    let lo = points.iter().map(|p| p.value).fold(f64::INFINITY, f64::min);
    let hi = points
        .iter()
        .map(|p| p.value)
        .fold(f64::NEG_INFINITY, f64::max);
    let span = if hi > lo { hi - lo } else { 1.0 };
    let to = |v: f64, f: f64| {
        (
            m + ((v - lo) / span) as f32 * (w as f32 - 2.0 * m),
            h as f32 - m - f as f32 * (h as f32 - 2.0 * m),
        )
    };
    for i in 0..=10 {
        let f = i as f64 / 10.0;
        draw_line_segment_mut(&mut img, to(lo, f), to(hi, f), Rgb([225, 225, 225]));
    }
    draw_line_segment_mut(&mut img, to(lo, 0.0), to(lo, 1.0), Rgb([0, 0, 0]));
    draw_line_segment_mut(&mut img, to(lo, 0.0), to(hi, 0.0), Rgb([0, 0, 0]));
    let blue = Rgb([30, 90, 220]);
    for pair in points.windows(2) {
        draw_line_segment_mut(
            &mut img,
            to(pair[0].value, pair[0].fraction_read),
            to(pair[1].value, pair[1].fraction_read),
            blue,
        );
    }
    for p in points {
        let (x, y) = to(p.value, p.fraction_read);
        draw_filled_circle_mut(&mut img, (x as i32, y as i32), 4, blue);
    }
    output::encode_png(&img)
}
