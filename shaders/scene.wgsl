// The scene in linear radiance (cd/m^2): Lambertian plus a glossy GGX lobe with exact Fresnel,
// lit by the sun (a directional light with a shadow map), by diffuse light from above (sky or
// ceiling) and from the lit ground, and mirroring that sky and ground in its glossy layer.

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
}
@group(2) @binding(0) var<uniform> material: Material;
@group(2) @binding(1) var base_texture: texture_2d<f32>;
@group(2) @binding(2) var base_sampler: sampler;

// Laminated printed tag: white paper and black toner albedo.
const TAG_WHITE: f32 = 0.85;
const TAG_BLACK: f32 = 0.04;
const PI: f32 = 3.14159265;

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
    return out;
}

fn sun_visibility(world: vec3<f32>, n: vec3<f32>) -> f32 {
    if frame.sun_shadows == 0u {
        return 1.0;
    }
    // Offset along the normal against acne; the comparison sampler's linear filter blends the
    // 2x2 nearest texels' results (percentage-closer filtering).
    let p = frame.sun_clip_from_world * vec4<f32>(world + n * 0.002, 1.0);
    let uv = vec2<f32>(p.x * 0.5 + 0.5, 0.5 - p.y * 0.5);
    if any(uv < vec2<f32>(0.0)) || any(uv > vec2<f32>(1.0)) {
        return 1.0;
    }
    return textureSampleCompareLevel(shadow_map, shadow_sampler, uv, p.z - 0.0005);
}

// A linear polariser's transmission along its axis (a real film, not an ideal one): it passes
// half of that, 0.45, of unpolarised light.
const POLARIZER_T: f32 = 0.9;

// Fresnel reflectance of a dielectric with reflectance f0 at normal incidence, for light
// arriving at cos_i: unpolarised (s and p averaged), or what a polariser passes with its axis in
// the plane of incidence (p only: it blocks the s-polarised glare).
fn fresnel(cos_i: f32, f0: f32, polarized: bool) -> f32 {
    let s0 = sqrt(clamp(f0, 0.0, 0.99));
    let eta = (1.0 + s0) / (1.0 - s0);
    let c = clamp(cos_i, 1e-4, 1.0);
    let sin_t2 = (1.0 - c * c) / (eta * eta);
    let cos_t = sqrt(max(1.0 - sin_t2, 0.0));
    let rs = pow((c - eta * cos_t) / (c + eta * cos_t), 2.0);
    let rp = pow((cos_t - eta * c) / (cos_t + eta * c), 2.0);
    if polarized {
        return 0.5 * POLARIZER_T * rp;
    }
    return 0.5 * (rs + rp);
}

fn ggx_specular(n: vec3<f32>, v: vec3<f32>, l: vec3<f32>, roughness: f32, f0: f32, polarized: bool) -> f32 {
    let h = normalize(v + l);
    let nl = max(dot(n, l), 0.0);
    let nv = max(dot(n, v), 1e-4);
    let nh = max(dot(n, h), 0.0);
    let vh = max(dot(v, h), 0.0);
    let a = roughness * roughness;
    let a2 = a * a;
    let q = nh * nh * (a2 - 1.0) + 1.0;
    let d = a2 / (PI * q * q);
    let k = a / 2.0;
    let g = (nl / (nl * (1.0 - k) + k)) * (nv / (nv * (1.0 - k) + k));
    let f = fresnel(vh, f0, polarized);
    return d * g * f / max(4.0 * nl * nv, 1e-4);
}

// The glossy layer's reflection of uniform surroundings, integrated over its GGX lobe: the
// split-sum environment BRDF in Karis's analytic fit ("Physically Based Shading on Mobile",
// 2014), for reflectance f0 at normal incidence.
fn env_brdf(nv: f32, roughness: f32, f0: f32) -> f32 {
    let c0 = vec4<f32>(-1.0, -0.0275, -0.572, 0.022);
    let c1 = vec4<f32>(1.0, 0.0425, 1.04, -0.04);
    let r = roughness * c0 + c1;
    let a004 = min(r.x * r.x, exp2(-9.28 * nv)) * r.x + r.y;
    let ab = vec2<f32>(-1.04, 1.04) * a004 + r.zw;
    return f0 * ab.x + ab.y;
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

// Pipeline constants too, for the same reason: 1 with the sun up (its direct light, shadow and
// glint; frame.sun_lux > 0), 1 with the polariser in front of the lens.
override SUN: bool = true;
override POLARIZED: bool = false;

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
    // Every instance drawn with a tag material has a tag layer.
    if TAG {
        albedo = vec3<f32>(mix(TAG_BLACK, TAG_WHITE, tag_albedo(in.uv, in.tag_layer)));
    } else {
        albedo = material.base_color.rgb * base_albedo(in.uv);
    }
    let n = normalize(in.normal);
    let v = normalize(frame.lens_world - in.world);
    let l = frame.sun_direction;
    let roughness = material.roughness;
    let f0 = material.f0;

    // Diffuse light from a uniform sky (upper hemisphere) and from the lit ground (lower
    // hemisphere): irradiance (1 + n.z) / 2 and (1 - n.z) / 2 of each.
    let ambient = frame.sky_lux * 0.5 * (1.0 + n.z) + frame.ground_bounce_lux * 0.5 * (1.0 - n.z);
    let polarized = POLARIZED;
    // Diffuse light is unpolarised: a polariser passes half of what its axis passes.
    let diffuse_t = select(1.0, 0.5 * POLARIZER_T, polarized);
    var radiance = albedo / PI * ambient * diffuse_t;

    if SUN {
        let nl = dot(n, l);
        if nl > 0.0 {
            let e = frame.sun_lux * nl * sun_visibility(in.world, n);
            let spec = ggx_specular(n, v, l, roughness, f0, polarized);
            radiance += (albedo / PI * diffuse_t + vec3<f32>(spec)) * e;
        }
    }

    // The sheen: the glossy layer mirrors the sky above the horizon and the lit ground below
    // it; a rough lobe straddling the horizon sees both, over a band as wide as the lobe.
    let nv = max(dot(n, v), 1e-4);
    let r = reflect(-v, n);
    let up = clamp(0.5 + 0.5 * r.z / max(roughness * roughness, 0.02), 0.0, 1.0);
    let surroundings = mix(vec3<f32>(frame.ground_bounce_lux / PI), frame.background, up);
    var sheen = env_brdf(nv, roughness, f0);
    if polarized {
        // What the polariser passes of the reflection at the mirror angle (mostly p).
        sheen *= fresnel(nv, f0, true) / max(fresnel(nv, f0, false), 1e-6);
    }
    radiance += surroundings * sheen;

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
