//! The WGSL sources, from the workspace's `shaders/` folder, with their shared snippets from
//! `shaders/common/` prepended. Every module here is parsed and validated by naga in a CPU-only
//! test.

/// Per-frame (per-sub-frame) uniforms and instance inputs.
const FRAME: &str = include_str!("../../shaders/common/frame.wgsl");
/// The full-screen triangle.
const FULLSCREEN: &str = include_str!("../../shaders/common/fullscreen.wgsl");
/// The rolling shutter's share of each row.
const SHUTTER: &str = include_str!("../../shaders/common/shutter.wgsl");
/// How a surface point is lit (the scene and shading passes).
const LIGHTING: &str = include_str!("../../shaders/common/lighting.wgsl");
/// A sub-frame's share of a row, and the surface at a pinhole position (the lens and shading
/// passes).
const SURFACE: &str = include_str!("../../shaders/common/surface.wgsl");
/// The scene pass's vertex stage and fragment stages.
const SCENE: &str = include_str!("../../shaders/scene.wgsl");
const SENSOR_PARAMS: &str = include_str!("../../shaders/common/sensor_params.wgsl");
/// A colour sensor's photosites, which the lens passes write beside the radiance.
const PHOTOSITES: &str = include_str!("../../shaders/common/photosites.wgsl");

/// The sun's shadow map pass.
pub fn shadow() -> String {
    [FRAME, include_str!("../../shaders/shadow.wgsl")].concat()
}

/// The scene pass: linear radiance.
pub fn scene() -> String {
    [FRAME, LIGHTING, SCENE].concat()
}

/// Bits of the visibility buffer's second word that hold the surface normal (the rest hold the
/// primitive's slot: up to 2^12 primitives).
pub const NORMAL_BITS: u32 = 20;

fn normal_bits() -> String {
    format!("const NORMAL_BITS: u32 = {NORMAL_BITS}u;\n")
}

/// Instances a row of the shading passes' instance table (a texture).
pub const INSTANCE_ROW: u32 = 1024;

/// The visibility pass: the scene pass's vertex stage, and a fragment stage that writes what
/// identifies and describes each pixel's surface.
pub fn visibility() -> String {
    [
        FRAME,
        LIGHTING,
        SCENE,
        &normal_bits(),
        include_str!("../../shaders/visibility.wgsl"),
    ]
    .concat()
}

/// The shading passes: the visibility buffer's surfaces shaded once per output pixel, through
/// the lens (written for 2 x 2 sub-pixels a pixel).
pub fn shade() -> String {
    const _: () = assert!(DISTORT_TAPS == 2, "shade.wgsl takes 2 x 2 sub-pixels");
    [
        FRAME,
        FULLSCREEN,
        SHUTTER,
        LIGHTING,
        SURFACE,
        PHOTOSITES,
        &normal_bits(),
        &format!("const INSTANCE_ROW: u32 = {INSTANCE_ROW}u;\n"),
        &format!(
            "const TAG_CELLS: f32 = {}.0;\n",
            swarmcam_core::tag36h11::TOTAL_WIDTH
        ),
        include_str!("../../shaders/shade.wgsl"),
    ]
    .concat()
}

/// Bilinear taps a side that the lens pass averages into each output pixel (even: the look-up
/// table keeps them in pairs).
pub const DISTORT_TAPS: u32 = 2;
const _: () = assert!(DISTORT_TAPS % 2 == 0, "DISTORT_TAPS must be even");

/// From the pinhole render to the distorted lens image, plus the range output.
pub fn distort() -> String {
    const _: () = assert!(
        DISTORT_TAPS == 2,
        "a colour sensor's photosites are the 2 x 2 taps"
    );
    let taps = format!("const TAPS: i32 = {DISTORT_TAPS};\n");
    [
        FRAME,
        FULLSCREEN,
        SHUTTER,
        SURFACE,
        PHOTOSITES,
        &taps,
        include_str!("../../shaders/distort.wgsl"),
    ]
    .concat()
}

