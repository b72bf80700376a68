// Sun shadow map: depth only, orthographic from the sun.

@group(0) @binding(0) var<uniform> frame: FrameUniforms;

struct VertexInput {
    @location(0) position: vec3<f32>,
    @location(1) normal: vec3<f32>,
    @location(2) uv: vec2<f32>,
}

@vertex
fn vs_shadow(v: VertexInput, inst: InstanceInput) -> @builtin(position) vec4<f32> {
    let world = instance_model(inst) * vec4<f32>(v.position, 1.0);
    return frame.sun_clip_from_world * world;
}
