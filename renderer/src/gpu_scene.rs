//! A scene on the GPU: per-model instance buffers and the array of tag images it uses.

use std::collections::BTreeMap;

use glam::{DAffine3, DMat3, DQuat, DVec3};
use wgpu::util::DeviceExt;

use swarmcam_core::scene::{Scene, TagObject, HOME_THICKNESS_M, WALL_THICKNESS_M};
use swarmcam_core::tag36h11;

use crate::assets::{TextureData, MODELS};
use crate::error::Result;
use crate::shaders;

/// Texels per tag cell in the tag texture (a 10-cell tag is 160 texels across).
pub const TAG_CELL_TEXELS: usize = 16;

/// One instance: model matrix, normal matrix, and (tag layer, object id).
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, bytemuck::Pod, bytemuck::Zeroable)]
pub struct Instance {
    /// World from model, column-major.
    pub model: [[f32; 4]; 4],
    /// Normal matrix (inverse transpose of the model's 3x3), columns padded to vec4; the
    /// padding (w) carries a tag's toner and paper albedo and laminate roughness (0 for others).
    pub normal: [[f32; 4]; 3],
    /// x: tag texture layer or -1; y: object index; z: model (index into [`MODELS`]); w: the
    /// instance's index in the scene's instance table (every model's, in [`MODELS`] order).
    pub params: [f32; 4],
}

impl Instance {
    /// The instance with a tag's print: toner and paper albedo, laminate roughness.
    fn printed(mut self, print: [f32; 3]) -> Self {
        for (column, v) in self.normal.iter_mut().zip(print) {
            column[3] = v;
        }
        self
    }

    fn new(world_from_model: DAffine3, tag_layer: f32, model: usize, object_id: u32) -> Self {
        let m = glam::Mat4::from(world_from_model.as_affine3a());
        let n = world_from_model.matrix3.inverse().transpose();
        let col = |c: DVec3| [c.x as f32, c.y as f32, c.z as f32, 0.0];
        Instance {
            model: m.to_cols_array_2d(),
            normal: [col(n.x_axis), col(n.y_axis), col(n.z_axis)],
            params: [tag_layer, object_id as f32, model as f32, 0.0],
        }
    }
}

/// The instance id the renderer writes for an object: (model index + 1) << 24 | object index;
/// 0 where nothing was hit.
pub fn instance_id(model: usize, object: u32) -> u32 {
    ((model as u32 + 1) << 24) | object
}

/// The instance id of the scene's rover `index` (`[[rover]]` entry).
pub fn rover_instance_id(index: usize) -> u32 {
    let model = MODELS
        .iter()
        .position(|m| *m == "rover")
        .unwrap_or(MODELS.len() - 1);
    instance_id(model, index as u32)
}

/// The model name and object index of an instance id, `None` for 0 (nothing hit).
pub fn decode_instance_id(id: u32) -> Option<(&'static str, u32)> {
    let model = (id >> 24) as usize;
    (model >= 1 && model <= MODELS.len()).then(|| (MODELS[model - 1], id & 0xff_ffff))
}

