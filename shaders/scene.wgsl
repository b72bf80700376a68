// The scene in linear radiance (cd/m^2), every supersampled fragment shaded (how: lighting.wgsl),
// and its surface outputs; visibility.wgsl adds the visibility pass's fragment stage, whose
// surfaces shade.wgsl shades once per output pixel.

@group(0) @binding(0) var<uniform> frame: FrameUniforms;
@group(0) @binding(1) var shadow_map: texture_depth_2d;
@group(0) @binding(2) var shadow_sampler: sampler_comparison;

@group(1) @binding(0) var tag_textures: texture_2d_array<f32>;
@group(1) @binding(1) var tag_sampler: sampler;

struct Material {
    base_color: vec4<f32>,
    // GGX roughness.
    roughness: f32,
    // Specular reflectance at normal incidence.
    f0: f32,
    // The primitive's slot in the models' tables (shade.wgsl's `prims`).
    slot: u32,
}
@group(2) @binding(0) var<uniform> material: Material;
@group(2) @binding(1) var base_texture: texture_2d<f32>;
@group(2) @binding(2) var base_sampler: sampler;

// A laminated printed tag's toner and paper albedo and laminate roughness come with its
// instance (swarmcam-core's TagPrint; by default 0.04, 0.85 and 0.35 for every tag).

struct VertexInput {
    @location(0) position: vec3<f32>,
    @location(1) normal: vec3<f32>,
    @location(2) uv: vec2<f32>,
}

struct VertexOutput {
    @builtin(position) clip: vec4<f32>,
    @location(0) world: vec3<f32>,
    @location(1) normal: vec3<f32>,
    @location(2) uv: vec2<f32>,
    @location(3) @interpolate(flat) tag_layer: i32,
    // (model + 1) << 24 | object index.
    @location(4) @interpolate(flat) instance: u32,
    // The instance's index in the scene's instance table (shade.wgsl's `instances`).
    @location(5) @interpolate(flat) table_index: u32,
    // A tag's toner and paper albedo and laminate roughness (0 for other instances).
    @location(6) @interpolate(flat) print: vec3<f32>,
}

@vertex
fn vs_scene(v: VertexInput, inst: InstanceInput) -> VertexOutput {
    let world = instance_model(inst) * vec4<f32>(v.position, 1.0);
    var out: VertexOutput;
    out.clip = frame.clip_from_world * world;
    out.world = world.xyz;
    out.normal = instance_normal(inst) * v.normal;
    out.uv = v.uv;
    out.tag_layer = i32(inst.params.x);
    out.instance = ((u32(inst.params.z) + 1u) << 24u) | u32(inst.params.y);
    out.table_index = u32(inst.params.w);
    out.print = vec3<f32>(inst.normal_0.w, inst.normal_1.w, inst.normal_2.w);
    return out;
}

// 1 in the coarse sub-frames' pipeline (see coarse.wgsl): their texture lookups are biased one
// mip level finer, so that textures are filtered to the fine pinhole's footprint and the jitter
// over the sub-frames does the rest of each pixel's averaging. (A constant of the pipeline: a
// bias of 0 at run time cost the fine pass about a tenth of its time on lavapipe.)
override COARSE: bool = false;

// 1 in the pipeline for tag materials (printed toner on paper, from the tag texture array),
// 0 in the one for base-coloured ones. A pipeline constant, not a uniform: llvmpipe runs both
// sides of a uniform branch, so a uniform cost every fragment both texture lookups.
override TAG: bool = false;


fn tag_albedo(uv: vec2<f32>, layer: i32) -> f32 {
    if COARSE {
        return textureSampleBias(tag_textures, tag_sampler, uv, layer, -1.0).r;
    }
    return textureSample(tag_textures, tag_sampler, uv, layer).r;
}

fn base_albedo(uv: vec2<f32>) -> vec3<f32> {
    if COARSE {
        return textureSampleBias(base_texture, base_sampler, uv, -1.0).rgb;
    }
    return textureSample(base_texture, base_sampler, uv).rgb;
}

struct SceneOut {
    @location(0) radiance: vec4<f32>,
    // x: range from the lens, metres; yzw: world position, metres. A one-channel target keeps
    // the range alone.
    @location(1) surface: vec4<f32>,
    @location(2) instance: u32,
}

@fragment
fn fs_scene(in: VertexOutput) -> SceneOut {
    var albedo: vec3<f32>;
    var roughness = material.roughness;
    // Every instance drawn with a tag material has a tag layer and its print.
    if TAG {
        albedo = vec3<f32>(mix(in.print.x, in.print.y, tag_albedo(in.uv, in.tag_layer)));
        roughness = in.print.z;
    } else {
        albedo = material.base_color.rgb * base_albedo(in.uv);
    }
    let n = normalize(in.normal);
    let light = surface_light(in.world, n, roughness, material.f0);
    let radiance = lit(albedo, light);

    var out: SceneOut;
    // Half-float storage: only the sun's specular glints exceed this, far above full scale.
    out.radiance = vec4<f32>(min(radiance, vec3<f32>(65000.0)), 1.0);
    out.surface = vec4<f32>(length(frame.lens_world - in.world), in.world);
    out.instance = in.instance;
    return out;
}

struct SurfaceOut {
    @location(1) surface: vec4<f32>,
    @location(2) instance: u32,
}

// The surface outputs alone, unshaded: the middle sub-frame of an exposure whose radiance is all
// drawn coarse (coarse.wgsl) still gives the labels their range and instance ids at 2x.
@fragment
fn fs_surface(in: VertexOutput) -> SurfaceOut {
    var out: SurfaceOut;
    out.surface = vec4<f32>(length(frame.lens_world - in.world), in.world);
    out.instance = in.instance;
    return out;
}
