//! Golden images: one PNG per canonical view in `golden-images/` (sensor noise seeded), judged with NVIDIA's FLIP
//! (mean and 99th percentile of the per-pixel error). A failing case writes
//! `NAME-actual.png` and `NAME-difference.png` beside its golden; a missing golden fails;
//! only `SWARMCAM_BLESS=1 cargo test` writes one.

use std::path::{Path, PathBuf};

use swarmcam_core::motion::Motion;
use swarmcam_core::{CameraModel, Pose2, Scene};
use swarmcam_renderer::Shot;

use crate::common::{data_scene, render_at_the_row_floor};

/// FLIP mean error allowed. Set on llvmpipe (LLVM 15.0.6, 256 bits, Mesa 22.3.6), where
/// renders are byte-identical run to run (FLIP 0); the slack is for other adapters'
/// rasterisation and filtering. Measured by `issue_2_golden_tolerance_catches_broken_effects`:
/// `wall_corner` without the sun's shadows scores mean 0.35, `cluster` without the lens
/// distortion mean 0.061 and p99 0.52.
const MAX_FLIP_MEAN: f32 = 0.01;
/// FLIP 99th percentile allowed (same adapter and reasoning as [`MAX_FLIP_MEAN`]).
const MAX_FLIP_P99: f32 = 0.25;

fn golden_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("golden-images")
}

struct Case {
    name: &'static str,
    scene: Scene,
    camera: CameraModel,
    pose: Pose2,
    motion: Motion,
    polarizer: bool,
    /// Exposed down to the sensor's one row, as before the auto-exposure's floor was fitted
    /// to Fig. 7 (issue 21): the sunny views that test the renderer, not the exposure.
    row_floor: bool,
}

impl Case {
    /// The case's exposure: a still at the camera's auto-exposure, moving and through the
    /// polariser as the case says, noise seed 0.
    fn shot(&self) -> Shot {
        let mut shot = Shot::still(&self.scene, &self.camera, self.pose);
        shot.motion = self.motion;
        if self.row_floor {
            crate::common::at_the_row_floor(&self.scene, &mut shot);
        }
        if self.polarizer {
            shot = shot.with_polarizer(&self.scene);
        }
        shot
    }
}

/// A floor and a wall finish (issue 21): the practice arena's corner from 0.9 m, a cube
/// between, indoors.
fn surface_case(name: &'static str, ground: &str, walls: &str) -> Case {
    Case {
        name,
        scene: crate::common::scene(&format!(
            "[arena]\nsize_m = 4.8\n[ground]\nmaterial = \"{ground}\"\nseed = 1\n\
             [walls]\nmaterial = \"{walls}\"\n[[cube]]\nposition_m = [1.5, 1.55]\n"
        )),
        camera: CameraModel::swarmie(),
        pose: Pose2::new_deg(1.2, 1.2, 45.0),
        motion: Motion::default(),
        polarizer: false,
        row_floor: false,
    }
}