/// Coarse sub-frames a batch at most: the tiles of one atlas (`TILES` in coarse.wgsl).
pub const COARSE_TILES: u32 = 20;

/// Rectangles drawn directly a re-projected coarse tile at most (`DRAWN_RECTS` in coarse.wgsl).
pub const DRAWN_RECTS: u32 = 4;

/// The coarse sub-frames' resolve into the lens image.
pub fn coarse() -> String {
    let tiles =
        format!("const TILES: u32 = {COARSE_TILES}u;\nconst DRAWN_RECTS: u32 = {DRAWN_RECTS}u;\n");
    [
        FULLSCREEN,
        SHUTTER,
        PHOTOSITES,
        &tiles,
        include_str!("../../shaders/coarse.wgsl"),
    ]
    .concat()
}

/// The first sensor stage: exposure, sRGB, 8-bit.
pub fn sensor() -> String {
    let block = format!("const BLOCK: u32 = {GLARE_BLOCK}u;\n");
    [
        FULLSCREEN,
        &block,
        SENSOR_PARAMS,
        include_str!("../../shaders/sensor.wgsl"),
    ]
    .concat()
}

/// The colour webcam's ISP: white balance, demosaicing, colour matrix (`isp.wgsl`), its
/// white balance reducing the mosaic in blocks of [`GLARE_BLOCK`] pixels.
pub fn isp() -> String {
    let block = format!("const BLOCK: u32 = {GLARE_BLOCK}u;\n");
    [
        FULLSCREEN,
        &block,
        SENSOR_PARAMS,
        include_str!("../../shaders/isp.wgsl"),
    ]
    .concat()
}

/// Pixels a side of one texel of the veiling-glare halo (`BLOCK` in glare.wgsl). The halo is
/// smooth (a Gaussian of [`GLARE_SIGMA_PX`]): 16 px texels sample it finely enough, and its
/// two blur passes then take 19 taps a texel over 20 x 15 texels (at 8 px, 37 taps over 40 x 30
/// cost llvmpipe 1.8 ms a frame: one 64 px tile, one thread).
pub const GLARE_BLOCK: u32 = 16;

/// The standard deviation of the veiling-glare halo's Gaussian, pixels (15 % of a 320 px image).
pub const GLARE_SIGMA_PX: f64 = 48.0;

/// The lens's veiling-glare halo: block means, then a wide separable Gaussian (`SIGMA` in halo
/// texels, cut at `RADIUS`, three of them).
pub fn glare() -> String {
    let sigma = GLARE_SIGMA_PX / GLARE_BLOCK as f64;
    let consts = format!(
        "const BLOCK: i32 = {GLARE_BLOCK};\nconst SIGMA: f32 = {sigma:?};\nconst RADIUS: i32 = {};\n",
        (3.0 * sigma).round() as i32
    );
    [
        FULLSCREEN,
        &consts,
        include_str!("../../shaders/glare.wgsl"),
    ]
    .concat()
}

/// Every module by name, for validation.
pub fn all() -> Vec<(&'static str, String)> {
    vec![
        ("shadow", shadow()),
        ("scene", scene()),
        ("distort", distort()),
        ("sensor", sensor()),
        ("isp", isp()),
        ("glare", glare()),
        ("coarse", coarse()),
        ("visibility", visibility()),
        ("shade", shade()),
    ]
}

#[cfg(test)]
mod tests {
    #[test]
    fn every_shader_parses_and_validates_with_naga() {
        for (name, src) in super::all() {
            let module = naga::front::wgsl::parse_str(&src)
                .unwrap_or_else(|e| panic!("{name}.wgsl: {}", e.emit_to_string(&src)));
            naga::valid::Validator::new(
                naga::valid::ValidationFlags::all(),
                naga::valid::Capabilities::default(),
            )
            .validate(&module)
            .unwrap_or_else(|e| panic!("{name}.wgsl: {}", e.emit_to_string(&src)));
        }
    }
}
