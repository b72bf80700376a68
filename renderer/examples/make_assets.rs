//! Writes the glTF models and textures in `assets/`. The renderer loads those files with the
//! `gltf` crate; this program is how they were made, and running it again rewrites them
//! byte for byte:
//!
//! ```sh
//! cargo run -p swarmcam-renderer --example make_assets -- assets
//! ```
//!
//! Each model is a `.gltf` (JSON) beside its `.bin` buffer: POSITION, NORMAL and TEXCOORD_0 as
//! f32, u16 indices. A material named `tag` tells the renderer to draw the object's tag there.

use std::path::{Path, PathBuf};

use glam::{Vec2, Vec3};
use serde_json::json;
use swarmcam_core::scene::{
    face_axes, value_noise, CUBE_FACES, CUBE_SIZE_M, HOME_SIZE_M, ROVER_BODY_M, ROVER_CAMERA_AT_M,
    ROVER_GRIPPER_REACH_M, ROVER_WHEEL_AT_M, ROVER_WHEEL_M, TAG_TOTAL_M,
};

/// Ground tile repeats every metre (its texture is 256 px: 4 mm a texel).
const GROUND_TILE_M: f32 = 1.0;
/// The ground plane's half side.
const GROUND_HALF_M: f32 = 100.0;

#[derive(Default)]
struct Mesh {
    positions: Vec<Vec3>,
    normals: Vec<Vec3>,
    uvs: Vec<Vec2>,
    indices: Vec<u16>,
}

impl Mesh {
    /// A quad from its centre, the directions of its texture's u (columns) and v (rows), half
    /// extents along them, and the uv rectangle (u0, v0) .. (u1, v1).
    fn quad(&mut self, centre: Vec3, u_dir: Vec3, v_dir: Vec3, half: Vec2, uv0: Vec2, uv1: Vec2) {
        let n = v_dir.cross(u_dir).normalize(); // u x v points into the page: flip
        let base = self.positions.len() as u16;
        for (su, sv) in [(-1.0, -1.0), (1.0, -1.0), (1.0, 1.0), (-1.0, 1.0)] {
            self.positions
                .push(centre + u_dir * (su * half.x) + v_dir * (sv * half.y));
            self.normals.push(n);
            self.uvs.push(Vec2::new(
                if su < 0.0 { uv0.x } else { uv1.x },
                if sv < 0.0 { uv0.y } else { uv1.y },
            ));
        }
        // Counter-clockwise seen from the normal's side.
        self.indices
            .extend_from_slice(&[base, base + 2, base + 1, base, base + 3, base + 2]);
    }
}

impl Mesh {
    /// An axis-aligned box from its two corners, each face outward.
    fn cuboid(&mut self, lo: Vec3, hi: Vec3) {
        let (c, h) = ((lo + hi) / 2.0, (hi - lo) / 2.0);
        for (n, u) in [
            (Vec3::X, Vec3::Y),
            (-Vec3::X, -Vec3::Y),
            (Vec3::Y, -Vec3::X),
            (-Vec3::Y, Vec3::X),
            (Vec3::Z, Vec3::X),
            (-Vec3::Z, -Vec3::X),
        ] {
            let v = n.cross(u);
            let half = Vec2::new((u * h).length(), (v * h).length());
            self.quad(c + n * (n * h).length(), u, -v, half, Vec2::ZERO, Vec2::ONE);
        }
    }

    /// A cylinder with its axis along y (a wheel): `segments` flat sides and two caps.
    fn wheel(&mut self, centre: Vec3, radius: f32, half_width: f32, segments: u16) {
        let at = |k: u16| {
            let a = std::f32::consts::TAU * k as f32 / segments as f32;
            (a.cos(), a.sin())
        };
        for k in 0..segments {
            let ((c0, s0), (c1, s1)) = (at(k), at(k + 1));
            let mid = std::f32::consts::TAU * (k as f32 + 0.5) / segments as f32;
            let n = Vec3::new(mid.cos(), 0.0, mid.sin());
            let base = self.positions.len() as u16;
            for (c, s, y) in [
                (c0, s0, -half_width),
                (c1, s1, -half_width),
                (c1, s1, half_width),
                (c0, s0, half_width),
            ] {
                self.positions
                    .push(centre + Vec3::new(c * radius, y, s * radius));
                self.normals.push(n);
                self.uvs.push(Vec2::ZERO);
            }
            // Outward, counter-clockwise seen from outside.
            self.indices
                .extend_from_slice(&[base, base + 2, base + 1, base, base + 3, base + 2]);
        }
        for side in [-1.0f32, 1.0] {
            let base = self.positions.len() as u16;
            let n = Vec3::new(0.0, side, 0.0);
            self.positions.push(centre + n * half_width);
            self.normals.push(n);
            self.uvs.push(Vec2::ZERO);
            for k in 0..segments {
                let (c, s) = at(k);
                self.positions
                    .push(centre + Vec3::new(c * radius, side * half_width, s * radius));
                self.normals.push(n);
                self.uvs.push(Vec2::ZERO);
            }
            for k in 0..segments {
                let (a, b) = (base + 1 + k, base + 1 + (k + 1) % segments);
                // The angle runs from x towards z, clockwise seen from +y: so the +y cap
                // takes its rim backwards, to face out.
                if side > 0.0 {
                    self.indices.extend_from_slice(&[base, b, a]);
                } else {
                    self.indices.extend_from_slice(&[base, a, b]);
                }
            }
        }
    }
}

