//! `swarmcam bench`: frame rates of the full pipeline, printed as a table or JSON.

use std::time::Instant;

use anyhow::Result;
use clap::Args;
use serde::Serialize;

use swarmcam_core::scene::rover_start_poses;
use swarmcam_core::{CameraModel, Pose2, Scene};
use swarmcam_renderer::{assets, Gpu, Renderer, Shading, Shot, SubFrames};

/// Arguments of `swarmcam bench`.
#[derive(Args)]
pub struct BenchArgs {
    /// Print JSON instead of a table.
    #[arg(long)]
    json: bool,
    /// Frames timed per case, after warm-up.
    #[arg(long, default_value_t = 300, value_parser = clap::value_parser!(u32).range(1..))]
    frames: u32,
    /// Frames of the `dataset` case (a whole dataset written to a temporary folder).
    #[arg(long, default_value_t = 200, value_parser = clap::value_parser!(u32).range(1..))]
    dataset_frames: u32,
    /// Run only these cases (repeat or separate with commas); all when not given.
    #[arg(long = "case", value_name = "NAME", value_delimiter = ',', value_parser = clap::builder::PossibleValuesParser::new(CASES))]
    cases: Vec<String>,
    #[command(flatten)]
    gpu: crate::args::GpuArgs,
}

#[derive(Serialize)]
struct Case {
    name: &'static str,
    /// Repetitions timed.
    frames: u32,
    /// Frames (or, for `map_*`, pixels) a second.
    frames_per_s: f64,
    /// Milliseconds a frame (mean; median for `detect`).
    ms_per_frame: f64,
}

impl Case {
    /// A case that ran `frames` repetitions in `seconds`.
    fn timed(name: &'static str, frames: u32, seconds: f64) -> Self {
        Case {
            name,
            frames,
            frames_per_s: frames as f64 / seconds,
            ms_per_frame: 1e3 * seconds / frames as f64,
        }
    }

    /// A case reported by the median of its `frames` repetitions, `median_s` seconds.
    fn median(name: &'static str, frames: u32, median_s: f64) -> Self {
        Case {
            name,
            frames,
            frames_per_s: 1.0 / median_s,
            ms_per_frame: 1e3 * median_s,
        }
    }
}

#[derive(Serialize)]
struct Report {
    adapter: String,
    cases: Vec<Case>,
    peak_rss_mb: Option<f64>,
}

/// The cases, in the order they run.
const CASES: [&str; 28] = [
    "still",
    "still_rgb",
    "still_start",
    "still_deferred",
    "batch16",
    "batch16_targets",
    "blur16",
    "blur16_drawn",
    "blur16_near",
    "blur16_near_drawn",
    "blur5",
    "blur5_drawn",
    "blur5_near",
    "blur5_near_drawn",
    "detect",
    "detect_noisy",
    "blobs",
    "blobs_noisy",
    "deblur",
    "map_paper",
    "map_camera",
    "map_tag_pose",
    "bridge",
    "bridge8",
    "trial",
    "trial_camera",
    "trial_camera_alone",
    "dataset",
];

/// Peak resident memory of this process (Linux `VmHWM`).
fn peak_rss_mb() -> Option<f64> {
    let s = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = s.lines().find(|l| l.starts_with("VmHWM:"))?;
    let kb: f64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kb / 1024.0)
}

