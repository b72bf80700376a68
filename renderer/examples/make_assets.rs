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
use swarmcam_core::scene::{face_axes, CUBE_FACES, CUBE_SIZE_M, HOME_SIZE_M, TAG_TOTAL_M};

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

fn write_gltf(
    dir: &Path,
    name: &str,
    mesh: &Mesh,
    material: serde_json::Value,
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
    let pos: Vec<f32> = mesh.positions.iter().flat_map(|p| p.to_array()).collect();
    let nrm: Vec<f32> = mesh.normals.iter().flat_map(|p| p.to_array()).collect();
    let uv: Vec<f32> = mesh.uvs.iter().flat_map(|p| p.to_array()).collect();
    let idx: Vec<u8> = mesh.indices.iter().flat_map(|i| i.to_le_bytes()).collect();
    let views = [
        push(&f32s(&pos)),
        push(&f32s(&nrm)),
        push(&f32s(&uv)),
        push(&idx),
    ];
    let min = mesh.positions.iter().fold(Vec3::INFINITY, |a, p| a.min(*p));
    let max = mesh
        .positions
        .iter()
        .fold(Vec3::NEG_INFINITY, |a, p| a.max(*p));
    let n = mesh.positions.len();
    let mut doc = json!({
        "asset": {"version": "2.0", "generator": "swarmcam make_assets"},
        "scene": 0,
        "scenes": [{"nodes": [0]}],
        "nodes": [{"mesh": 0, "name": name}],
        "meshes": [{"name": name, "primitives": [{
            "attributes": {"POSITION": 0, "NORMAL": 1, "TEXCOORD_0": 2},
            "indices": 3, "material": 0}]}],
        "materials": [material],
        "buffers": [{"uri": format!("{name}.bin"), "byteLength": bin.len()}],
        "bufferViews": views.iter().enumerate().map(|(i, (o, l))| {
            let mut v = json!({"buffer": 0, "byteOffset": o, "byteLength": l});
            v["target"] = json!(if i == 3 { 34963 } else { 34962 });
            v
        }).collect::<Vec<_>>(),
        "accessors": [
            {"bufferView": 0, "componentType": 5126, "count": n, "type": "VEC3",
             "min": min.to_array(), "max": max.to_array()},
            {"bufferView": 1, "componentType": 5126, "count": n, "type": "VEC3"},
            {"bufferView": 2, "componentType": 5126, "count": n, "type": "VEC2"},
            {"bufferView": 3, "componentType": 5123, "count": mesh.indices.len(), "type": "SCALAR"},
        ],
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

/// Deterministic value noise in 0..1, tiling with period `period` cells.
fn value_noise(x: f32, y: f32, period: u32, seed: u32) -> f32 {
    let hash = |i: i32, j: i32| {
        let (i, j) = (
            i.rem_euclid(period as i32) as u32,
            j.rem_euclid(period as i32) as u32,
        );
        let mut h =
            i.wrapping_mul(374761393) ^ j.wrapping_mul(668265263) ^ seed.wrapping_mul(2246822519);
        h = (h ^ (h >> 13)).wrapping_mul(1274126177);
        ((h ^ (h >> 16)) & 0xffff) as f32 / 65535.0
    };
    let (i, j) = (x.floor() as i32, y.floor() as i32);
    let (fx, fy) = (x - x.floor(), y - y.floor());
    let s = |t: f32| t * t * (3.0 - 2.0 * t);
    let (sx, sy) = (s(fx), s(fy));
    let a = hash(i, j) + (hash(i + 1, j) - hash(i, j)) * sx;
    let b = hash(i, j + 1) + (hash(i + 1, j + 1) - hash(i, j + 1)) * sx;
    a + (b - a) * sy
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
    for (n, u) in [
        (Vec3::X, Vec3::Y),
        (-Vec3::X, -Vec3::Y),
        (Vec3::Y, -Vec3::X),
        (-Vec3::Y, Vec3::X),
        (Vec3::Z, Vec3::X),
        (-Vec3::Z, -Vec3::X),
    ] {
        let v = n.cross(u); // u x v = n... choose v so that the quad faces out
        wall.quad(
            Vec3::new(0.0, 0.0, 0.5) + n * 0.5,
            u,
            -v,
            Vec2::splat(0.5),
            Vec2::ZERO,
            Vec2::ONE,
        );
    }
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
}