/// A glTF dielectric material of a grey base colour (linear) and roughness.
fn plain(name: &str, grey: f32, roughness: f32) -> serde_json::Value {
    json!({"name": name,
        "pbrMetallicRoughness": {"baseColorFactor": [grey, grey, grey, 1.0], "metallicFactor": 0.0,
        "roughnessFactor": roughness}})
}

/// Another Swarmie (`[[rover]]`), base link at the origin on the ground, x forward, y left:
/// the chassis, its electronics deck and the three ultrasound sensors, four wheels, the camera
/// on its mast, and the gripper, at `shared/REFERENCE.md`'s dimensions.
fn rover(dir: &Path) {
    let v = |a: [f64; 3]| Vec3::new(a[0] as f32, a[1] as f32, a[2] as f32);
    let [length, width, height] = ROVER_BODY_M.map(|x| x as f32);
    let [wheel_r, wheel_w] = ROVER_WHEEL_M.map(|x| x as f32);
    let [wheel_x, wheel_y] = ROVER_WHEEL_AT_M.map(|x| x as f32);
    let reach = ROVER_GRIPPER_REACH_M as f32;
    let cam = v(ROVER_CAMERA_AT_M);
    let deck = 0.125;
    let mut chassis = Mesh::default();
    chassis.cuboid(
        Vec3::new(-length / 2.0, -width / 2.0, 0.035),
        Vec3::new(length / 2.0, width / 2.0, deck),
    );
    let mut electronics = Mesh::default();
    electronics.cuboid(
        Vec3::new(-0.1, -0.08, deck),
        Vec3::new(0.06, 0.08, height - 0.005),
    );
    for y in [-0.065f32, 0.0, 0.065] {
        electronics.cuboid(
            Vec3::new(length / 2.0 - 0.02, y - 0.022, deck),
            Vec3::new(length / 2.0, y + 0.022, deck + 0.022),
        );
    }
    let mut wheels = Mesh::default();
    for (sx, sy) in [(1.0f32, 1.0f32), (1.0, -1.0), (-1.0, 1.0), (-1.0, -1.0)] {
        wheels.wheel(
            Vec3::new(sx * wheel_x, sy * wheel_y, wheel_r),
            wheel_r,
            wheel_w / 2.0,
            16,
        );
    }
    let mut camera = Mesh::default();
    camera.cuboid(
        Vec3::new(cam.x - 0.01, cam.y - 0.01, deck),
        Vec3::new(cam.x + 0.01, cam.y + 0.01, cam.z - 0.015),
    );
    camera.cuboid(
        Vec3::new(cam.x - 0.015, cam.y - 0.035, cam.z - 0.015),
        Vec3::new(cam.x + 0.012, cam.y + 0.035, cam.z + 0.015),
    );
    let mut gripper = Mesh::default();
    gripper.cuboid(
        Vec3::new(length / 2.0, -0.045, 0.02),
        Vec3::new(length / 2.0 + 0.03, 0.045, 0.08),
    );
    for y in [-0.03f32, 0.03] {
        gripper.cuboid(
            Vec3::new(length / 2.0 + 0.03, y - 0.005, 0.005),
            Vec3::new(reach + 0.01, y + 0.005, 0.06),
        );
    }
    write_gltf_parts(
        dir,
        "rover",
        &[
            (&chassis, plain("rover_chassis", 0.05, 0.5)),
            (&electronics, plain("rover_electronics", 0.12, 0.6)),
            (&wheels, plain("rover_wheel", 0.03, 0.9)),
            (&camera, plain("rover_camera", 0.02, 0.4)),
            (&gripper, plain("rover_gripper", 0.08, 0.6)),
        ],
        None,
    );
}

fn write_gltf(
    dir: &Path,
    name: &str,
    mesh: &Mesh,
    material: serde_json::Value,
    texture: Option<&str>,
) {
    write_gltf_parts(dir, name, &[(mesh, material)], texture);
}

