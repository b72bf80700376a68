// The colour webcam's ISP, after the sensor's mosaic (sensor.wgsl's fs_mosaic): the grey-world
// auto white balance in two reductions (`fs_raw_means`: each BLOCK x BLOCK block's mean red,
// green and blue photosite over its unclipped RGGB quads; `fs_awb`: the frame's, to the gains
// that make red and blue average as green, within the ISP's range), then `fs_isp`: bilinear
// demosaicing (each photosite keeps its channel and takes the others as the mean of its
// nearest photosites of each, the mosaic mirrored at its edges), the mean of each output
// pixel's 2 x 2 photosites, the white-balance gains (clipped at full scale), the colour
// matrix, the sRGB curve and 8-bit codes. swarmcam-core's `sensor::cfa` is the CPU reference.

// The mosaic, an RGGB quad of photosites a texel (red, green on the red row, green on the blue
// row, blue) for each output pixel (fs_raw_means, fs_isp), or the block means (fs_awb).
@group(0) @binding(0) var source: texture_2d<f32>;
@group(0) @binding(1) var<uniform> sensor: SensorParams;
// The white-balance gains (fs_isp; the other entry points do not read it).
@group(0) @binding(2) var gains: texture_2d<f32>;

override OUTPUT_NOISE: bool = false;

@fragment
fn fs_raw_means(in: FullscreenOut) -> @location(0) vec4<f32> {
    let t = vec2<i32>(floor(in.position.xy));
    let size = vec2<i32>(textureDimensions(source));
    let b = i32(BLOCK);
    var sum = vec3<f32>(0.0);
    var quads = 0.0;
    // The block's quads, those with a photosite near full scale left out: the white balance
    // sees only what the sensor measured.
    for (var y = 0; y < b; y += 1) {
        for (var x = 0; x < b; x += 1) {
            let p = t * b + vec2<i32>(x, y);
            if all(p < size) {
                let q = textureLoad(source, p, 0);
                if max(max(q.r, q.g), max(q.b, q.a)) < sensor.awb_saturation {
                    sum += vec3<f32>(q.r, 0.5 * (q.g + q.b), q.a);
                    quads += 1.0;
                }
            }
        }
    }
    // The means, and the quads they cover (the block's weight).
    return vec4<f32>(sum / max(quads, 1.0), quads);
}

@fragment
fn fs_awb(in: FullscreenOut) -> @location(0) vec4<f32> {
    let size = vec2<i32>(textureDimensions(source));
    var sum = vec3<f32>(0.0);
    var weight = 0.0;
    for (var y = 0; y < size.y; y += 1) {
        for (var x = 0; x < size.x; x += 1) {
            let m = textureLoad(source, vec2<i32>(x, y), 0);
            sum += m.rgb * m.a;
            weight += m.a;
        }
    }
    // Nothing measured (every quad clipped or black): the gains for white.
    let white = vec3<f32>(
        dot(sensor.response_r.xyz, vec3<f32>(1.0)),
        dot(sensor.response_g.xyz, vec3<f32>(1.0)),
        dot(sensor.response_b.xyz, vec3<f32>(1.0)),
    );
    var mean = white;
    if weight > 0.0 && all(sum > vec3<f32>(0.0)) {
        mean = sum / weight;
    }
    let lo = sensor.awb_range.x;
    let hi = sensor.awb_range.y;
    return vec4<f32>(
        clamp(mean.g / mean.r, lo, hi),
        1.0,
        clamp(mean.g / mean.b, lo, hi),
        1.0,
    );
}

fn mirrored(p: vec2<i32>, size: vec2<i32>) -> vec2<i32> {
    let q = abs(p);
    return select(q, 2 * size - 2 - q, q >= size);
}

// The photosite at `q` (two a side an output pixel), the mosaic mirrored at its edges.
fn raw_at(q: vec2<i32>) -> f32 {
    let m = mirrored(q, 2 * vec2<i32>(textureDimensions(source)));
    let quad = textureLoad(source, m >> vec2<u32>(1u), 0);
    return quad[(m.x & 1) + 2 * (m.y & 1)];
}

// Output pixel `p`: its four photosites (an RGGB quad) demosaiced bilinearly and averaged
// (the ISP's scaling of the sensor to the output size), white-balanced, colour-corrected,
// encoded. The quad and its ring of neighbours are loaded once: v[y][x] is the photosite at
// 2p + (x - 1, y - 1) (the ring's top-right and bottom-left corners are not needed).
@fragment
fn fs_isp(in: FullscreenOut) -> @location(0) vec4<f32> {
    let p = vec2<i32>(floor(in.position.xy));
    let o = 2 * p - vec2<i32>(1);
    var v: array<array<f32, 4>, 4>;
    for (var y = 0; y < 4; y += 1) {
        for (var x = 0; x < 4; x += 1) {
            if (x == 3 && y == 0) || (x == 0 && y == 3) {
                continue;
            }
            v[y][x] = raw_at(o + vec2<i32>(x, y));
        }
    }
    // Red at (1, 1): its own red, green beside it, blue at its corners.
    let at_red = vec3<f32>(
        v[1][1],
        0.25 * (v[1][0] + v[1][2] + v[0][1] + v[2][1]),
        0.25 * (v[0][0] + v[0][2] + v[2][0] + v[2][2]),
    );
    // Green on the red row at (2, 1): red beside it, blue above and below.
    let at_green_r = vec3<f32>(0.5 * (v[1][1] + v[1][3]), v[1][2], 0.5 * (v[0][2] + v[2][2]));
    // Green on the blue row at (1, 2): red above and below, blue beside it.
    let at_green_b = vec3<f32>(0.5 * (v[1][1] + v[3][1]), v[2][1], 0.5 * (v[2][0] + v[2][2]));
    // Blue at (2, 2): red at its corners, green beside it, its own blue.
    let at_blue = vec3<f32>(
        0.25 * (v[1][1] + v[1][3] + v[3][1] + v[3][3]),
        0.25 * (v[2][1] + v[2][3] + v[1][2] + v[3][2]),
        v[2][2],
    );
    let camera = 0.25 * (at_red + at_green_r + at_green_b + at_blue);
    // Balanced, each channel clipped where green clips (the smallest gain), so that a pixel
    // clipped in every channel stays white.
    let balanced = min(camera * textureLoad(gains, vec2<i32>(0, 0), 0).rgb, vec3<f32>(1.0));
    let rgb = vec3<f32>(
        dot(sensor.matrix_r.xyz, balanced),
        dot(sensor.matrix_g.xyz, balanced),
        dot(sensor.matrix_b.xyz, balanced),
    );
    var code = srgb_encode(clamp(rgb, vec3<f32>(0.0), vec3<f32>(1.0)));
    if OUTPUT_NOISE {
        let width = textureDimensions(source).x;
        var state = pcg(sensor.seed_lo ^ pcg(sensor.seed_hi ^ pcg(~(u32(p.y) * width + u32(p.x)))));
        let h0 = gaussian2(&state);
        let h1 = gaussian2(&state);
        code += sensor.output_noise * vec3<f32>(h0, h1.x);
    }
    return vec4<f32>(clamp(code, vec3<f32>(0.0), vec3<f32>(1.0)), 1.0);
}
