//! The rovers' cameras in the simulator: each frame rendered from a rover's true pose and twist
//! with the world as it is (the cubes near it, the other rovers) and read by the detection
//! core, as `swarmcam ros` does; or, with `--targets model`, the trial's visibility model's
//! reading of the cubes and the home plate's tags, with no image.

use glam::{DVec2, DVec3};
use rand_chacha::ChaCha8Rng;
use swarmcam_app::sighting;
use swarmcam_core::detect::{Detection, Detector, DetectorConfig};
use swarmcam_core::map::{TagPose, TagPoseMapper};
use swarmcam_core::scene::{self, Cube, RESOURCE_TAG_ID};
use swarmcam_core::{CameraModel, Pose2, Scene};
use swarmcam_renderer::{assets, Frame, Gpu, RenderTarget, Renderer, Shot, ShotSpec};
use swarmcam_sim_bridge::trial::{Around, Camera as _, VisibilityModel};
use swarmcam_sim_bridge::world::swarm::Swarm;

use crate::convert;
use crate::Result;

/// Cubes and rovers farther than this from a camera are left out of its frame's scene (the
/// camera reads no tag beyond about 1.5 m), metres.
pub const NEAR_M: f64 = 2.5;

/// What one camera tick of a rover gives: the frame, where one was rendered, and the tags read.
pub struct Sight {
    /// The rendered frame (`--targets camera`).
    pub frame: Option<Frame>,
    /// Tags read: id and pose in the camera's optical frame.
    pub tags: Vec<(Detection, Option<TagPose>)>,
}

/// Where targets come from.
pub enum Eyes {
    /// The renderer and the detection core.
    Rendered(Box<Rendered>),
    /// The trial's visibility model.
    Model(Box<VisibilityModel>),
}

/// The renderer, its target, the detector and the tag-pose mapper.
pub struct Rendered {
    renderer: Renderer,
    target: RenderTarget,
    detector: Detector,
    mapper: TagPoseMapper,
}

impl Eyes {
    /// Rendered frames on the adapter whose name contains `adapter`.
    pub fn rendered(camera: &CameraModel, adapter: Option<&str>) -> Result<Self> {
        let gpu = Gpu::new(adapter)?;
        let renderer = Renderer::new(&gpu, &assets::default_dir())?;
        let target = renderer.target(camera)?;
        Ok(Eyes::Rendered(Box::new(Rendered {
            renderer,
            target,
            detector: Detector::new(&DetectorConfig::default())?,
            mapper: TagPoseMapper::new(camera.clone()),
        })))
    }

    /// The visibility model of `camera`.
    pub fn model(camera: &CameraModel) -> Result<Self> {
        let trapezoid = swarmcam_core::fov::analytic(camera)
            .map_err(|e| crate::Error::BadInput(format!("--camera: no visibility model: {e}")))?;
        Ok(Eyes::Model(Box::new(VisibilityModel::of_camera(
            trapezoid, camera,
        ))))
    }

    /// What rover `i`'s camera sees now; `spec` is the shot (its motion and seed replaced by the
    /// rover's and `seed`'s).
    #[allow(clippy::too_many_arguments)]
    pub fn look(
        &mut self,
        base: &Scene,
        camera: &CameraModel,
        swarm: &Swarm,
        i: usize,
        spec: &ShotSpec,
        seed: u64,
        rng: &mut ChaCha8Rng,
    ) -> Result<Sight> {
        let r = &swarm.rovers[i];
        let others: Vec<Pose2> = (0..swarm.rovers.len())
            .filter(|&j| j != i)
            .map(|j| swarm.rovers[j].pose)
            .collect();
        match self {
            Eyes::Rendered(e) => {
                let scene = view_scene(base, swarm, &r.pose, &others);
                let spec = ShotSpec {
                    speed_mps: r.twist.0,
                    turn_degps: r.twist.1.to_degrees(),
                    seed,
                    ..spec.clone()
                };
                let shot = Shot::from_spec(&scene, camera, r.pose, &spec)?;
                let gpu_scene = e.renderer.upload_scene(&scene)?;
                let frame = e.renderer.render_shot(&gpu_scene, &e.target, &shot)?;
                let found = sighting::detect_frame(&mut e.detector, &frame)?;
                let tags = found
                    .into_iter()
                    .map(|d| {
                        let pose = e.mapper.pose(&d.corners_px).ok();
                        (d, pose)
                    })
                    .collect();
                Ok(Sight {
                    frame: Some(frame),
                    tags,
                })
            }
            Eyes::Model(model) => {
                let around = Around {
                    cubes: &swarm.cubes.at,
                    rovers: &others,
                };
                let seen = model
                    .see(i, &r.pose, r.twist.0, r.twist.1, around, rng)
                    .map_err(|e| crate::Error::Ros(e.to_string()))?;
                let mut tags: Vec<_> = seen
                    .iter()
                    .map(|(_, local)| modelled(camera, *local, RESOURCE_TAG_ID, true))
                    .collect();
                tags.extend(home_tags_read(model, camera, base, &r.pose, r.twist.1, rng));
                Ok(Sight { frame: None, tags })
            }
        }
    }
}

