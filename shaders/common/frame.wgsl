// Shared by scene.wgsl and shadow.wgsl: the per-frame uniforms and the per-instance inputs.

struct FrameUniforms {
    // Clip from world for the pinhole view (OpenCV camera axes, depth 0..1).
    clip_from_world: mat4x4<f32>,
    // Sun shadow-map clip from world (orthographic).
    sun_clip_from_world: mat4x4<f32>,
    // Unit vector towards the sun.
    sun_direction: vec3<f32>,
    // Sun illuminance on a surface facing it, lux.
    sun_lux: f32,
    // The lens's position in the world, metres.
    lens_world: vec3<f32>,
    // Diffuse illuminance from above (sky or ceiling) on a horizontal surface, lux.
    sky_lux: f32,
    // Radiance where no surface is hit (sky or ceiling), cd/m^2.
    background: vec3<f32>,
    // 1 when the sun casts shadows (there is a sun and a shadow map), 0 else.
    sun_shadows: u32,
    // Illuminance the ground reflects up onto a downward-facing surface, lux.
    ground_bounce_lux: f32,
    // This sub-frame's slice of time, seconds from the frame's time.
    slice_start_s: f32,
    slice_end_s: f32,
    // The exposure, seconds.
    exposure_s: f32,
    // The rolling shutter's read-out time from the top row to the bottom, seconds; 0 for a
    // global shutter.
    readout_s: f32,
    // The pinhole view as rays (shade.wgsl): focal length and principal point, pixels (corner
    // convention), and the camera's axes in the world (OpenCV: x right, y down, z forward).
    pinhole_focal_px: f32,
    pinhole_cx: f32,
    pinhole_cy: f32,
    camera_x: vec3<f32>,
    camera_y: vec3<f32>,
    camera_z: vec3<f32>,
    // The colours of the sun's, the sky's (or ceiling's) and the ground's light: linear sRGB
    // of unit luminance, multiplying their illuminances (white for a sensor without colour).
    sun_rgb: vec3<f32>,
    sky_rgb: vec3<f32>,
    bounce_rgb: vec3<f32>,
    // A colour sensor's red, green and blue filters' responses to linear sRGB (photosites.wgsl;
    // zero for a sensor without colour).
    photosite_r: vec4<f32>,
    photosite_g: vec4<f32>,
    photosite_b: vec4<f32>,
}

struct InstanceInput {
    @location(3) model_0: vec4<f32>,
    @location(4) model_1: vec4<f32>,
    @location(5) model_2: vec4<f32>,
    @location(6) model_3: vec4<f32>,
    @location(7) normal_0: vec4<f32>,
    @location(8) normal_1: vec4<f32>,
    @location(9) normal_2: vec4<f32>,
    // x: tag texture layer (or -1); y: object index; z: model; w: index in the scene's instance
    // table.
    @location(10) params: vec4<f32>,
}

fn instance_model(i: InstanceInput) -> mat4x4<f32> {
    return mat4x4<f32>(i.model_0, i.model_1, i.model_2, i.model_3);
}

fn instance_normal(i: InstanceInput) -> mat3x3<f32> {
    return mat3x3<f32>(i.normal_0.xyz, i.normal_1.xyz, i.normal_2.xyz);
}