/// Instances for every model in [`MODELS`] order, and the tag ids by texture layer.
pub fn build_instances(scene: &Scene) -> (Vec<Vec<Instance>>, Vec<u32>) {
    let mut ids: Vec<u32> = scene.cubes.iter().map(|c| c.tag_id).collect();
    if scene.home_m.is_some() {
        ids.push(swarmcam_core::scene::HOME_TAG_ID);
    }
    ids.sort_unstable();
    ids.dedup();
    let layer: BTreeMap<u32, f32> = ids
        .iter()
        .enumerate()
        .map(|(i, &id)| (id, i as f32))
        .collect();
    let mut out: Vec<Vec<Instance>> = vec![Vec::new(); MODELS.len()];
    let slot = |name: &str| MODELS.iter().position(|m| *m == name).unwrap_or(0);

    out[slot("ground")].push(Instance::new(DAffine3::IDENTITY, -1.0, slot("ground"), 0));
    if let Some(a) = scene.arena {
        let (s, t, h) = (a.size_m, WALL_THICKNESS_M, a.wall_height_m);
        let off = s / 2.0 + t / 2.0;
        for (i, (scale, centre)) in [
            (DVec3::new(s + 2.0 * t, t, h), DVec3::new(0.0, off, 0.0)),
            (DVec3::new(s + 2.0 * t, t, h), DVec3::new(0.0, -off, 0.0)),
            (DVec3::new(t, s, h), DVec3::new(off, 0.0, 0.0)),
            (DVec3::new(t, s, h), DVec3::new(-off, 0.0, 0.0)),
        ]
        .into_iter()
        .enumerate()
        {
            let m = DAffine3::from_scale_rotation_translation(scale, DQuat::IDENTITY, centre);
            out[slot("wall")].push(Instance::new(m, -1.0, slot("wall"), i as u32));
        }
    }
    if let Some(c) = scene.home_m {
        let m = DAffine3::from_translation(DVec3::new(c.x, c.y, HOME_THICKNESS_M));
        out[slot("home_plate")].push(Instance::new(m, -1.0, slot("home_plate"), 0));
    }
    for face in scene.tag_faces() {
        match face.object {
            TagObject::Home { index } => {
                // The home tag model has its rows along +x and columns along +y.
                let m = DAffine3 {
                    matrix3: DMat3::from_cols(face.down, face.right, face.normal()),
                    translation: face.center,
                };
                let object = index as u32;
                let print = scene.tags.of(instance_id(slot("home_tag"), object));
                out[slot("home_tag")].push(
                    Instance::new(m, layer[&face.id], slot("home_tag"), object).printed(print),
                );
            }
            TagObject::Cube { .. } => {}
        }
    }
    for (i, c) in scene.cubes.iter().enumerate() {
        let m = DAffine3::from_rotation_translation(
            DQuat::from_rotation_z(c.yaw_rad),
            DVec3::new(c.position_m.x, c.position_m.y, 0.0),
        );
        let print = scene.tags.of(instance_id(slot("cube"), i as u32));
        out[slot("cube")]
            .push(Instance::new(m, layer[&c.tag_id], slot("cube"), i as u32).printed(print));
    }
    for (i, r) in scene.rovers.iter().enumerate() {
        let m = DAffine3::from_rotation_translation(
            DQuat::from_rotation_z(r.heading_rad),
            DVec3::new(r.position_m.x, r.position_m.y, 0.0),
        );
        out[slot("rover")].push(Instance::new(m, -1.0, slot("rover"), i as u32));
    }
    let mut index = 0.0;
    for inst in out.iter_mut().flatten() {
        inst.params[3] = index;
        index += 1.0;
    }
    (out, ids)
}

fn srgb_to_linear(c: u8) -> f32 {
    let c = c as f32 / 255.0;
    if c <= 0.04045 {
        c / 12.92
    } else {
        ((c + 0.055) / 1.055).powf(2.4)
    }
}

fn linear_to_srgb(l: f32) -> u8 {
    let s = if l <= 0.0031308 {
        12.92 * l
    } else {
        1.055 * l.powf(1.0 / 2.4) - 0.055
    };
    (s.clamp(0.0, 1.0) * 255.0).round() as u8
}

/// Mip chain of an sRGB RGBA texture, box-filtered in linear light.
pub fn mip_chain_srgb(t: &TextureData) -> Vec<(u32, u32, Vec<u8>)> {
    let mut levels = vec![(t.width, t.height, t.rgba.clone())];
    loop {
        let (w, h, src) = levels.last().cloned().unwrap_or_default();
        if w <= 1 && h <= 1 {
            break;
        }
        let (nw, nh) = ((w / 2).max(1), (h / 2).max(1));
        let mut dst = vec![0u8; (nw * nh * 4) as usize];
        for y in 0..nh {
            for x in 0..nw {
                for c in 0..4 {
                    let mut sum = 0.0;
                    for (dx, dy) in [(0, 0), (1, 0), (0, 1), (1, 1)] {
                        let sx = (2 * x + dx).min(w - 1);
                        let sy = (2 * y + dy).min(h - 1);
                        let v = src[((sy * w + sx) * 4 + c) as usize];
                        sum += if c == 3 {
                            v as f32 / 255.0
                        } else {
                            srgb_to_linear(v)
                        };
                    }
                    let avg = sum / 4.0;
                    dst[((y * nw + x) * 4 + c) as usize] = if c == 3 {
                        (avg * 255.0).round() as u8
                    } else {
                        linear_to_srgb(avg)
                    };
                }
            }
        }
        levels.push((nw, nh, dst));
    }
    levels
}

