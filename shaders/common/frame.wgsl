// Shared by scene.wgsl and shadow.wgsl: the per-frame uniforms and the per-instance inputs.

struct FrameUniforms {
    // Clip from world for the pinhole view (OpenCV camera axes, depth 0..1).
    clip_from_world: mat4x4<f32>,
    // Sun shadow-map clip from world (orthographic).
    sun_clip_from_world: mat4x4<f32>,
    // xyz: unit vector towards the sun; w: sun illuminance on a surface facing it, lux.
    sun: vec4<f32>,
    // xyz: lens position in the world; w: diffuse illuminance from above on a horizontal surface, lux.
    eye: vec4<f32>,
    // rgb: radiance where no surface is hit (sky or ceiling), cd/m^2; w: 1 when the sun casts shadows.
    background: vec4<f32>,
    // x: illuminance the ground reflects up onto a downward-facing surface, lux; yzw: unused
    // (the polariser is the scene pipelines' POLARIZED constant).
    bounce: vec4<f32>,
    // This sub-frame's slice of time (x: start, y: end, seconds from the frame's time), z: the
    // exposure, w: the rolling shutter's read-out time from the top row to the bottom, 0 for a
    // global shutter.
    shutter: vec4<f32>,
}

struct InstanceInput {
    @location(3) model_0: vec4<f32>,
    @location(4) model_1: vec4<f32>,
    @location(5) model_2: vec4<f32>,
    @location(6) model_3: vec4<f32>,
    @location(7) normal_0: vec4<f32>,
    @location(8) normal_1: vec4<f32>,
    @location(9) normal_2: vec4<f32>,
    // x: tag texture layer (or -1); y: object id.
    @location(10) params: vec4<f32>,
}

fn instance_model(i: InstanceInput) -> mat4x4<f32> {
    return mat4x4<f32>(i.model_0, i.model_1, i.model_2, i.model_3);
}

fn instance_normal(i: InstanceInput) -> mat3x3<f32> {
    return mat3x3<f32>(i.normal_0.xyz, i.normal_1.xyz, i.normal_2.xyz);
}
