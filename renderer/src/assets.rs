//! The glTF models in `assets/`, loaded with the `gltf` crate into plain vertex data.

use std::path::{Path, PathBuf};

use crate::error::{RenderError, Result};

/// Environment variable naming the assets folder.
pub const ASSETS_ENV: &str = "SWARMCAM_ASSETS";

/// The models a scene is built from, by file stem.
pub const MODELS: [&str; 6] = ["ground", "wall", "home_plate", "home_tag", "cube", "rover"];

/// One vertex: position, normal, texture coordinate.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, bytemuck::Pod, bytemuck::Zeroable)]
pub struct Vertex {
    /// Model-space position, metres.
    pub position: [f32; 3],
    /// Model-space normal.
    pub normal: [f32; 3],
    /// Texture coordinate.
    pub uv: [f32; 2],
}

/// An RGBA8 sRGB texture.
#[derive(Clone, Debug)]
pub struct TextureData {
    /// Columns.
    pub width: u32,
    /// Rows.
    pub height: u32,
    /// RGBA, row-major.
    pub rgba: Vec<u8>,
    /// Repeat (true) or clamp at the edges.
    pub repeat: bool,
}

/// A glTF metallic-roughness material, as much of it as swarmcam draws.
#[derive(Clone, Debug)]
pub struct MaterialData {
    /// glTF material name; `tag` means "the object's tag image goes here".
    pub name: String,
    /// Linear base colour factor.
    pub base_color: [f32; 4],
    /// Perceptual roughness.
    pub roughness: f32,
    /// Base colour texture, if any.
    pub texture: Option<TextureData>,
}

impl MaterialData {
    /// Whether the object's tag image is drawn with this material.
    pub fn is_tag(&self) -> bool {
        self.name == "tag"
    }
}

/// One drawable piece of a model.
#[derive(Clone, Debug)]
pub struct Primitive {
    /// Vertices.
    pub vertices: Vec<Vertex>,
    /// Triangle list indices.
    pub indices: Vec<u32>,
    /// Material.
    pub material: MaterialData,
}

/// A model: its primitives.
#[derive(Clone, Debug)]
pub struct Model {
    /// File stem.
    pub name: String,
    /// Primitives, in file order.
    pub primitives: Vec<Primitive>,
}

impl Model {
    /// Axis-aligned bounds of every vertex: (min, max).
    pub fn bounds(&self) -> ([f32; 3], [f32; 3]) {
        let mut lo = [f32::INFINITY; 3];
        let mut hi = [f32::NEG_INFINITY; 3];
        for v in self.primitives.iter().flat_map(|p| &p.vertices) {
            for k in 0..3 {
                lo[k] = lo[k].min(v.position[k]);
                hi[k] = hi[k].max(v.position[k]);
            }
        }
        (lo, hi)
    }
}

/// The assets folder: `SWARMCAM_ASSETS`, else `assets/` beside the executable or two levels up
/// from it (a cargo `target/` folder), else the source tree's.
pub fn default_dir() -> PathBuf {
    if let Some(dir) = std::env::var_os(ASSETS_ENV).filter(|s| !s.is_empty()) {
        return PathBuf::from(dir);
    }
    if let Ok(exe) = std::env::current_exe() {
        for up in exe.ancestors().skip(1).take(4) {
            let d = up.join("assets");
            if d.join("cube.gltf").is_file() {
                return d;
            }
        }
    }
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../assets")
}