/// Mip chain of a single-channel image by 2x2 box filtering, largest first.
pub fn mip_chain_r8(base: Vec<u8>, side: usize) -> Vec<(usize, Vec<u8>)> {
    let mut levels = vec![(side, base)];
    while levels.last().map(|l| l.0).unwrap_or(1) > 1 {
        let (s, src) = levels
            .last()
            .map(|(s, d)| (*s, d.clone()))
            .unwrap_or_default();
        let n = (s / 2).max(1);
        let mut dst = vec![0u8; n * n];
        for y in 0..n {
            for x in 0..n {
                let mut sum = 0u32;
                for (dx, dy) in [(0, 0), (1, 0), (0, 1), (1, 1)] {
                    let sx = (2 * x + dx).min(s - 1);
                    let sy = (2 * y + dy).min(s - 1);
                    sum += src[sy * s + sx] as u32;
                }
                dst[y * n + x] = ((sum + 2) / 4) as u8;
            }
        }
        levels.push((n, dst));
    }
    levels
}

/// A tag's black cells counted from its top-left corner, four corners a cell: the entry of the
/// cell in column `i` and row `j` holds the number of black cells above and left of its corners
/// (i, j), (i + 1, j), (i, j + 1) and (i + 1, j + 1), in that order (`cells`: 0 black, 255 white,
/// rows of [`tag36h11::TOTAL_WIDTH`]; at most 100 cells, so a count is a byte). Within a cell the
/// black area above and left of a point is bilinear between its corners' counts, so one entry
/// gives it exactly anywhere in the cell, and four give a box's black area exactly, whatever
/// its size (the shading passes' tag filter, `tag_albedo` in shade.wgsl).
pub fn black_sums(cells: &[u8]) -> Vec<[u8; 4]> {
    let n = tag36h11::TOTAL_WIDTH;
    // sums[j][i]: black cells in rows < j and columns < i.
    let mut sums = vec![vec![0u8; n + 1]; n + 1];
    for j in 0..n {
        for i in 0..n {
            let black = u8::from(cells[j * n + i] < 128);
            sums[j + 1][i + 1] = sums[j][i + 1] + sums[j + 1][i] - sums[j][i] + black;
        }
    }
    let mut out = Vec::with_capacity(n * n);
    for j in 0..n {
        for i in 0..n {
            out.push([
                sums[j][i],
                sums[j][i + 1],
                sums[j + 1][i],
                sums[j + 1][i + 1],
            ]);
        }
    }
    out
}

/// The tags' [`black_sums`], a layer a tag (in `tag_ids`' order), as a texture array of
/// `R32Uint`, the four counts of a cell its bytes, first lowest (llvmpipe loads it faster than
/// four floats).
fn upload_black_sums(
    device: &wgpu::Device,
    queue: &wgpu::Queue,
    tag_ids: &[u32],
) -> Result<wgpu::TextureView> {
    let n = tag36h11::TOTAL_WIDTH as u32;
    let mut texels = Vec::with_capacity(tag_ids.len() * (n * n) as usize);
    for &id in tag_ids {
        texels.extend(
            black_sums(&tag36h11::cells(id)?)
                .into_iter()
                .map(u32::from_le_bytes),
        );
    }
    let mut desc = crate::passes::texture_2d(
        "tag black sums",
        (n, n),
        wgpu::TextureFormat::R32Uint,
        wgpu::TextureUsages::TEXTURE_BINDING,
    );
    desc.size.depth_or_array_layers = tag_ids.len() as u32;
    let texture = device.create_texture_with_data(
        queue,
        &desc,
        wgpu::util::TextureDataOrder::LayerMajor,
        bytemuck::cast_slice(&texels),
    );
    Ok(texture.create_view(&wgpu::TextureViewDescriptor {
        label: Some("tag black sums view"),
        dimension: Some(wgpu::TextureViewDimension::D2Array),
        ..Default::default()
    }))
}

/// A scene uploaded for drawing.
pub struct GpuScene {
    /// Unique in this process: what cached per-scene GPU state (shadow maps) is keyed by.
    pub id: u64,
    /// The scene it was built from.
    pub scene: Scene,
    /// Per model (in [`MODELS`] order): instance buffer and count.
    pub instances: Vec<(Option<wgpu::Buffer>, u32)>,
    /// Tag ids by texture layer.
    pub tag_ids: Vec<u32>,
    /// Tag texture array and sampler (group 1 of the scene pass).
    pub tag_bind_group: wgpu::BindGroup,
    /// The shading passes' scene group: the instance table and the tags' [`black_sums`].
    pub(crate) shade_bind_group: wgpu::BindGroup,
    /// Materials of this scene's own in place of a model's (model, primitive): its floor's
    /// and walls'.
    pub(crate) materials: Vec<((usize, usize), wgpu::BindGroup)>,
    /// The world bounds of what can hide another surface: where a re-projected sub-frame is
    /// drawn directly.
    pub(crate) occluders: Vec<(DVec3, DVec3)>,
}