fn cases() -> Vec<Case> {
    let arena = Scene::default_arena();
    let mut midday = data_scene("cube_cluster.toml");
    midday.set_lighting(swarmcam_core::scene::Lighting::MiddaySun);
    vec![
        Case {
            name: "cube_0_3m",
            scene: data_scene("cube_0_3m.toml"),
            camera: CameraModel::swarmie(),
            pose: Pose2::new_deg(0.0, 0.0, 0.0),
            motion: Motion::default(),
            polarizer: false,
            row_floor: true,
        },
        Case {
            // The default arena's third pile, from 0.3 m south of its near edge.
            name: "cluster",
            scene: arena.clone(),
            camera: CameraModel::swarmie(),
            pose: Pose2::new_deg(0.8, -3.05, 90.0),
            motion: Motion::default(),
            polarizer: false,
            row_floor: true,
        },
        Case {
            // The first rover's start pose, facing the home plate's edge 0.8 m ahead.
            name: "home_plate_edge",
            scene: arena.clone(),
            camera: CameraModel::swarmie(),
            pose: Pose2::new_deg(1.308, 0.0, 180.0),
            motion: Motion::default(),
            polarizer: false,
            row_floor: true,
        },
        Case {
            // Facing the arena's north-east corner from 0.65 m, the walls' shadows on the floor.
            name: "wall_corner",
            scene: arena.clone(),
            camera: CameraModel::swarmie(),
            pose: Pose2::new_deg(6.9, 6.9, 45.0),
            motion: Motion::default(),
            polarizer: false,
            row_floor: true,
        },
        Case {
            // Turning left at 90 deg/s indoors: the sub-frames smear the cubes sideways.
            name: "blurred_turn",
            scene: data_scene("cube_cluster.toml"),
            camera: CameraModel::swarmie(),
            pose: Pose2::new_deg(0.0, 0.0, 0.0),
            motion: Motion::new(0.1, 90.0).unwrap(),
            polarizer: false,
            row_floor: false,
        },
        Case {
            // Midday sun on the five cubes, and the same through a polariser.
            name: "midday_sun",
            scene: midday.clone(),
            camera: CameraModel::swarmie(),
            pose: Pose2::new_deg(0.0, 0.0, 0.0),
            motion: Motion::default(),
            polarizer: false,
            row_floor: false,
        },
        Case {
            name: "midday_sun_polarizer",
            scene: midday,
            camera: CameraModel::swarmie(),
            pose: Pose2::new_deg(0.0, 0.0, 0.0),
            motion: Motion::default(),
            polarizer: true,
            row_floor: false,
        },
        Case {
            // Another rover 0.72 m ahead, its wheels hiding part of the cube behind it.
            name: "rover_in_view",
            scene: data_scene("rover_in_view.toml"),
            camera: CameraModel::swarmie(),
            pose: Pose2::new_deg(0.0, 0.0, 0.0),
            motion: Motion::default(),
            polarizer: false,
            row_floor: false,
        },
        Case {
            // The colour webcam (issue 21): the cluster's cubes on the gym floor by plywood
            // walls, another rover beside them, indoors under warm 3,000 K light that the
            // grey-world white balance undoes.
            name: "colour_webcam",
            scene: data_scene("colour_webcam.toml"),
            camera: CameraModel::swarmie(),
            pose: Pose2::new_deg(0.0, 0.0, 0.0),
            motion: Motion::default(),
            polarizer: false,
            row_floor: false,
        },
        surface_case("gym_floor", "gym-floor", "plywood"),
        surface_case("carpet", "carpet", "black-plastic"),
        surface_case("asphalt", "asphalt", "painted"),
        surface_case("turf", "turf", "painted"),
        surface_case("regolith", "regolith", "plywood"),
        Case {
            name: "gazebo_cluster",
            scene: arena,
            camera: CameraModel::gazebo(),
            pose: Pose2::new_deg(0.8, -3.05, 90.0),
            motion: Motion::default(),
            polarizer: false,
            row_floor: false,
        },
    ]
}

/// FLIP error map and its (mean, 99th percentile).
pub(crate) fn flip(
    reference: &image::RgbImage,
    test: &image::RgbImage,
) -> (nv_flip::FlipImageFloat, f32, f32) {
    let (w, h) = reference.dimensions();
    let r = nv_flip::FlipImageRgb8::with_data(w, h, reference.as_raw());
    let t = nv_flip::FlipImageRgb8::with_data(w, h, test.as_raw());
    let map = nv_flip::flip(r, t, nv_flip::DEFAULT_PIXELS_PER_DEGREE);
    let mut pool = nv_flip::FlipPool::from_image(&map);
    let mean = pool.mean();
    let p99 = pool.get_percentile(0.99, false);
    (map, mean, p99)
}