/// Runs the benchmark cases.
pub fn run(args: &BenchArgs) -> Result<()> {
    let wanted = |name: &str| args.cases.is_empty() || args.cases.iter().any(|c| c == name);
    let gpu = Gpu::new(args.gpu.adapter.as_deref())?;
    let mut renderer = Renderer::new(&gpu, &assets::default_dir())?;
    let scene = Scene::default_arena();
    let gpu_scene = renderer.upload_scene(&scene)?;
    let target = renderer.target(&CameraModel::swarmie())?;
    let mut cases = Vec::new();
    if wanted("still") {
        let views = still_views(&scene, STILL_VIEWS, 0);
        cases.push(still_case(
            "still",
            &renderer,
            &gpu_scene,
            &target,
            args.frames,
            &|i| views[i as usize % views.len()],
        )?);
    }
    if wanted("still_rgb") {
        // The views of `still` through the webcam without its colour filter array (no mosaic,
        // white balance or ISP): `still` before the colour webcam was the default.
        let views = still_views(&scene, STILL_VIEWS, 0);
        let rgb = renderer.target(&CameraModel::swarmie_rgb())?;
        cases.push(still_case(
            "still_rgb",
            &renderer,
            &gpu_scene,
            &rgb,
            args.frames,
            &|i| views[i as usize % views.len()],
        )?);
    }
    if wanted("still_start") {
        // A drive round the start circle: every frame a different view of the default arena.
        let start = rover_start_poses(3)[0];
        let pose = |i: u32| Pose2 {
            heading_rad: start.heading_rad + i as f64 * 0.01,
            ..start
        };
        cases.push(still_case(
            "still_start",
            &renderer,
            &gpu_scene,
            &target,
            args.frames,
            &pose,
        )?);
    }
    if wanted("still_deferred") {
        // The views of `still`, shaded once per output pixel from the visibility buffer.
        let views = still_views(&scene, STILL_VIEWS, 0);
        let before = renderer.shading();
        renderer.set_shading(Shading::Deferred);
        let case = still_case(
            "still_deferred",
            &renderer,
            &gpu_scene,
            &target,
            args.frames,
            &|i| views[i as usize % views.len()],
        );
        renderer.set_shading(before);
        cases.push(case?);
    }
    for (name, own_targets) in [("batch16", false), ("batch16_targets", true)] {
        if wanted(name) {
            let case = batch16_case(
                (&renderer, &gpu_scene, &target),
                &scene,
                args.frames,
                own_targets,
            );
            cases.push(case?);
        }
    }
    cases.extend(blur_cases(
        &mut renderer,
        (&gpu_scene, &target, &scene),
        args.frames / 10,
        &wanted,
    )?);
    if [
        "detect",
        "detect_noisy",
        "map_paper",
        "map_camera",
        "map_tag_pose",
        "blobs",
        "blobs_noisy",
        "deblur",
    ]
    .iter()
    .any(|c| wanted(c))
    {
        let all = detect_and_map_cases(&renderer, &gpu_scene, &target, args.frames)?;
        cases.extend(all.into_iter().filter(|c| wanted(c.name)));
    }
    if wanted("bridge") {
        cases.push(bridge_case(args)?);
    }
    if wanted("bridge8") {
        cases.push(bridge8_case(args)?);
    }
    if wanted("trial") {
        cases.push(trial_case()?);
    }
    for (name, alone) in [("trial_camera", false), ("trial_camera_alone", true)] {
        if wanted(name) {
            cases.push(trial_camera_case(name, alone, args)?);
        }
    }
    if wanted("dataset") {
        cases.push(dataset_case(args)?);
    }
    let report = Report {
        adapter: renderer.adapter_name().to_string(),
        cases,
        peak_rss_mb: peak_rss_mb(),
    };
    print(&report, args.json)
}

/// Prints `report`, as JSON or a table.
fn print(report: &Report, json: bool) -> Result<()> {
    if json {
        crate::say!("{}", serde_json::to_string_pretty(report)?);
        return Ok(());
    }
    crate::say!("adapter: {}", report.adapter);
    crate::say!(
        "{:<18} {:>8} {:>12} {:>12}",
        "case",
        "frames",
        "frames/s",
        "ms/frame"
    );
    for c in &report.cases {
        crate::say!(
            "{:<18} {:>8} {:>12.1} {:>12.3}",
            c.name,
            c.frames,
            c.frames_per_s,
            c.ms_per_frame
        );
    }
    if let Some(m) = report.peak_rss_mb {
        crate::say!("peak memory: {m:.0} MB");
    }
    Ok(())
}

/// Views in the `still` case's set.
const STILL_VIEWS: usize = 64;