/// Loads one model, `dir/name.gltf`.
pub fn load_model(dir: &Path, name: &str) -> Result<Model> {
    let path = dir.join(format!("{name}.gltf"));
    if !path.is_file() {
        return Err(RenderError::AssetMissing { path });
    }
    let err = |message: String| RenderError::Asset {
        path: path.clone(),
        message,
    };
    let (doc, buffers, images) = gltf::import(&path).map_err(|e| err(e.to_string()))?;
    let mut primitives = Vec::new();
    for mesh in doc.meshes() {
        for prim in mesh.primitives() {
            if prim.mode() != gltf::mesh::Mode::Triangles {
                return Err(err("only triangle lists are supported".into()));
            }
            let reader = prim.reader(|b| buffers.get(b.index()).map(|d| &d.0[..]));
            let positions: Vec<[f32; 3]> = reader
                .read_positions()
                .ok_or_else(|| err("a primitive has no POSITION".into()))?
                .collect();
            let normals: Vec<[f32; 3]> = reader
                .read_normals()
                .ok_or_else(|| err("a primitive has no NORMAL".into()))?
                .collect();
            let uvs: Vec<[f32; 2]> = match reader.read_tex_coords(0) {
                Some(t) => t.into_f32().collect(),
                None => vec![[0.0, 0.0]; positions.len()],
            };
            if normals.len() != positions.len() || uvs.len() != positions.len() {
                return Err(err("attribute counts differ".into()));
            }
            let indices: Vec<u32> = match reader.read_indices() {
                Some(i) => i.into_u32().collect(),
                None => (0..positions.len() as u32).collect(),
            };
            if indices.iter().any(|&i| i as usize >= positions.len()) {
                return Err(err("an index is out of range".into()));
            }
            let vertices = positions
                .iter()
                .zip(&normals)
                .zip(&uvs)
                .map(|((p, n), t)| Vertex {
                    position: *p,
                    normal: *n,
                    uv: *t,
                })
                .collect();
            let m = prim.material();
            let pbr = m.pbr_metallic_roughness();
            let texture = match pbr.base_color_texture() {
                Some(info) => {
                    let tex = info.texture();
                    let img = images
                        .get(tex.source().index())
                        .ok_or_else(|| err("a texture has no image".into()))?;
                    let rgba = match img.format {
                        gltf::image::Format::R8G8B8A8 => img.pixels.clone(),
                        gltf::image::Format::R8G8B8 => img
                            .pixels
                            .chunks_exact(3)
                            .flat_map(|c| [c[0], c[1], c[2], 255])
                            .collect(),
                        other => {
                            return Err(err(format!(
                                "texture format {other:?} is not supported: use 8-bit RGB(A) PNG"
                            )))
                        }
                    };
                    let repeat = tex.sampler().wrap_s() == gltf::texture::WrappingMode::Repeat;
                    Some(TextureData {
                        width: img.width,
                        height: img.height,
                        rgba,
                        repeat,
                    })
                }
                None => None,
            };
            primitives.push(Primitive {
                vertices,
                indices,
                material: MaterialData {
                    name: m.name().unwrap_or("").to_string(),
                    base_color: pbr.base_color_factor(),
                    roughness: pbr.roughness_factor(),
                    texture,
                },
            });
        }
    }
    if primitives.is_empty() {
        return Err(err("the file has no mesh".into()));
    }
    Ok(Model {
        name: name.to_string(),
        primitives,
    })
}

/// Every model in [`MODELS`], from `dir`.
pub fn load_all(dir: &Path) -> Result<Vec<Model>> {
    MODELS.iter().map(|m| load_model(dir, m)).collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use swarmcam_core::scene::{CUBE_SIZE_M, HOME_SIZE_M, TAG_TOTAL_M};

    #[test]
    fn models_load_and_match_core_dimensions() {
        let models = load_all(&default_dir()).unwrap();
        let get = |n: &str| models.iter().find(|m| m.name == n).unwrap();
        let (lo, hi) = get("cube").bounds();
        let s = CUBE_SIZE_M as f32;
        assert_eq!((lo, hi), ([-s / 2.0, -s / 2.0, 0.0], [s / 2.0, s / 2.0, s]));
        assert!(get("cube").primitives[0].material.is_tag());
        let (lo, hi) = get("home_plate").bounds();
        assert!((hi[0] - lo[0] - HOME_SIZE_M as f32).abs() < 1e-6);
        let (lo, hi) = get("home_tag").bounds();
        assert!((hi[0] - lo[0] - TAG_TOTAL_M as f32).abs() < 1e-6);
        assert!(get("ground").primitives[0].material.texture.is_some());
        // The other rovers: the back wheels' treads 0.1525 m behind the base link, wheels out
        // to 0.17 m a side, the gripper's fingers to 0.224 m ahead, the camera's top 0.21 m
        // up: core's footprint.
        let (lo, hi) = get("rover").bounds();
        let close = |a: f32, b: f64| (a as f64 - b).abs() < 1e-6;
        let [flo, fhi] = swarmcam_core::scene::ROVER_FOOTPRINT_M;
        assert!(
            close(lo[0], flo[0]) && close(hi[0], fhi[0]),
            "{lo:?} {hi:?}"
        );
        assert!(
            close(lo[1], flo[1]) && close(hi[1], fhi[1]),
            "{lo:?} {hi:?}"
        );
        assert!(close(lo[2], 0.0) && close(hi[2], 0.21), "{lo:?} {hi:?}");
        assert_eq!(get("rover").primitives.len(), 5);
    }

    #[test]
    fn a_missing_asset_is_named() {
        let e = load_model(Path::new("/nonexistent"), "cube").unwrap_err();
        assert!(e.to_string().contains("/nonexistent/cube.gltf"), "{e}");
    }
}
