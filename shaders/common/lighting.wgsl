// Shared by scene.wgsl (shading every supersampled fragment) and shade.wgsl (shading once per
// output pixel from the visibility buffer): how a surface point is lit. Lambertian plus a
// glossy GGX lobe with exact Fresnel, lit by the sun (a directional light with a shadow map), by
// diffuse light from above (sky or ceiling) and from the lit ground, and mirroring that sky and
// ground in its glossy layer. The including module declares `frame`, `shadow_map` and
// `shadow_sampler`.

const PI: f32 = 3.14159265;

// Pipeline constants, not uniforms (llvmpipe runs both sides of a uniform branch): 1 with the
// sun up (its direct light, shadow and glint; frame.sun_lux > 0), 1 with the polariser in front
// of the lens.
override SUN: bool = true;
override POLARIZED: bool = false;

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

// The light at a surface point, in the terms the albedo scales and the terms it does not.
struct SurfaceLight {
    // Diffuse illuminance from the sky and the ground, lux in each channel.
    ambient: vec3<f32>,
    // The share of unpolarised diffuse light the lens passes (1 without a polariser).
    diffuse_t: f32,
    // The sun's illuminance on the surface (0 where it faces away or lies in shadow), lux in
    // each channel.
    sun: vec3<f32>,
    // The sun's glossy reflection, per lux.
    spec: f32,
    // The glossy layer's reflection of the surroundings, cd/m^2.
    sheen: vec3<f32>,
}

// The light at `world` with unit normal `n`, a glossy layer of GGX `roughness` and reflectance
// `f0` at normal incidence, seen from the lens.
fn surface_light(world: vec3<f32>, n: vec3<f32>, roughness: f32, f0: f32) -> SurfaceLight {
    var out: SurfaceLight;
    let v = normalize(frame.lens_world - world);
    let l = frame.sun_direction;
    // Diffuse light from a uniform sky (upper hemisphere) and from the lit ground (lower
    // hemisphere): irradiance (1 + n.z) / 2 and (1 - n.z) / 2 of each.
    out.ambient = frame.sky_rgb * (frame.sky_lux * 0.5 * (1.0 + n.z))
        + frame.bounce_rgb * (frame.ground_bounce_lux * 0.5 * (1.0 - n.z));
    let polarized = POLARIZED;
    // Diffuse light is unpolarised: a polariser passes half of what its axis passes.
    out.diffuse_t = select(1.0, 0.5 * POLARIZER_T, polarized);
    if SUN {
        let nl = dot(n, l);
        if nl > 0.0 {
            out.sun = frame.sun_rgb * (frame.sun_lux * nl * sun_visibility(world, n));
            out.spec = ggx_specular(n, v, l, roughness, f0, polarized);
        }
    }
    // The sheen: the glossy layer mirrors the sky above the horizon and the lit ground below
    // it; a rough lobe straddling the horizon sees both, over a band as wide as the lobe.
    let nv = max(dot(n, v), 1e-4);
    let r = reflect(-v, n);
    let up = clamp(0.5 + 0.5 * r.z / max(roughness * roughness, 0.02), 0.0, 1.0);
    let surroundings = mix(frame.bounce_rgb * (frame.ground_bounce_lux / PI), frame.background, up);
    var sheen = env_brdf(nv, roughness, f0);
    if polarized {
        // What the polariser passes of the reflection at the mirror angle (mostly p).
        sheen *= fresnel(nv, f0, true) / max(fresnel(nv, f0, false), 1e-6);
    }
    out.sheen = surroundings * sheen;
    return out;
}

// The radiance towards the lens (cd/m^2) of a surface of `albedo` in `light`.
fn lit(albedo: vec3<f32>, light: SurfaceLight) -> vec3<f32> {
    var radiance = albedo / PI * light.ambient * light.diffuse_t;
    if SUN {
        radiance += (albedo / PI * light.diffuse_t + vec3<f32>(light.spec)) * light.sun;
    }
    return radiance + light.sheen;
}
