//! Shared by the test modules: one renderer for the whole binary, rendering and detection
//! helpers.

use std::sync::OnceLock;

use swarmcam_core::{CameraModel, Pose2, Scene, SceneFile};
use swarmcam_renderer::{assets, Frame, Gpu, Renderer};

/// A renderer on the first Vulkan adapter, set up by `set`.
fn new_renderer(set: impl FnOnce(&mut Renderer)) -> Renderer {
    let gpu = Gpu::new(None).expect("a Vulkan adapter: apt-get install -y mesa-vulkan-drivers");
    let mut r = Renderer::new(&gpu, &assets::default_dir()).expect("renderer");
    set(&mut r);
    r
}

/// The renderer every test shares (device creation costs most of a second on lavapipe).
pub fn renderer() -> &'static Renderer {
    static R: OnceLock<Renderer> = OnceLock::new();
    R.get_or_init(|| new_renderer(|_| {}))
}

/// A second renderer, for the tests that compare it with the first: it shades once per output
/// pixel from the visibility buffer (`Shading::Deferred`, issue 19).
pub fn deferred_renderer() -> &'static Renderer {
    static R: OnceLock<Renderer> = OnceLock::new();
    R.get_or_init(|| new_renderer(|r| r.set_shading(swarmcam_renderer::Shading::Deferred)))
}

/// A third renderer, for the tests that compare it with the first: its coarse sub-frames are
/// all drawn (`SubFrames::Drawn`; the first's are re-projected from the middle one, issue 19).
pub fn drawing_renderer() -> &'static Renderer {
    static R: OnceLock<Renderer> = OnceLock::new();
    R.get_or_init(|| new_renderer(|r| r.set_subframes(swarmcam_renderer::SubFrames::Drawn)))
}

/// Renders one frame.
pub fn render(scene: &Scene, cam: &CameraModel, pose: &Pose2) -> Frame {
    let r = renderer();
    let s = r.upload_scene(scene).expect("upload scene");
    let t = r.target(cam).expect("target");
    r.render(&s, &t, pose).expect("render")
}

/// [`render`] with the auto-exposure down to the sensor's row floor ([`at_the_row_floor`]).
pub fn render_at_the_row_floor(scene: &Scene, cam: &CameraModel, pose: &Pose2) -> Frame {
    let r = renderer();
    let s = r.upload_scene(scene).expect("upload scene");
    let t = r.target(cam).expect("target");
    let mut shot = swarmcam_renderer::Shot::still(scene, cam, *pose);
    at_the_row_floor(scene, &mut shot);
    r.render_shot(&s, &t, &shot).expect("render")
}

/// A scene from TOML text.
pub fn scene(toml: &str) -> Scene {
    SceneFile::from_toml(toml, std::path::Path::new("test.toml"))
        .and_then(|f| f.validate("test.toml"))
        .expect("test scene")
}

/// A scene file from `tests/data/`.
pub fn data_scene(name: &str) -> Scene {
    let p = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/data")
        .join(name);
    Scene::from_file(&p).expect("data scene")
}

/// Renders one clean frame: the camera's exposure (down to the sensor's row floor) without its
/// sensor noise.
pub fn render_clean(scene: &Scene, cam: &CameraModel, pose: &Pose2) -> Frame {
    render_clean_on(renderer(), scene, cam, pose)
}

/// Lets the shot's auto-exposure go down to the sensor's one row (the webcam before its floor
/// was fitted to the report's Fig. 7, issue 21), so that a sunny test scene is exposed about
/// right rather than washed out: for the tests of geometry and rendering, not of exposure.
pub fn at_the_row_floor(scene: &Scene, shot: &mut swarmcam_renderer::Shot) {
    let row = shot.sensor.shortest_exposure_s;
    if row > 0.0 {
        shot.set_min_exposure(scene, row).expect("the row floor");
    }
}

/// [`render_clean`] with renderer `r`, at the sensor's row floor ([`at_the_row_floor`]).
pub fn render_clean_on(r: &Renderer, scene: &Scene, cam: &CameraModel, pose: &Pose2) -> Frame {
    let s = r.upload_scene(scene).expect("upload scene");
    let t = r.target(cam).expect("target");
    let mut shot = swarmcam_renderer::Shot::still(scene, cam, *pose);
    at_the_row_floor(scene, &mut shot);
    shot.sensor = shot.sensor.noise_free();
    r.render_shot(&s, &t, &shot).expect("render")
}

/// The `swarmcam` binary under test.
pub fn swarmcam() -> std::process::Command {
    std::process::Command::new(env!("CARGO_BIN_EXE_swarmcam"))
}

/// A fresh, empty folder for a test: `swarmcam-GROUP-NAME-PID` in the temporary folder.
pub fn temp_dir(group: &str, name: &str) -> std::path::PathBuf {
    let d = std::env::temp_dir().join(format!("swarmcam-{group}-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).expect("temp dir");
    d
}

/// Runs `cmd`, which must succeed: its standard output.
pub fn run_ok(cmd: &mut std::process::Command) -> String {
    let o = cmd
        .output()
        .unwrap_or_else(|e| panic!("cannot run {cmd:?}: {e}"));
    let stdout = String::from_utf8_lossy(&o.stdout).into_owned();
    assert!(
        o.status.success(),
        "{cmd:?} failed: {stdout}{}",
        String::from_utf8_lossy(&o.stderr)
    );
    stdout
}

/// Every file under `dir` (links followed), by its path relative to `dir`.
pub fn files(dir: &std::path::Path) -> std::collections::BTreeMap<String, Vec<u8>> {
    let mut out = std::collections::BTreeMap::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                stack.push(p);
            } else {
                let rel = p.strip_prefix(dir).unwrap().to_string_lossy().into_owned();
                out.insert(rel, std::fs::read(&p).unwrap());
            }
        }
    }
    out
}

/// The Python with the reference readers (pycocotools, OpenCV) that `scripts/test` installs in
/// `target/coco-venv`, or `SWARMCAM_COCO_PYTHON`.
pub fn reference_python() -> std::path::PathBuf {
    let python = std::env::var_os("SWARMCAM_COCO_PYTHON")
        .map(std::path::PathBuf::from)
        .unwrap_or_else(|| {
            std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("target/coco-venv/bin/python")
        });
    assert!(
        python.exists(),
        "{}: no Python with pycocotools and OpenCV; run scripts/test (it installs one) or set SWARMCAM_COCO_PYTHON",
        python.display()
    );
    python
}

/// A dataset folder's frames whose label file is in place (a frame's last file: it is whole).
pub fn frames_done(out: &std::path::Path) -> usize {
    std::fs::read_dir(out.join("labels"))
        .map(|r| {
            r.filter_map(|e| e.ok())
                .filter(|e| !e.file_name().to_string_lossy().starts_with('.'))
                .count()
        })
        .unwrap_or(0)
}