/// A model of several primitives, each a mesh with its own material, in one buffer.
fn write_gltf_parts(
    dir: &Path,
    name: &str,
    parts: &[(&Mesh, serde_json::Value)],
    texture: Option<&str>,
) {
    let mut bin: Vec<u8> = Vec::new();
    let mut push = |bytes: &[u8]| {
        let offset = bin.len();
        bin.extend_from_slice(bytes);
        while bin.len() % 4 != 0 {
            bin.push(0);
        }
        (offset, bytes.len())
    };
    let f32s = |v: &[f32]| v.iter().flat_map(|x| x.to_le_bytes()).collect::<Vec<u8>>();
    let mut views = Vec::new();
    let mut accessors = Vec::new();
    let mut primitives = Vec::new();
    for (k, (mesh, _)) in parts.iter().enumerate() {
        let pos: Vec<f32> = mesh.positions.iter().flat_map(|p| p.to_array()).collect();
        let nrm: Vec<f32> = mesh.normals.iter().flat_map(|p| p.to_array()).collect();
        let uv: Vec<f32> = mesh.uvs.iter().flat_map(|p| p.to_array()).collect();
        let idx: Vec<u8> = mesh.indices.iter().flat_map(|i| i.to_le_bytes()).collect();
        views.extend([
            push(&f32s(&pos)),
            push(&f32s(&nrm)),
            push(&f32s(&uv)),
            push(&idx),
        ]);
        let min = mesh.positions.iter().fold(Vec3::INFINITY, |a, p| a.min(*p));
        let max = mesh
            .positions
            .iter()
            .fold(Vec3::NEG_INFINITY, |a, p| a.max(*p));
        let n = mesh.positions.len();
        let v = 4 * k;
        accessors.extend([
            json!({"bufferView": v, "componentType": 5126, "count": n, "type": "VEC3",
             "min": min.to_array(), "max": max.to_array()}),
            json!({"bufferView": v + 1, "componentType": 5126, "count": n, "type": "VEC3"}),
            json!({"bufferView": v + 2, "componentType": 5126, "count": n, "type": "VEC2"}),
            json!({"bufferView": v + 3, "componentType": 5123, "count": mesh.indices.len(), "type": "SCALAR"}),
        ]);
        primitives.push(json!({
            "attributes": {"POSITION": v, "NORMAL": v + 1, "TEXCOORD_0": v + 2},
            "indices": v + 3, "material": k}));
    }
    let mut doc = json!({
        "asset": {"version": "2.0", "generator": "swarmcam make_assets"},
        "scene": 0,
        "scenes": [{"nodes": [0]}],
        "nodes": [{"mesh": 0, "name": name}],
        "meshes": [{"name": name, "primitives": primitives}],
        "materials": parts.iter().map(|(_, m)| m.clone()).collect::<Vec<_>>(),
        "buffers": [{"uri": format!("{name}.bin"), "byteLength": bin.len()}],
        "bufferViews": views.iter().enumerate().map(|(i, (o, l))| {
            let mut v = json!({"buffer": 0, "byteOffset": o, "byteLength": l});
            v["target"] = json!(if i % 4 == 3 { 34963 } else { 34962 });
            v
        }).collect::<Vec<_>>(),
        "accessors": accessors,
    });
    if let Some(tex) = texture {
        doc["images"] = json!([{"uri": tex}]);
        // Repeat, linear, trilinear.
        doc["samplers"] =
            json!([{"magFilter": 9729, "minFilter": 9987, "wrapS": 10497, "wrapT": 10497}]);
        doc["textures"] = json!([{"source": 0, "sampler": 0}]);
    }
    std::fs::write(dir.join(format!("{name}.bin")), &bin).expect("write .bin");
    let text = serde_json::to_string_pretty(&doc).expect("json") + "\n";
    std::fs::write(dir.join(format!("{name}.gltf")), text).expect("write .gltf");
}

/// A tiling grey texture: octaves of value noise around `mean` (sRGB-encoded) with `spread`.
fn noise_texture(path: &Path, size: u32, mean: f32, spread: f32, seed: u32) {
    let mut img = image::RgbaImage::new(size, size);
    for (x, y, p) in img.enumerate_pixels_mut() {
        let mut v = 0.0;
        let mut amp = 0.5;
        let mut period = 8;
        for o in 0..5 {
            let k = period as f32 / size as f32;
            v += amp * (value_noise(x as f32 * k, y as f32 * k, period, seed + o) - 0.5);
            amp *= 0.5;
            period *= 2;
        }
        let linear = (mean * (1.0 + spread * 2.0 * v)).clamp(0.0, 1.0);
        let s = if linear <= 0.0031308 {
            12.92 * linear
        } else {
            1.055 * linear.powf(1.0 / 2.4) - 0.055
        };
        let c = (s * 255.0).round() as u8;
        *p = image::Rgba([c, c, c, 255]);
    }
    img.save(path).expect("write png");
}