/// The `still` case's views of the default arena: the golden `cluster` view (its third pile
/// from 0.3 m), then rovers whose lens is 0.2 to 0.75 m from a cube drawn with `seed` (the
/// camera sees the ground from 0.12 to 0.82 m ahead), facing it within 15 degrees, clear of
/// every cube and inside the walls: what a searching rover and the dataset's aimed frames see,
/// tags in view.
pub fn still_views(scene: &Scene, count: usize, seed: u64) -> Vec<Pose2> {
    use rand::{Rng, SeedableRng};
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    let lens_ahead_m = CameraModel::swarmie().mount.forward_m;
    let half = scene.arena.map_or(f64::INFINITY, |a| a.size_m / 2.0) - 0.3;
    let mut views = vec![Pose2::new_deg(0.8, -3.05, 90.0)];
    while views.len() < count && !scene.cubes.is_empty() {
        let cube = scene.cubes[rng.random_range(0..scene.cubes.len())].position_m;
        let away = rng.random_range(0.0..std::f64::consts::TAU);
        let dist = lens_ahead_m + rng.random_range(0.2..0.75);
        let base = cube + dist * glam::DVec2::new(away.cos(), away.sin());
        let clear = scene
            .cubes
            .iter()
            .all(|c| c.position_m.distance(base) > 0.25);
        if clear && base.x.abs() < half && base.y.abs() < half {
            let facing = (cube - base).to_angle() + rng.random_range(-0.26..0.26);
            views.push(Pose2 {
                x_m: base.x,
                y_m: base.y,
                heading_rad: facing,
            });
        }
    }
    views
}

/// A still case: `pose(i)` for frame `i`, after 10 warm-up frames (llvmpipe compiles shaders
/// on first use). `still` cycles through [`still_views`]; `still_start` (the `still` of
/// issues 2 to 17) is the default arena from the first rover's start pose, turning 0.01 rad a
/// frame, which mostly sees the home plate's edge and bare ground.
fn still_case(
    name: &'static str,
    renderer: &Renderer,
    gpu_scene: &swarmcam_renderer::gpu_scene::GpuScene,
    target: &swarmcam_renderer::RenderTarget,
    frames: u32,
    pose: &dyn Fn(u32) -> Pose2,
) -> Result<Case> {
    for i in 0..10 {
        renderer.render(gpu_scene, target, &pose(i))?;
    }
    let t0 = Instant::now();
    for i in 0..frames {
        let frame = renderer.render(gpu_scene, target, &pose(i))?;
        std::hint::black_box(&frame);
    }
    let s = t0.elapsed().as_secs_f64();
    Ok(Case::timed(name, frames, s))
}

/// Views in a `batch16` submission.
const BATCH: usize = 16;

/// `batch16`: [`still_views`] 16 at a time, each batch one submission through `target` (the
/// webcam's, as `still`'s: [`Renderer::render_many`]), after one warm-up batch; `frames` counts
/// views. With `own_targets` (`batch16_targets`), each view of a batch into a target of its
/// own ([`Renderer::render_shots`], 16 more targets' memory).
fn batch16_case(
    (renderer, gpu_scene, target): (
        &Renderer,
        &swarmcam_renderer::gpu_scene::GpuScene,
        &swarmcam_renderer::RenderTarget,
    ),
    scene: &Scene,
    frames: u32,
    own_targets: bool,
) -> Result<Case> {
    let cam = CameraModel::swarmie();
    let views = still_views(scene, STILL_VIEWS, 0);
    let count = if own_targets { BATCH } else { 0 };
    let targets = (0..count)
        .map(|_| renderer.target(&cam))
        .collect::<Result<Vec<_>, _>>()?;
    let batch = |b: usize| -> Result<()> {
        let shots: Vec<Shot> = (0..BATCH)
            .map(|k| Shot::still(scene, &cam, views[(b * BATCH + k) % views.len()]))
            .collect();
        if own_targets {
            let jobs: Vec<_> = targets.iter().zip(&shots).collect();
            std::hint::black_box(renderer.render_shots(gpu_scene, &jobs)?);
        } else {
            let jobs: Vec<_> = shots.iter().map(|s| (gpu_scene, s)).collect();
            std::hint::black_box(renderer.render_many(target, &jobs)?);
        }
        Ok(())
    };
    batch(0)?;
    let batches = (frames as usize).div_ceil(BATCH).max(1);
    let t0 = Instant::now();
    for b in 0..batches {
        batch(b)?;
    }
    let s = t0.elapsed().as_secs_f64();
    let name = if own_targets {
        "batch16_targets"
    } else {
        "batch16"
    };
    Ok(Case::timed(name, (batches * BATCH) as u32, s))
}

/// The median of `n` timed calls of `f`, seconds.
fn median_s(n: u32, mut f: impl FnMut()) -> f64 {
    let mut times: Vec<f64> = (0..n.max(1))
        .map(|_| {
            let t = Instant::now();
            f();
            t.elapsed().as_secs_f64()
        })
        .collect();
    times.sort_by(f64::total_cmp);
    times[times.len() / 2]
}

