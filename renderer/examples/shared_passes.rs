//! Whether many views can share a pass and keep the bytes each has drawn alone (issue 19, item
//! 2 asks for both), in the two ways a driver offers, and what sharing saves at the floor.
//!
//! Each view draws one set of triangles (seeded, a third of them sliver-thin, every other one
//! sharing an edge with the one before, with attributes that vary fast across each), shifted a
//! little per view as another camera would see them, at the size of the renderer's 2x pinhole
//! image. The views are drawn:
//!
//! - **as tiles**: through a viewport at each tile origin of one 4 x 4 atlas, in one pass. The
//!   viewport's transform maps a vertex to `ndc * size / 2 + (origin + size / 2)` in floating
//!   point: at another origin the sum rounds at another magnitude, and the attributes
//!   interpolate from other window coordinates.
//! - **as layers** (where the adapter has `Features::MULTIVIEW`): each view a layer of one
//!   array texture, all drawn by one multiview pass, its per-view shift chosen by
//!   `@builtin(view_index)`; each view's viewport is at the origin.
//!
//! Each is compared texel by texel with every view drawn alone in a pass of its own, at the
//! origin (the control: view 0's tile is at the origin too). Then the floor: milliseconds a
//! view for the views drawn one pass each, as tiles, and as layers, a submission at a time.
//!
//! ```text
//! cargo run --release -p swarmcam-renderer --example shared_passes [-- TRIANGLES]
//! ```
//!
//! Results and their reading: `BENCHMARKS.md`, "Tiles and the same bytes".

use std::num::NonZeroU32;
use std::time::Instant;

/// A view: the renderer's 2x pinhole image of the swarmie camera, about.
const TILE: (u32, u32) = (660, 500);
/// Tiles a side of the atlas.
const SIDE: u32 = 4;
/// Views a batch as layers (at most the adapter's multiview count).
const MOST_LAYERS: u32 = 16;
const FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Rgba32Float;
/// Submissions timed a layout, after 5 of warm-up.
const TIMED: u32 = 30;

const SHADER: &str = r#"
struct Out {
    @builtin(position) position: vec4<f32>,
    @location(0) uv: vec2<f32>,
}
override VIEW: f32 = 0.0;
fn moved(p: vec3<f32>, uv: vec2<f32>, view: f32) -> Out {
    return Out(vec4<f32>(p.x + view * 0.013, p.y - view * 0.007, p.z, 1.0), uv);
}
@vertex fn vs_alone(@location(0) p: vec3<f32>, @location(1) uv: vec2<f32>) -> Out {
    return moved(p, uv, VIEW);
}
@fragment fn fs(in: Out) -> @location(0) vec4<f32> {
    return vec4<f32>(in.uv, fract(in.uv * 97.0));
}
"#;

/// The multiview entry point (it needs the feature to compile).
const SHADER_LAYERS: &str = r#"
@vertex fn vs_layers(@location(0) p: vec3<f32>, @location(1) uv: vec2<f32>, @builtin(view_index) view: u32) -> Out {
    return moved(p, uv, f32(view));
}
"#;

/// A seeded stream of numbers in [0, 1) (a 64-bit LCG's high bits).
struct Lcg(u64);

impl Lcg {
    fn next(&mut self) -> f32 {
        self.0 = self
            .0
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (self.0 >> 40) as f32 / (1u64 << 24) as f32
    }
}

/// `n` triangles' vertices (clip x, y, depth; u, v): scattered, a third of them slivers, and
/// every other one sharing an edge with the one before.
fn triangles(n: usize) -> Vec<[f32; 5]> {
    let mut r = Lcg(19);
    let mut v: Vec<[f32; 5]> = Vec::with_capacity(n * 3);
    let point = |r: &mut Lcg| {
        [
            r.next() * 2.2 - 1.1,
            r.next() * 2.2 - 1.1,
            r.next(),
            r.next(),
            r.next(),
        ]
    };
    for i in 0..n {
        let (a, b) = if i % 2 == 1 {
            (v[v.len() - 2], v[v.len() - 1])
        } else {
            (point(&mut r), point(&mut r))
        };
        let mut c = point(&mut r);
        if i % 3 == 0 {
            // A sliver: the third vertex near the first edge's middle.
            for k in 0..2 {
                c[k] = (a[k] + b[k]) / 2.0 + (r.next() - 0.5) * 0.01;
            }
        }
        v.extend([a, b, c]);
    }
    v
}

/// The device (with multiview where the adapter has it), its adapter's name and the views a
/// multiview pass may draw (0 without).
struct Probe {
    device: wgpu::Device,
    queue: wgpu::Queue,
    name: String,
    layers: u32,
    vertices: wgpu::Buffer,
    count: u32,
}