fn main() {
    let dir = PathBuf::from(std::env::args().nth(1).unwrap_or_else(|| "assets".into()));
    std::fs::create_dir_all(&dir).expect("create assets dir");
    let half = CUBE_SIZE_M as f32 / 2.0;
    let tag = TAG_TOTAL_M as f32;

    // Cube: centred on its footprint, bottom at z = 0; each face's texture is its tag image,
    // columns along the face's `right` and rows along its `down` (swarmcam-core's CUBE_FACES),
    // the 0.0475 m tag image centred on the 0.05 m face (uv outside 0..1 clamps to white).
    let mut cube = Mesh::default();
    let span = half / tag; // uv half-span of a face
    for (_, n, d) in CUBE_FACES {
        let (right, down) = face_axes(glam::DVec3::from_array(n), glam::DVec3::from_array(d));
        let n = Vec3::from_array(n.map(|v| v as f32));
        cube.quad(
            Vec3::new(0.0, 0.0, half) + n * half,
            right.as_vec3(),
            down.as_vec3(),
            Vec2::splat(half),
            Vec2::splat(0.5 - span),
            Vec2::splat(0.5 + span),
        );
    }
    write_gltf(
        &dir,
        "cube",
        &cube,
        json!({"name": "tag",
        "pbrMetallicRoughness": {"baseColorFactor": [1.0, 1.0, 1.0, 1.0], "metallicFactor": 0.0, "roughnessFactor": 0.35}}),
        None,
    );

    // Home tag: one flat tag image with its white ring, facing up, rows along +x (down = +x).
    let mut home_tag = Mesh::default();
    home_tag.quad(
        Vec3::ZERO,
        Vec3::Y,
        Vec3::X,
        Vec2::splat(tag / 2.0),
        Vec2::ZERO,
        Vec2::ONE,
    );
    write_gltf(
        &dir,
        "home_tag",
        &home_tag,
        json!({"name": "tag",
        "pbrMetallicRoughness": {"baseColorFactor": [1.0, 1.0, 1.0, 1.0], "metallicFactor": 0.0, "roughnessFactor": 0.35}}),
        None,
    );

    // Home plate: the 1.016 m printed mat, its texture once across it.
    let mut plate = Mesh::default();
    let h = HOME_SIZE_M as f32 / 2.0;
    plate.quad(
        Vec3::ZERO,
        Vec3::X,
        -Vec3::Y,
        Vec2::splat(h),
        Vec2::ZERO,
        Vec2::ONE,
    );
    noise_texture(&dir.join("home_plate.png"), 256, 0.12, 0.5, 7);
    write_gltf(
        &dir,
        "home_plate",
        &plate,
        json!({"name": "home_plate",
        "pbrMetallicRoughness": {"baseColorFactor": [1.0, 1.0, 1.0, 1.0], "baseColorTexture": {"index": 0},
        "metallicFactor": 0.0, "roughnessFactor": 0.8}}),
        Some("home_plate.png"),
    );

    // Wall: a unit box, footprint centred, bottom at z = 0; instances scale it.
    let mut wall = Mesh::default();
    wall.cuboid(Vec3::new(-0.5, -0.5, 0.0), Vec3::new(0.5, 0.5, 1.0));
    write_gltf(
        &dir,
        "wall",
        &wall,
        json!({"name": "wall",
        "pbrMetallicRoughness": {"baseColorFactor": [0.75, 0.75, 0.72, 1.0], "metallicFactor": 0.0, "roughnessFactor": 0.7}}),
        None,
    );

    // Ground: a 200 m square, its concrete texture repeating every metre.
    let mut ground = Mesh::default();
    let g = GROUND_HALF_M / GROUND_TILE_M;
    ground.quad(
        Vec3::ZERO,
        Vec3::X,
        -Vec3::Y,
        Vec2::splat(GROUND_HALF_M),
        Vec2::splat(-g),
        Vec2::splat(g),
    );
    noise_texture(&dir.join("ground.png"), 256, 0.30, 0.35, 3);
    write_gltf(
        &dir,
        "ground",
        &ground,
        json!({"name": "ground",
        "pbrMetallicRoughness": {"baseColorFactor": [1.0, 1.0, 1.0, 1.0], "baseColorTexture": {"index": 0},
        "metallicFactor": 0.0, "roughnessFactor": 0.9}}),
        Some("ground.png"),
    );

    rover(&dir);
}
