// Shared by distort.wgsl, coarse.wgsl and shade.wgsl: a colour sensor's RGGB quad of
// photosites behind each output pixel (red, green on the red row, green on the blue row, blue:
// top left, top right, bottom left, bottom right), which the lens passes write beside the
// radiance, each photosite's light through its filter, when the pipeline's PHOTOSITES is 1.

override PHOTOSITES: bool = false;

// Radiance `l` (linear sRGB) through the red, green and blue filters' response rows `r`, `g`,
// `b`, as the quad's four photosites see it.
fn through_filters(l: vec3<f32>, r: vec3<f32>, g: vec3<f32>, b: vec3<f32>) -> vec4<f32> {
    let green = dot(g, l);
    return vec4<f32>(dot(r, l), green, green, dot(b, l));
}