impl GpuScene {
    /// The material bind group to draw primitive `prim` of model `model` with: this scene's
    /// own, if it has one.
    pub(crate) fn material_of(&self, model: usize, prim: usize) -> Option<&wgpu::BindGroup> {
        self.materials
            .iter()
            .find(|(at, _)| *at == (model, prim))
            .map(|(_, b)| b)
    }
}

impl GpuScene {
    /// Uploads `scene`, its occluders bounded by each model's bounds `model_bounds` (in
    /// [`MODELS`] order).
    pub fn new(
        device: &wgpu::Device,
        (queue, tag_layout, shade_layout): (
            &wgpu::Queue,
            &wgpu::BindGroupLayout,
            &wgpu::BindGroupLayout,
        ),
        scene: &Scene,
        materials: Vec<((usize, usize), wgpu::BindGroup)>,
        model_bounds: &[([f32; 3], [f32; 3])],
    ) -> Result<Self> {
        let (per_model, mut tag_ids) = build_instances(scene);
        let occluders = crate::renderer::occluders(&per_model, model_bounds);
        let instances = per_model
            .iter()
            .zip(MODELS)
            .map(|(inst, name)| {
                let buf = (!inst.is_empty()).then(|| {
                    device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
                        label: Some(&format!("{name} instances")),
                        contents: bytemuck::cast_slice(inst),
                        usage: wgpu::BufferUsages::VERTEX,
                    })
                });
                (buf, inst.len() as u32)
            })
            .collect();
        if tag_ids.is_empty() {
            // A texture array needs a layer; nothing samples it.
            tag_ids.push(0);
        }
        let side = tag36h11::TOTAL_WIDTH * TAG_CELL_TEXELS;
        let levels = mip_chain_r8(vec![0; side * side], side).len() as u32;
        let texture = device.create_texture(&wgpu::TextureDescriptor {
            label: Some("tag images"),
            size: wgpu::Extent3d {
                width: side as u32,
                height: side as u32,
                depth_or_array_layers: tag_ids.len() as u32,
            },
            mip_level_count: levels,
            sample_count: 1,
            dimension: wgpu::TextureDimension::D2,
            format: wgpu::TextureFormat::R8Unorm,
            usage: wgpu::TextureUsages::TEXTURE_BINDING | wgpu::TextureUsages::COPY_DST,
            view_formats: &[],
        });
        for (layer, &id) in tag_ids.iter().enumerate() {
            let img = tag36h11::image(id, TAG_CELL_TEXELS)?;
            for (level, (s, data)) in mip_chain_r8(img, side).into_iter().enumerate() {
                write_level(
                    queue,
                    &texture,
                    (level, layer),
                    &data,
                    (s as u32, s as u32),
                    1,
                );
            }
        }
        let view = texture.create_view(&wgpu::TextureViewDescriptor {
            label: Some("tag images view"),
            dimension: Some(wgpu::TextureViewDimension::D2Array),
            ..Default::default()
        });
        let sampler = device.create_sampler(&wgpu::SamplerDescriptor {
            label: Some("tag sampler"),
            address_mode_u: wgpu::AddressMode::ClampToEdge,
            address_mode_v: wgpu::AddressMode::ClampToEdge,
            mag_filter: wgpu::FilterMode::Linear,
            min_filter: wgpu::FilterMode::Linear,
            mipmap_filter: wgpu::MipmapFilterMode::Linear,
            anisotropy_clamp: 1,
            ..Default::default()
        });
        let tag_entries = [
            wgpu::BindGroupEntry {
                binding: 0,
                resource: wgpu::BindingResource::TextureView(&view),
            },
            wgpu::BindGroupEntry {
                binding: 1,
                resource: wgpu::BindingResource::Sampler(&sampler),
            },
        ];
        let tag_bind_group = device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("tag bind group"),
            layout: tag_layout,
            entries: &tag_entries,
        });
        // What the shading passes need of every instance, in one table: its label id and tag
        // layer.
        let table: Vec<[u32; 2]> = per_model
            .iter()
            .flatten()
            .map(|i| {
                let id = instance_id(i.params[2] as usize, i.params[1] as u32);
                [id, (i.params[0] as i32) as u32]
            })
            .collect();
        let table_view = upload_instance_table(device, queue, &table);
        let black_sums_view = upload_black_sums(device, queue, &tag_ids)?;
        let shade_bind_group = device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("shade scene bind group"),
            layout: shade_layout,
            entries: &[
                wgpu::BindGroupEntry {
                    binding: 2,
                    resource: wgpu::BindingResource::TextureView(&table_view),
                },
                wgpu::BindGroupEntry {
                    binding: 3,
                    resource: wgpu::BindingResource::TextureView(&black_sums_view),
                },
            ],
        });
        static NEXT_ID: std::sync::atomic::AtomicU64 = std::sync::atomic::AtomicU64::new(1);
        Ok(GpuScene {
            id: NEXT_ID.fetch_add(1, std::sync::atomic::Ordering::Relaxed),
            scene: scene.clone(),
            instances,
            occluders,
            tag_ids,
            tag_bind_group,
            shade_bind_group,
            materials,
        })
    }
}