/// `detect`, `detect_noisy`: the median time to detect the tags of one rendered frame (a view
/// of a pile in the sun); `blobs`, `blobs_noisy`: the same frames through the tag-candidate
/// blob detector; `deblur`: the noisy frame deblurred for a 60 deg/s turn in a 10 ms exposure
/// (`swarmcam_core::deblur`: every tile deconvolved); `map_paper`, `map_camera`: pixels a
/// second through each ground model;
/// `map_tag_pose`: tags a second through the homography decomposition.
fn detect_and_map_cases(
    renderer: &Renderer,
    scene: &swarmcam_renderer::gpu_scene::GpuScene,
    target: &swarmcam_renderer::RenderTarget,
    n: u32,
) -> Result<Vec<Case>> {
    use swarmcam_core::detect::{Detector, DetectorConfig};
    use swarmcam_core::gray::GrayImage;
    use swarmcam_core::map::{CameraMapper, GroundMapper, Observation, PaperModel, TagPoseMapper};
    let cam = CameraModel::swarmie();
    let pose = Pose2::new_deg(0.8, -3.05, 90.0);
    let mut shot = swarmcam_renderer::Shot::still(&scene.scene, &cam, pose);
    let noisy = renderer.render_shot(scene, target, &shot)?;
    shot.sensor = shot.sensor.noise_free();
    let frame = renderer.render_shot(scene, target, &shot)?;
    let mut det = Detector::new(&DetectorConfig::default())?;
    let mut cases = Vec::new();
    let mut found = Vec::new();
    // `detect` on the clean frame (the case), `detect_noisy` with the webcam's noise,
    // whose grain gives the quad search many more candidates.
    for (name, f) in [("detect", &frame), ("detect_noisy", &noisy)] {
        let gray = GrayImage::from_rgb(f.width, f.height, &f.rgb)?;
        let median = median_s(n, || {
            std::hint::black_box(det.detect(&gray));
        });
        if found.is_empty() {
            found = det.detect(&gray);
        }
        cases.push(Case::median(name, n, median));
    }
    let config = swarmcam_core::blob::BlobConfig::default();
    for (name, f) in [("blobs", &frame), ("blobs_noisy", &noisy)] {
        let gray = GrayImage::from_rgb(f.width, f.height, &f.rgb)?;
        let median = median_s(n, || {
            let _ = std::hint::black_box(swarmcam_core::blob::find_blobs(&gray, &config));
        });
        cases.push(Case::median(name, n, median));
    }
    {
        use swarmcam_core::deblur::{DeblurSettings, Deblurrer};
        let gray = GrayImage::from_rgb(noisy.width, noisy.height, &noisy.rgb)?;
        let settings = DeblurSettings {
            motion: swarmcam_core::motion::Motion::new(0.0, 60.0)?,
            exposure_s: 0.01,
            nsr: None,
        };
        let mut deblurrer = Deblurrer::new(&cam);
        let median = median_s(n, || {
            let _ = std::hint::black_box(deblurrer.deblur(&gray, &settings));
        });
        cases.push(Case::median("deblur", n, median));
    }
    let pixels: Vec<Observation> = (0..frame.height)
        .flat_map(|y| (0..frame.width).map(move |x| (x, y)))
        .map(|(x, y)| Observation::ground(glam::DVec2::new(x as f64 + 0.5, y as f64 + 0.5)))
        .collect();
    let models: [(&'static str, Box<dyn GroundMapper>); 2] = [
        ("map_paper", Box::new(PaperModel::default())),
        (
            "map_camera",
            Box::new(CameraMapper {
                camera: cam.clone(),
            }),
        ),
    ];
    for (name, m) in models {
        let t = Instant::now();
        for p in &pixels {
            let _ = std::hint::black_box(m.robot_point(p));
        }
        let s = t.elapsed().as_secs_f64();
        cases.push(Case::timed(name, pixels.len() as u32, s));
    }
    if let Some(d) = found.first() {
        let m = TagPoseMapper::new(cam);
        let obs = Observation {
            pixel: glam::DVec2::from(d.center_px),
            height_m: 0.0,
            corners_px: Some(d.corners_px),
        };
        let reps = 100_000u32;
        let t = Instant::now();
        for _ in 0..reps {
            let _ = std::hint::black_box(m.robot_point(std::hint::black_box(&obs)));
        }
        let s = t.elapsed().as_secs_f64();
        cases.push(Case::timed("map_tag_pose", reps, s));
    }
    Ok(cases)
}

/// The blurred cases that `wanted` names, through `renderer` (its sub-frames set as each asks,
/// then restored) on `scene` (uploaded as `gpu_scene`) into `target`, `frames` each.
fn blur_cases(
    renderer: &mut Renderer,
    (gpu_scene, target, scene): (
        &swarmcam_renderer::gpu_scene::GpuScene,
        &swarmcam_renderer::RenderTarget,
        &Scene,
    ),
    frames: u32,
    wanted: &dyn Fn(&str) -> bool,
) -> Result<Vec<Case>> {
    let mut cases = Vec::new();
    // blur16 (coarse sub-frames) and blur5 (a lightly blurred exposure's, supersampled when
    // drawn): re-projected from the middle one (the default), and all drawn (the renderer
    // before issue 19's item 3).
    // blur16_near: blur16's motion over the views of `still` (cubes near), indoors (a 10 ms
    // exposure, so the lens travels a few millimetres): re-projected sub-frames draw the near
    // cubes' parts of their tiles directly. blur5_near: blur5's over the same: a re-projected
    // fine sub-frame whose near cubes move against their background is drawn.
    let indoor = Scene {
        sun: None,
        ambient_lux: swarmcam_core::scene::INDOOR_ILLUMINANCE_LUX,
        ..scene.clone()
    };
    let near_views = still_views(&indoor, STILL_VIEWS, 0);
    let near_cases = [
        "blur16_near",
        "blur16_near_drawn",
        "blur5_near",
        "blur5_near_drawn",
    ];
    let indoor_gpu = if near_cases.iter().any(|c| wanted(c)) {
        Some(renderer.upload_scene(&indoor)?)
    } else {
        None
    };
    for (name, subframes, blur, near) in [
        ("blur16", renderer.subframes(), BLUR16, false),
        ("blur16_drawn", SubFrames::Drawn, BLUR16, false),
        ("blur16_near", renderer.subframes(), BLUR16, true),
        ("blur16_near_drawn", SubFrames::Drawn, BLUR16, true),
        ("blur5", renderer.subframes(), BLUR5, false),
        ("blur5_drawn", SubFrames::Drawn, BLUR5, false),
        ("blur5_near", renderer.subframes(), BLUR5, true),
        ("blur5_near_drawn", SubFrames::Drawn, BLUR5, true),
    ] {
        if wanted(name) {
            let before = renderer.subframes();
            renderer.set_subframes(subframes);
            let (gpu, plain, views) = match (near, &indoor_gpu) {
                (true, Some(g)) => (g, &indoor, Some(&near_views[..])),
                _ => (gpu_scene, scene, None),
            };
            let case = blur_case((name, renderer, blur), gpu, target, (plain, views), frames);
            renderer.set_subframes(before);
            cases.push(case?);
        }
    }
    Ok(cases)
}

/// A blurred case's motion: forward speed (m/s), turn (deg/s), sub-frames asked for.
type Blur = (f64, f64, usize);
/// `blur16`: driving 0.2 m/s and turning 60 deg/s, 16 sub-frames (17: the count is made odd so
/// that one falls on the frame's time), drawn coarse.
const BLUR16: Blur = (0.2, 60.0, 16);
/// `blur5`: driving 0.2 m/s and turning 20 deg/s, 5 sub-frames, supersampled when drawn.
const BLUR5: Blur = (0.2, 20.0, 5);

/// A blurred case: the first rover's start pose, turning a little more every frame (or, given
/// `views`, each in turn), moving during the exposure as `blur` says, the full sensor chain,
/// noise included.
fn blur_case(
    (name, renderer, (speed, turn, subframes)): (&'static str, &Renderer, Blur),
    scene: &swarmcam_renderer::gpu_scene::GpuScene,
    target: &swarmcam_renderer::RenderTarget,
    (plain, views): (&Scene, Option<&[Pose2]>),
    frames: u32,
) -> Result<Case> {
    let frames = frames.max(5);
    let cam = CameraModel::swarmie();
    let start = rover_start_poses(3)[0];
    let pose = |i: u32| match views {
        Some(v) => v[i as usize % v.len()],
        None => Pose2 {
            heading_rad: start.heading_rad + i as f64 * 0.01,
            ..start
        },
    };
    let mut shot = swarmcam_renderer::Shot::still(plain, &cam, pose(0));
    shot.motion = swarmcam_core::motion::Motion::new(speed, turn)?;
    shot.subframes = Some(subframes);
    for i in 0..3 {
        shot.seed = i as u64;
        shot.pose = pose(i);
        renderer.render_shot(scene, target, &shot)?;
    }
    let t0 = Instant::now();
    for i in 0..frames {
        shot.seed = i as u64;
        shot.pose = pose(i);
        std::hint::black_box(renderer.render_shot(scene, target, &shot)?);
    }
    let s = t0.elapsed().as_secs_f64();
    Ok(Case::timed(name, frames, s))
}

/// `dataset`: end to end, the default config into a temporary folder with two jobs (render,
/// sensor, labels, PNG, hashes, writes, then the COCO file and the manifest), frames a second
/// including the jobs' start-up.
fn dataset_case(args: &BenchArgs) -> Result<Case> {
    let frames = args.dataset_frames.max(1);
    let out = std::env::temp_dir().join(format!("swarmcam-bench-dataset-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&out);
    let run = swarmcam_app::dataset::Run {
        out: out.clone(),
        count: frames as u64,
        seed: 0,
        config: swarmcam_core::dataset::DatasetConfig::default(),
        jobs: 2,
        shard: None,
        resume: false,
        adapter: args.gpu.adapter.clone(),
        preview: true,
    };
    let result = swarmcam_app::dataset::make(&run, &mut |_, _| {});
    let _ = std::fs::remove_dir_all(&out);
    let s = result?.seconds;
    Ok(Case::timed("dataset", frames, s))
}

/// A bridge in this process listening on a free loopback port, and its address.
fn start_bridge(args: &BenchArgs) -> Result<std::net::SocketAddr> {
    let bridge = swarmcam_app::bridge::start(
        Scene::default_arena(),
        CameraModel::swarmie(),
        args.gpu.adapter.as_deref(),
        std::time::Duration::from_secs(30),
    )?;
    let listener = std::net::TcpListener::bind("127.0.0.1:0")?;
    let addr = listener.local_addr()?;
    std::thread::spawn(move || bridge.serve_tcp(listener));
    Ok(addr)
}

/// A bridge client: sends `frame` requests of robot `robot` round the first start pose.
struct BridgeClient {
    reader: std::io::BufReader<std::net::TcpStream>,
    writer: std::net::TcpStream,
    robot: String,
}

impl BridgeClient {
    fn connect(addr: std::net::SocketAddr, robot: &str) -> Result<Self> {
        let stream = std::net::TcpStream::connect(addr)?;
        stream.set_nodelay(true)?;
        Ok(BridgeClient {
            reader: std::io::BufReader::new(stream.try_clone()?),
            writer: stream,
            robot: robot.into(),
        })
    }

    /// Request `i`: the rover at the first start pose, turned `i` half degrees; its round trip.
    fn frame(&mut self, i: u32) -> Result<f64> {
        use std::io::{BufRead, Write};
        let start = rover_start_poses(3)[0];
        let heading = start.heading_rad.to_degrees() + i as f64 * 0.5;
        let request = serde_json::json!({"id": i, "op": "frame", "robot": self.robot,
            "pose": {"x_m": start.x_m, "y_m": start.y_m, "heading_deg": heading}});
        let t = Instant::now();
        writeln!(self.writer, "{request}")?;
        let mut reply = String::new();
        self.reader.read_line(&mut reply)?;
        if !reply.contains("\"ok\":true") {
            anyhow::bail!("bridge bench: {reply}");
        }
        Ok(t.elapsed().as_secs_f64())
    }
}

/// `bridge`: the round trip of one `frame` request on loopback (a JSON line to a bridge in this
/// process, rendered, detected, mapped, the PNG in base64 back), median over the frames.
fn bridge_case(args: &BenchArgs) -> Result<Case> {
    let mut client = BridgeClient::connect(start_bridge(args)?, "bench")?;
    let n = args.frames.clamp(10, 1000);
    for i in 0..10 {
        client.frame(i)?;
    }
    let mut times = (10..n + 10)
        .map(|i| client.frame(i))
        .collect::<Result<Vec<f64>>>()?;
    times.sort_by(f64::total_cmp);
    let median = times[times.len() / 2];
    Ok(Case::median("bridge", n, median))
}

/// Clients of `bridge8`.
const BRIDGE_CLIENTS: u32 = 8;

/// `bridge8`: eight clients, each with its robot, sending `frame` requests one after another
/// at once (the render thread renders the requests waiting together); frames/s over all,
/// after two warm-up requests each.
fn bridge8_case(args: &BenchArgs) -> Result<Case> {
    let addr = start_bridge(args)?;
    let each = (args.frames / BRIDGE_CLIENTS).clamp(2, 200);
    let mut clients = (0..BRIDGE_CLIENTS)
        .map(|k| BridgeClient::connect(addr, &format!("rover{k}")))
        .collect::<Result<Vec<_>>>()?;
    let run = |clients: &mut [BridgeClient], from: u32, to: u32| -> Result<()> {
        std::thread::scope(|s| {
            let handles: Vec<_> = clients
                .iter_mut()
                .map(|c| s.spawn(move || (from..to).try_for_each(|i| c.frame(i).map(|_| ()))))
                .collect();
            handles
                .into_iter()
                .try_for_each(|h| h.join().map_err(|_| anyhow::anyhow!("a client panicked"))?)
        })
    };
    run(&mut clients, 0, 2)?;
    let t = Instant::now();
    run(&mut clients, 2, 2 + each)?;
    let s = t.elapsed().as_secs_f64();
    Ok(Case::timed("bridge8", each * BRIDGE_CLIENTS, s))
}

/// `trial`: 6 base-code rovers for 30 simulated minutes with the visibility model, the weighted
/// search on the clustered layout; "frames" are simulated seconds, so frames/s is simulated
/// seconds a wall second.
fn trial_case() -> Result<Case> {
    use swarmcam_sim_bridge::trial::{self, TrialConfig};
    let model = swarmcam_app::trial::visibility_model()?;
    let config = TrialConfig {
        robots: 6,
        ..TrialConfig::default()
    };
    let t = Instant::now();
    std::hint::black_box(trial::run(&config, &mut model.clone(), &model)?);
    let s = t.elapsed().as_secs_f64();
    let simulated = 30 * 60;
    Ok(Case::timed("trial", simulated, s))
}

/// `trial_camera`: 3 base-code rovers for 2 simulated minutes with the camera in the loop
/// (rendered and detected frames), the weighted search on the clustered layout, a camera
/// tick's frames in one submission; `trial_camera_alone` the same with each frame alone (the
/// same trial). "Frames" are simulated seconds.
fn trial_camera_case(name: &'static str, alone: bool, args: &BenchArgs) -> Result<Case> {
    use swarmcam_app::trial::{CameraOptions, RenderedCamera};
    use swarmcam_sim_bridge::trial::{self, TrialConfig};
    let model = swarmcam_app::trial::visibility_model()?;
    let config = TrialConfig {
        minutes: 2.0,
        seed: 1,
        ..TrialConfig::default()
    };
    let options = CameraOptions {
        alone,
        ..CameraOptions::default()
    };
    let mut camera =
        RenderedCamera::with_options(args.gpu.adapter.as_deref(), config.arena_m, options)?;
    let t = Instant::now();
    std::hint::black_box(trial::run(&config, &mut camera, &model)?);
    let s = t.elapsed().as_secs_f64();
    Ok(Case::timed(name, 2 * 60, s))
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::DVec3;
    use swarmcam_core::frames::world_from_camera;

    #[test]
    fn still_views_are_seeded_and_see_a_cube() {
        let scene = Scene::default_arena();
        let views = still_views(&scene, STILL_VIEWS, 0);
        assert_eq!(views.len(), STILL_VIEWS);
        assert_eq!(views, still_views(&scene, STILL_VIEWS, 0));
        assert_eq!(views[0], Pose2::new_deg(0.8, -3.05, 90.0));
        // Each view has a cube's top centre (0.05 m up) in the image, by the core camera model.
        let cam = CameraModel::swarmie();
        for (k, v) in views.iter().enumerate() {
            let cam_from_world = world_from_camera(v, &cam.mount).inverse();
            let seen = scene.cubes.iter().any(|c| {
                let p = cam_from_world.transform_point3(DVec3::new(
                    c.position_m.x,
                    c.position_m.y,
                    0.05,
                ));
                cam.project_in_image(p).is_ok()
            });
            assert!(seen, "view {k} {v:?} sees no cube");
        }
    }
}