/// One pass of a [`Layout`]: its attachment's view, the views it draws (each a viewport's
/// origin and the view's pipeline), its multiview mask.
type PassOf = (wgpu::TextureView, Vec<(u32, u32, u32)>, Option<NonZeroU32>);

/// One way of drawing a batch: its targets and the passes of one submission.
struct Layout {
    texture: wgpu::Texture,
    passes: Vec<PassOf>,
    pipelines: Vec<wgpu::RenderPipeline>,
}

impl Probe {
    async fn new(triangles: usize) -> Result<Self, Box<dyn std::error::Error>> {
        let mut desc = wgpu::InstanceDescriptor::new_without_display_handle();
        desc.backends = wgpu::Backends::VULKAN;
        let instance = wgpu::Instance::new(desc);
        let adapter = instance
            .request_adapter(&wgpu::RequestAdapterOptions::default())
            .await?;
        let info = adapter.get_info();
        let multiview = adapter.features().contains(wgpu::Features::MULTIVIEW);
        let layers = match multiview {
            true => adapter.limits().max_multiview_view_count.min(MOST_LAYERS),
            false => 0,
        };
        let (device, queue) = adapter
            .request_device(&wgpu::DeviceDescriptor {
                label: None,
                required_features: match multiview {
                    true => wgpu::Features::MULTIVIEW,
                    false => wgpu::Features::empty(),
                },
                required_limits: wgpu::Limits {
                    max_multiview_view_count: layers,
                    ..wgpu::Limits::default()
                },
                ..Default::default()
            })
            .await?;
        let v = self::triangles(triangles);
        let vertices = device.create_buffer(&wgpu::BufferDescriptor {
            label: None,
            size: (v.len() * 20) as u64,
            usage: wgpu::BufferUsages::VERTEX | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        queue.write_buffer(&vertices, 0, bytemuck::cast_slice(&v));
        Ok(Probe {
            device,
            queue,
            name: format!("{} ({})", info.name, info.driver_info),
            layers,
            vertices,
            count: v.len() as u32,
        })
    }

    /// A pipeline drawing view `view` alone, or (`layers`) as many views as the mask has bits.
    fn pipeline(&self, view: u32, layers: Option<NonZeroU32>) -> wgpu::RenderPipeline {
        let source = match layers {
            Some(_) => format!("{SHADER}{SHADER_LAYERS}"),
            None => SHADER.to_string(),
        };
        let module = self
            .device
            .create_shader_module(wgpu::ShaderModuleDescriptor {
                label: None,
                source: wgpu::ShaderSource::Wgsl(source.into()),
            });
        let constants = [("VIEW", view as f64)];
        self.device
            .create_render_pipeline(&wgpu::RenderPipelineDescriptor {
                label: None,
                layout: None,
                vertex: wgpu::VertexState {
                    module: &module,
                    entry_point: Some(if layers.is_some() {
                        "vs_layers"
                    } else {
                        "vs_alone"
                    }),
                    compilation_options: wgpu::PipelineCompilationOptions {
                        constants: &constants,
                        ..Default::default()
                    },
                    buffers: &[Some(wgpu::VertexBufferLayout {
                        array_stride: 20,
                        step_mode: wgpu::VertexStepMode::Vertex,
                        attributes: &wgpu::vertex_attr_array![0 => Float32x3, 1 => Float32x2],
                    })],
                },
                fragment: Some(wgpu::FragmentState {
                    module: &module,
                    entry_point: Some("fs"),
                    compilation_options: Default::default(),
                    targets: &[Some(FORMAT.into())],
                }),
                primitive: Default::default(),
                depth_stencil: None,
                multisample: Default::default(),
                multiview_mask: layers,
                cache: None,
            })
    }

    /// A texture of `size` and `layers`.
    fn texture(&self, size: (u32, u32), layers: u32) -> wgpu::Texture {
        self.device.create_texture(&wgpu::TextureDescriptor {
            label: None,
            size: wgpu::Extent3d {
                width: size.0,
                height: size.1,
                depth_or_array_layers: layers,
            },
            mip_level_count: 1,
            sample_count: 1,
            dimension: wgpu::TextureDimension::D2,
            format: FORMAT,
            usage: wgpu::TextureUsages::RENDER_ATTACHMENT | wgpu::TextureUsages::COPY_SRC,
            view_formats: &[],
        })
    }

    /// `views` drawn one pass each, each into a layer of its own at the origin.
    fn alone(&self, views: u32) -> Layout {
        let texture = self.texture(TILE, views);
        let passes = (0..views)
            .map(|k| (layer_view(&texture, k, 1), vec![(0, 0, k)], None))
            .collect();
        let pipelines = (0..views).map(|k| self.pipeline(k, None)).collect();
        Layout {
            texture,
            passes,
            pipelines,
        }
    }

    /// `views` as the tiles of one atlas, in one pass.
    fn tiles(&self, views: u32) -> Layout {
        let texture = self.texture((TILE.0 * SIDE, TILE.1 * views.div_ceil(SIDE)), 1);
        let at = (0..views)
            .map(|k| ((k % SIDE) * TILE.0, (k / SIDE) * TILE.1, k))
            .collect();
        let pipelines = (0..views).map(|k| self.pipeline(k, None)).collect();
        Layout {
            passes: vec![(layer_view(&texture, 0, 1), at, None)],
            texture,
            pipelines,
        }
    }

    /// `views` as the layers of one array texture, in one multiview pass.
    fn layers(&self, views: u32) -> Layout {
        let texture = self.texture(TILE, views);
        let mask = NonZeroU32::new((1u32 << views) - 1);
        Layout {
            passes: vec![(layer_view(&texture, 0, views), vec![(0, 0, 0)], mask)],
            pipelines: vec![self.pipeline(0, mask)],
            texture,
        }
    }

    /// Draws `layout` in one submission and reads its texture back (layer after layer).
    fn draw(&self, layout: &Layout) -> Vec<f32> {
        let mut enc = self.device.create_command_encoder(&Default::default());
        self.record(&mut enc, layout);
        let t = &layout.texture;
        let (w, h, layers) = (t.width(), t.height(), t.depth_or_array_layers());
        let row = row_bytes(w);
        let readback = self.device.create_buffer(&wgpu::BufferDescriptor {
            label: None,
            size: (row * h * layers) as u64,
            usage: wgpu::BufferUsages::COPY_DST | wgpu::BufferUsages::MAP_READ,
            mapped_at_creation: false,
        });
        enc.copy_texture_to_buffer(
            t.as_image_copy(),
            wgpu::TexelCopyBufferInfo {
                buffer: &readback,
                layout: wgpu::TexelCopyBufferLayout {
                    offset: 0,
                    bytes_per_row: Some(row),
                    rows_per_image: Some(h),
                },
            },
            t.size(),
        );
        self.queue.submit([enc.finish()]);
        let slice = readback.slice(..);
        slice.map_async(wgpu::MapMode::Read, |_| {});
        self.device
            .poll(wgpu::PollType::wait_indefinitely())
            .expect("poll");
        let texels = bytemuck::cast_slice(&slice.get_mapped_range().expect("mapped")).to_vec();
        texels
    }

    /// Records `layout`'s passes.
    fn record(&self, enc: &mut wgpu::CommandEncoder, layout: &Layout) {
        for (view, at, mask) in &layout.passes {
            let mut pass = enc.begin_render_pass(&wgpu::RenderPassDescriptor {
                label: None,
                color_attachments: &[Some(wgpu::RenderPassColorAttachment {
                    view,
                    depth_slice: None,
                    resolve_target: None,
                    ops: wgpu::Operations {
                        load: wgpu::LoadOp::Clear(wgpu::Color::TRANSPARENT),
                        store: wgpu::StoreOp::Store,
                    },
                })],
                multiview_mask: *mask,
                ..Default::default()
            });
            pass.set_vertex_buffer(0, self.vertices.slice(..));
            for &(x, y, k) in at {
                let p = match mask {
                    Some(_) => &layout.pipelines[0],
                    None => &layout.pipelines[k as usize],
                };
                pass.set_pipeline(p);
                pass.set_viewport(x as f32, y as f32, TILE.0 as f32, TILE.1 as f32, 0.0, 1.0);
                pass.set_scissor_rect(x, y, TILE.0, TILE.1);
                pass.draw(0..self.count, 0..1);
            }
        }
    }

    /// Milliseconds a view of `layout`'s `views`, a submission at a time, waited for (not
    /// read back: the renderer reads back only its small outputs).
    fn time(&self, layout: &Layout, views: u32) -> f64 {
        let submit = || {
            let mut enc = self.device.create_command_encoder(&Default::default());
            self.record(&mut enc, layout);
            self.queue.submit([enc.finish()]);
            self.device
                .poll(wgpu::PollType::wait_indefinitely())
                .expect("poll");
        };
        for _ in 0..5 {
            submit();
        }
        let t = Instant::now();
        for _ in 0..TIMED {
            submit();
        }
        t.elapsed().as_secs_f64() * 1e3 / (TIMED * views) as f64
    }
}

/// Bytes a row of a read-back texture `w` texels wide (the copy's alignment).
fn row_bytes(w: u32) -> u32 {
    (w * 16).div_ceil(wgpu::COPY_BYTES_PER_ROW_ALIGNMENT) * wgpu::COPY_BYTES_PER_ROW_ALIGNMENT
}

/// A view of `layers` layers of `texture` from `first`.
fn layer_view(texture: &wgpu::Texture, first: u32, layers: u32) -> wgpu::TextureView {
    texture.create_view(&wgpu::TextureViewDescriptor {
        dimension: Some(match layers {
            1 => wgpu::TextureViewDimension::D2,
            _ => wgpu::TextureViewDimension::D2Array,
        }),
        base_array_layer: first,
        array_layer_count: Some(layers),
        ..Default::default()
    })
}

/// View `k`'s texels (4 floats each, row-major) in a read-back `texture` of `layout`'s kind: a
/// tile of a one-layer atlas, or a layer.
fn view_texels(texels: &[f32], texture: &wgpu::Texture, k: u32) -> Vec<f32> {
    let (row, h) = (row_bytes(texture.width()) / 16, texture.height());
    let (x, y, layer) = match texture.depth_or_array_layers() {
        1 => ((k % SIDE) * TILE.0, (k / SIDE) * TILE.1, 0),
        _ => (0, 0, k),
    };
    let mut out = Vec::with_capacity((TILE.0 * TILE.1 * 4) as usize);
    for r in y..y + TILE.1 {
        let at = (((layer * h + r) * row + x) * 4) as usize;
        out.extend_from_slice(&texels[at..at + (TILE.0 * 4) as usize]);
    }
    out
}

/// How a view `a` differs from the same view drawn alone, `b`: texels that differ in any bit,
/// in coverage, at 8 bits; the largest difference in u or v.
fn compare(a: &[f32], b: &[f32]) -> (usize, usize, usize, f32) {
    let eight = |c: f32| (c.clamp(0.0, 1.0) * 255.0).round() as u8;
    let (mut differ, mut coverage, mut bytes, mut most) = (0, 0, 0, 0.0f32);
    for (a, b) in a.chunks(4).zip(b.chunks(4)) {
        if a == b {
            continue;
        }
        differ += 1;
        if a.iter().all(|c| *c == 0.0) != b.iter().all(|c| *c == 0.0) {
            coverage += 1;
        }
        if eight(a[0]) != eight(b[0]) || eight(a[1]) != eight(b[1]) {
            bytes += 1;
        }
        most = most.max((a[0] - b[0]).abs()).max((a[1] - b[1]).abs());
    }
    (differ, coverage, bytes, most)
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let n: usize = match std::env::args().nth(1) {
        Some(s) => s
            .parse()
            .ok()
            .filter(|&n: &usize| n > 0)
            .ok_or_else(|| format!("TRIANGLES {s}: give a whole number, 1 or more"))?,
        None => 2000,
    };
    let probe = pollster::block_on(Probe::new(n))?;
    let tiles = SIDE * SIDE;
    println!("adapter: {}", probe.name);
    println!(
        "{n} triangles a view, {} x {}; multiview: {}",
        TILE.0,
        TILE.1,
        match probe.layers {
            0 => "not offered".to_string(),
            l => format!("up to {l} views a pass"),
        }
    );
    let alone = probe.alone(tiles);
    let alone_texels = probe.draw(&alone);
    let mut layouts = vec![("tiles", probe.tiles(tiles), tiles)];
    if probe.layers > 1 {
        layouts.push(("layers", probe.layers(probe.layers), probe.layers));
    }
    println!(
        "layout  view   texels differing: in any bit   in coverage   at 8 bits   largest in u, v"
    );
    for (name, layout, views) in &layouts {
        let texels = probe.draw(layout);
        for k in 0..*views {
            let a = view_texels(&texels, &layout.texture, k);
            let b = view_texels(&alone_texels, &alone.texture, k);
            let (differ, coverage, bytes, most) = compare(&a, &b);
            println!(
                "{name:6}  {k:4}   {differ:7} of {}          {coverage:9}   {bytes:9}   {most:.2e}",
                TILE.0 * TILE.1
            );
        }
    }
    println!("layout                              ms a view");
    let mut floors = vec![
        ("one pass a view (16 views)", probe.time(&alone, tiles)),
        (
            "tiles (16 views, one pass)",
            probe.time(&layouts[0].1, tiles),
        ),
    ];
    if let Some((_, layout, views)) = layouts.get(1) {
        floors.push((
            "one pass a view (as many as layers)",
            probe.time(&probe.alone(*views), *views),
        ));
        floors.push(("layers (one multiview pass)", probe.time(layout, *views)));
    }
    for (name, ms) in floors {
        println!("{name:35} {ms:9.3}");
    }
    Ok(())
}