/// Writes mip `level` of array layer `layer` of `texture`: `data`, `size` texels, `texel_bytes`
/// each.
pub(crate) fn write_level(
    queue: &wgpu::Queue,
    texture: &wgpu::Texture,
    (level, layer): (usize, usize),
    data: &[u8],
    size: (u32, u32),
    texel_bytes: u32,
) {
    queue.write_texture(
        wgpu::TexelCopyTextureInfo {
            texture,
            mip_level: level as u32,
            origin: wgpu::Origin3d {
                x: 0,
                y: 0,
                z: layer as u32,
            },
            aspect: wgpu::TextureAspect::All,
        },
        data,
        wgpu::TexelCopyBufferLayout {
            offset: 0,
            bytes_per_row: Some(size.0 * texel_bytes),
            rows_per_image: Some(size.1),
        },
        wgpu::Extent3d {
            width: size.0,
            height: size.1,
            depth_or_array_layers: 1,
        },
    );
}

/// The instance table as a texture of [`shaders::INSTANCE_ROW`]-texel rows (one texel at least).
fn upload_instance_table(
    device: &wgpu::Device,
    queue: &wgpu::Queue,
    table: &[[u32; 2]],
) -> wgpu::TextureView {
    let row = shaders::INSTANCE_ROW as usize;
    let (width, height) = (table.len().clamp(1, row), table.len().div_ceil(row).max(1));
    let mut texels = table.to_vec();
    texels.resize(width * height, [0, 0]);
    table_texture(
        device,
        queue,
        "instance table",
        (width as u32, height as u32),
        wgpu::TextureFormat::Rg32Uint,
        bytemuck::cast_slice(&texels),
    )
}

