//! Shared by the test modules: one renderer for the whole binary, rendering and detection
//! helpers.

use std::sync::OnceLock;

use swarmcam_core::{CameraModel, Pose2, Scene, SceneFile};
use swarmcam_renderer::{assets, Frame, Gpu, Renderer};

/// The renderer every test shares (device creation costs most of a second on lavapipe).
pub fn renderer() -> &'static Renderer {
    static R: OnceLock<Renderer> = OnceLock::new();
    R.get_or_init(|| {
        let gpu = Gpu::new(None).expect("a Vulkan adapter: apt-get install -y mesa-vulkan-drivers");
        Renderer::new(&gpu, &assets::default_dir()).expect("renderer")
    })
}

/// Renders one frame.
pub fn render(scene: &Scene, cam: &CameraModel, pose: &Pose2) -> Frame {
    let r = renderer();
    let s = r.upload_scene(scene).expect("upload scene");
    let t = r.target(cam).expect("target");
    r.render(&s, &t, pose).expect("render")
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

/// Luma (Rec. 601 on the sRGB codes, as webcams and OpenCV's RGB2GRAY do).
pub fn gray(frame: &Frame) -> Vec<u8> {
    frame
        .rgb
        .chunks_exact(3)
        .map(|p| (0.299 * p[0] as f32 + 0.587 * p[1] as f32 + 0.114 * p[2] as f32).round() as u8)
        .collect()
}

/// A detection as the C library reports it.
#[derive(Debug, Clone)]
pub struct Detected {
    pub id: u32,
    pub center: [f64; 2],
    pub corners: [[f64; 2]; 4],
}

/// Every tag36h11 detection in a frame, by the C AprilTag library (`apriltag` crate).
pub fn detect(frame: &Frame) -> Vec<Detected> {
    let (w, h) = (frame.width as usize, frame.height as usize);
    let mut img = apriltag::Image::zeros_with_alignment(w, h, 96).expect("image");
    let stride = img.stride();
    let g = gray(frame);
    {
        let buf = img.as_slice_mut();
        for y in 0..h {
            buf[y * stride..y * stride + w].copy_from_slice(&g[y * w..(y + 1) * w]);
        }
    }
    let mut det = apriltag::DetectorBuilder::new()
        .add_family_bits(apriltag::Family::tag_36h11(), 1)
        .build()
        .expect("detector");
    det.set_decimation(1.0);
    det.set_refine_edges(true);
    det.detect(&img)
        .into_iter()
        .map(|d| Detected {
            id: d.id() as u32,
            center: d.center(),
            corners: d.corners(),
        })
        .collect()
}