/// The scene rover `pose` sees: the base scene (arena, home, light) with the cubes on the
/// ground and the other rovers within [`NEAR_M`].
fn view_scene(base: &Scene, swarm: &Swarm, pose: &Pose2, others: &[Pose2]) -> Scene {
    let mut scene = base.clone();
    let near = |p: DVec2| p.distance(pose.position()) < NEAR_M;
    scene.rovers = others
        .iter()
        .filter(|o| near(o.position()))
        .map(|o| scene::Rover {
            position_m: o.position(),
            heading_rad: o.heading_rad,
        })
        .collect();
    let c = &swarm.cubes;
    scene.cubes = (0..c.len())
        .filter(|&k| c.alive[k] && near(c.at[k]))
        .filter(|&k| !scene.rovers.iter().any(|r| r.covers(c.at[k], 0.0)))
        .map(|k| Cube {
            position_m: c.at[k],
            yaw_rad: 0.0,
            tag_id: RESOURCE_TAG_ID,
        })
        .collect();
    scene
}

/// A tag the model read, as a detection at `local` (the rover's frame, m) in the optical frame:
/// a cube's side tag turned to the lens (half a cube nearer, half a cube up), or a home tag flat
/// on the plate.
fn modelled(
    camera: &CameraModel,
    local: DVec2,
    id: u32,
    cube: bool,
) -> (Detection, Option<TagPose>) {
    let m = &camera.mount;
    let lens = DVec2::new(m.forward_m, m.left_m);
    let (mut at, z) = if cube {
        let half = scene::CUBE_SIZE_M / 2.0;
        let to = local - lens;
        (local - to.normalize_or_zero() * half, half)
    } else {
        (local, scene::HOME_THICKNESS_M)
    };
    at -= lens;
    let base = DVec3::new(at.x, at.y, z - m.height_m);
    let q = convert::optical_rotation(m.pitch_rad);
    let translation = q.inverse() * base;
    // No corners: the model reads no image; the base code uses the id and the pose.
    let detection = Detection {
        id,
        hamming: 0,
        decision_margin: 0.0,
        center_px: [0.0; 2],
        corners_px: [[0.0; 2]; 4],
        homography: [[0.0; 3]; 3],
    };
    let pose = TagPose {
        translation,
        rotation: glam::DMat3::IDENTITY,
    };
    (detection, Some(pose))
}

/// The home plate's tags the model reads from `pose` (flat tags, turning at `turn_radps`).
fn home_tags_read(
    model: &VisibilityModel,
    camera: &CameraModel,
    base: &Scene,
    pose: &Pose2,
    turn_radps: f64,
    rng: &mut ChaCha8Rng,
) -> Vec<(Detection, Option<TagPose>)> {
    use rand::Rng;
    let Some(home) = base.home_m else {
        return Vec::new();
    };
    if pose.position().distance(home) > NEAR_M + scene::HOME_SIZE_M {
        return Vec::new();
    }
    let mut out = Vec::new();
    let layout = match base.home_tags {
        scene::HomeTags::Ring => scene::home_tag_layout(),
        scene::HomeTags::CollectionDisk => scene::collection_disk_layout(),
    };
    for t in layout {
        let p = home + t.center.truncate();
        let Some(c) = model.flat_tag(pose, p) else {
            continue;
        };
        if rng.random::<f64>() < model.read_chance(&c, turn_radps) {
            out.push(modelled(
                camera,
                pose.to_local(p),
                scene::HOME_TAG_ID,
                false,
            ));
        }
    }
    out
}