/// A table as a texture of one level: `size` texels of `format`, from `bytes`.
pub(crate) fn table_texture(
    device: &wgpu::Device,
    queue: &wgpu::Queue,
    label: &str,
    (width, height): (u32, u32),
    format: wgpu::TextureFormat,
    bytes: &[u8],
) -> wgpu::TextureView {
    let texture = device.create_texture_with_data(
        queue,
        &crate::passes::texture_2d(
            label,
            (width, height),
            format,
            wgpu::TextureUsages::TEXTURE_BINDING,
        ),
        wgpu::util::TextureDataOrder::LayerMajor,
        bytes,
    );
    texture.create_view(&Default::default())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn default_arena_instances() {
        let (inst, ids) = build_instances(&Scene::default_arena());
        let count = |n: &str| inst[MODELS.iter().position(|m| *m == n).unwrap()].len();
        assert_eq!(count("cube"), 256);
        assert_eq!(count("wall"), 4);
        assert_eq!(count("home_tag"), 28);
        assert_eq!(ids, vec![0, 256]);
        // Each instance knows its index in the table of all.
        let table: Vec<f32> = inst.iter().flatten().map(|i| i.params[3]).collect();
        assert!(table.iter().enumerate().all(|(k, &w)| w == k as f32));
    }

    #[test]
    fn mips_halve_to_one() {
        let levels = mip_chain_r8(vec![255; 160 * 160], 160);
        let sides: Vec<usize> = levels.iter().map(|l| l.0).collect();
        assert_eq!(sides, vec![160, 80, 40, 20, 10, 5, 2, 1]);
        assert!(levels.iter().all(|(_, d)| d.iter().all(|&v| v == 255)));
    }

    /// The shading passes' tag filter (shade.wgsl's `tag_albedo`, its arithmetic in f32) gives
    /// the mean albedo of a box as the cells counted one by one do: boxes within a cell (down
    /// to the smallest, where the counts cancel), across many, and past the tag's edge.
    #[test]
    fn black_sums_give_any_box_its_mean() {
        let n = tag36h11::TOTAL_WIDTH;
        let cells = tag36h11::cells(7).unwrap();
        let table = black_sums(&cells);
        let shader = |c: [f32; 2], reach: [f32; 2]| {
            let side = n as f32;
            let (mut box_lo, mut box_hi) = ([0.0f32; 2], [0.0f32; 2]);
            let (mut lo, mut hi, mut cell_lo, mut cell_hi) =
                ([0.0; 2], [0.0; 2], [0.0; 2], [0.0; 2]);
            for k in 0..2 {
                box_lo[k] = c[k] - reach[k];
                box_hi[k] = c[k] + reach[k];
                lo[k] = box_lo[k].clamp(0.0, side);
                hi[k] = box_hi[k].clamp(0.0, side);
                cell_lo[k] = lo[k].floor().min(side - 1.0);
                cell_hi[k] = hi[k].floor().min(side - 1.0);
            }
            let t = |x: f32, y: f32| table[y as usize * n + x as usize].map(f32::from);
            let (a, b) = (t(cell_lo[0], cell_lo[1]), t(cell_hi[0], cell_lo[1]));
            let (c, d) = (t(cell_lo[0], cell_hi[1]), t(cell_hi[0], cell_hi[1]));
            let along_x = |t: [f32; 4]| t[1] - t[0];
            let along_y = |t: [f32; 4]| t[2] - t[0];
            let black_cell = |t: [f32; 4]| t[3] - t[2] - t[1] + t[0];
            let fl = [lo[0] - cell_lo[0], lo[1] - cell_lo[1]];
            let fh = [hi[0] - cell_hi[0], hi[1] - cell_hi[1]];
            let black = (d[0] - c[0] - b[0] + a[0]) + fh[0] * (along_x(d) - along_x(b))
                - fl[0] * (along_x(c) - along_x(a))
                + fh[1] * (along_y(d) - along_y(c))
                - fl[1] * (along_y(b) - along_y(a))
                + fh[1] * (black_cell(d) * fh[0] - black_cell(c) * fl[0])
                - fl[1] * (black_cell(b) * fh[0] - black_cell(a) * fl[0]);
            let area = (box_hi[0] - box_lo[0]) * (box_hi[1] - box_lo[1]);
            (1.0 - black / area).clamp(0.0, 1.0)
        };
        // The same mean by cells: each black cell's overlap with the box; white outside.
        let direct = |c: [f64; 2], reach: [f64; 2]| {
            let (lo, hi) = (
                [c[0] - reach[0], c[1] - reach[1]],
                [c[0] + reach[0], c[1] + reach[1]],
            );
            let mut black = 0.0;
            for j in 0..n {
                for i in 0..n {
                    let w = (hi[0].min(i as f64 + 1.0) - lo[0].max(i as f64)).max(0.0);
                    let h = (hi[1].min(j as f64 + 1.0) - lo[1].max(j as f64)).max(0.0);
                    black += if cells[j * n + i] < 128 { w * h } else { 0.0 };
                }
            }
            1.0 - black / (4.0 * reach[0] * reach[1])
        };
        let boxes = [
            ([3.25, 4.125], [0.05, 0.025]),
            ([3.0, 3.0], [0.1, 0.1]),
            ([3.00005, 2.99995], [1e-4, 1e-4]),
            ([5.37, 6.81], [1e-4, 1e-4]),
            ([3.875, 2.125], [3.375, 0.625]),
            ([1.75, 5.25], [2.75, 5.75]),
            ([5.0, 5.0], [4.0, 4.0]),
            ([9.35, 5.1], [0.65, 4.9]),
            ([0.1, 9.9], [0.3, 0.3]),
        ];
        for (c, reach) in boxes {
            let got = shader(c.map(|v| v as f32), reach.map(|v| v as f32));
            let want = direct(c, reach);
            assert!(
                (f64::from(got) - want).abs() < 2e-4,
                "{c:?} +- {reach:?}: {got} against {want}"
            );
        }
        // The black square's ring and data bits: the mean over the whole tag.
        assert!((direct([5.0, 5.0], [5.0, 5.0]) - shader([5.0; 2], [5.0; 2]) as f64).abs() < 1e-6);
    }
}