#[test]
fn issue_2_golden_images() {
    let bless = std::env::var("SWARMCAM_BLESS")
        .map(|v| v == "1")
        .unwrap_or(false);
    let dir = golden_dir();
    let mut failures = Vec::new();
    for case in cases() {
        // Every case with the sensor's noise, seed 0 (the gazebo case: the official
        // simulator's Gaussian noise).
        let r = crate::common::renderer();
        let g = r.upload_scene(&case.scene).unwrap();
        let t = r.target(&case.camera).unwrap();
        let frame = r.render_shot(&g, &t, &case.shot()).unwrap();
        let actual = frame.to_image();
        let path = dir.join(format!("{}.png", case.name));
        if bless {
            actual.save(&path).expect("write golden");
            eprintln!("blessed {}", path.display());
            continue;
        }
        let Ok(golden) = image::open(&path) else {
            failures.push(format!(
                "{}: no golden image; run `SWARMCAM_BLESS=1 cargo test golden` to write it",
                path.display()
            ));
            continue;
        };
        let golden = golden.to_rgb8();
        if golden.dimensions() != actual.dimensions() {
            failures.push(format!(
                "{}: size {:?} != {:?}",
                case.name,
                golden.dimensions(),
                actual.dimensions()
            ));
            continue;
        }
        let (map, mean, p99) = flip(&golden, &actual);
        eprintln!("{}: FLIP mean {mean:.5}, p99 {p99:.5}", case.name);
        if mean > MAX_FLIP_MEAN || p99 > MAX_FLIP_P99 {
            actual
                .save(dir.join(format!("{}-actual.png", case.name)))
                .expect("write actual");
            let diff = map.apply_color_lut(&nv_flip::magma_lut());
            image::RgbImage::from_raw(diff.width(), diff.height(), diff.to_vec())
                .expect("difference image")
                .save(dir.join(format!("{}-difference.png", case.name)))
                .expect("write difference");
            failures.push(format!(
                "{}: FLIP mean {mean:.4} (max {MAX_FLIP_MEAN}), p99 {p99:.4} (max {MAX_FLIP_P99}); see {}-actual.png and -difference.png",
                case.name, case.name
            ));
        }
    }
    assert!(
        failures.is_empty(),
        "golden images differ:\n{}",
        failures.join("\n")
    );
}

/// The tolerances still catch a broken effect: the same corner without the sun's shadows, or
/// with the lens distortion gone, fails them (exposed down to the row floor, as the goldens of
/// those views are).
#[test]
fn issue_2_golden_tolerance_catches_broken_effects() {
    let arena = Scene::default_arena();
    let pose = Pose2::new_deg(6.9, 6.9, 45.0);
    let good = render_at_the_row_floor(&arena, &CameraModel::swarmie(), &pose).to_image();
    // No shadows: the same light, all of it diffuse from above.
    let mut shadowless = arena.clone();
    shadowless.ambient_lux = arena.horizontal_illuminance_lux();
    shadowless.sun = None;
    let broken = render_at_the_row_floor(&shadowless, &CameraModel::swarmie(), &pose).to_image();
    let (_, mean, p99) = flip(&good, &broken);
    eprintln!("shadowless: {mean} {p99}");
    assert!(
        mean > MAX_FLIP_MEAN || p99 > MAX_FLIP_P99,
        "shadowless: mean {mean}, p99 {p99}"
    );
    // No distortion, on the cluster view.
    let pose = Pose2::new_deg(0.8, -3.05, 90.0);
    let good = render_at_the_row_floor(&arena, &CameraModel::swarmie(), &pose).to_image();
    let mut pinhole = CameraModel::swarmie();
    pinhole.distortion = Default::default();
    let broken = render_at_the_row_floor(&arena, &pinhole, &pose).to_image();
    let (_, mean, p99) = flip(&good, &broken);
    eprintln!("undistorted: {mean} {p99}");
    assert!(
        mean > MAX_FLIP_MEAN || p99 > MAX_FLIP_P99,
        "undistorted: mean {mean}, p99 {p99}"
    );
}

/// FLIP mean allowed for a golden view shaded once per output pixel (issue 19's deferred
/// shading, not the default) against the golden, which the scene pass shaded fragment by
/// fragment. Deferred shading does not meet [`MAX_FLIP_MEAN`]: its worst view, `cluster`
/// (tag and geometry edges everywhere), scores mean 0.075 and p99 0.35 through the colour
/// webcam (0.071 and 0.34 with the tags filtered trilinearly, before their cells were
/// box-filtered exactly; both paths are as close to the cells' exact coverage, `tag_filter`,
/// so what remains is how the two differ from it and the colour webcam's demosaic: BENCHMARKS.md,
/// "Shading once per output pixel"). This bound is that worst case with a margin, so that the
/// mode cannot get worse unnoticed.
const DEFERRED_MAX_FLIP_MEAN: f32 = 0.09;
/// FLIP 99th percentile allowed (as [`DEFERRED_MAX_FLIP_MEAN`]).
const DEFERRED_MAX_FLIP_P99: f32 = 0.4;

/// Every golden view of the default floor and walls shaded once per output pixel (the others
/// are refused in one line): the same range and instance ids as the
/// scene pass's (both come from the same supersampled surface), and an image within
/// [`DEFERRED_MAX_FLIP_MEAN`] of the golden; an exposure drawn coarse (the blurred turn) does
/// not use the visibility buffer and keeps the golden's bytes.
#[test]
fn issue_19_deferred_shading_against_the_goldens() {
    let dir = golden_dir();
    let (forward, deferred) = (
        crate::common::renderer(),
        crate::common::deferred_renderer(),
    );
    let mut worst = (0.0f32, 0.0f32);
    for case in cases() {
        if case.scene.ground.0 != swarmcam_core::scene::GroundMaterial::Concrete
            || case.scene.walls != swarmcam_core::scene::WallMaterial::Painted
        {
            // Deferred shading draws the models' own floor and walls only, and says so.
            let g = deferred.upload_scene(&case.scene).unwrap();
            let t = deferred.target(&case.camera).unwrap();
            let e = deferred.render_shot(&g, &t, &case.shot()).unwrap_err();
            assert!(
                e.to_string().contains("SWARMCAM_SHADING"),
                "{}: {e}",
                case.name
            );
            continue;
        }
        let frames = [forward, deferred].map(|r| {
            let g = r.upload_scene(&case.scene).unwrap();
            let t = r.target(&case.camera).unwrap();
            let mut shot = case.shot();
            shot.ids = true;
            let coarse = shot.coarse_subframes(&case.camera);
            (r.render_shot(&g, &t, &shot).unwrap(), coarse)
        });
        let [(f, coarse), (d, _)] = frames;
        assert!(f.range == d.range, "{}: range differs", case.name);
        assert!(f.ids == d.ids, "{}: instance ids differ", case.name);
        if coarse {
            assert!(
                f.rgb == d.rgb,
                "{}: drawn coarse, yet it differs",
                case.name
            );
            continue;
        }
        let golden = image::open(dir.join(format!("{}.png", case.name)))
            .unwrap()
            .to_rgb8();
        let (_, mean, p99) = flip(&golden, &d.to_image());
        eprintln!("{} deferred: FLIP mean {mean:.5}, p99 {p99:.5}", case.name);
        worst = (worst.0.max(mean), worst.1.max(p99));
        assert!(
            mean <= DEFERRED_MAX_FLIP_MEAN && p99 <= DEFERRED_MAX_FLIP_P99,
            "{}: deferred FLIP mean {mean:.4} (max {DEFERRED_MAX_FLIP_MEAN}), p99 {p99:.4} (max {DEFERRED_MAX_FLIP_P99})",
            case.name
        );
    }
    eprintln!(
        "deferred worst: FLIP mean {:.5}, p99 {:.5}",
        worst.0, worst.1
    );
}
