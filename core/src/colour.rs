//! The colour of light: a correlated colour temperature to linear sRGB (the renderer's
//! radiance space, Rec. 709 primaries and D65 white), by integrating Planck's law against the
//! CIE 1931 standard observer.
//!
//! The observer is Wyman, Sloan and Shirley's multi-lobe fit of the CIE 1931 2-degree colour
//! matching functions ("Simple Analytic Approximations to the CIE XYZ Color Matching
//! Functions", JCGT 2(2), 2013); the tests check the result against the CIE's illuminant A
//! (a Planckian radiator at 2856 K) and against Kim et al.'s cubic fit of the Planckian locus.
//! Daylight is not exactly Planckian (the CIE daylight locus lies a little above it, towards
//! green); at the temperatures used here the two differ by less than the spread between days.

/// Direct sunlight at middle and high elevations: about 5,500 K (CIE D55 is defined for it).
pub const SUN_CCT_K: f64 = 5500.0;
/// A clear blue sky's diffuse light: 10,000-15,000 K; 12,000 K.
pub const SKY_CCT_K: f64 = 12_000.0;
/// An overcast sky: about 6,500 K (CIE D65, average daylight).
pub const OVERCAST_CCT_K: f64 = 6500.0;
/// Indoor fluorescent or LED light: 3,000-4,500 K; 4,000 K ("cool white") by default.
pub const INDOOR_CCT_K: f64 = 4000.0;
/// The range of indoor light a dataset draws from: 3,000-4,500 K.
pub const INDOOR_CCT_RANGE_K: [f64; 2] = [3000.0, 4500.0];
/// The colour temperatures a light may have: Kim et al.'s range of the Planckian locus.
pub const CCT_RANGE_K: [f64; 2] = [1667.0, 25_000.0];

/// The sRGB transfer curve (IEC 61966-2-1): linear 0..1 to its encoded value 0..1.
pub fn srgb_encode(linear: f64) -> f64 {
    let c = linear.clamp(0.0, 1.0);
    if c <= 0.003_130_8 {
        12.92 * c
    } else {
        1.055 * c.powf(1.0 / 2.4) - 0.055
    }
}

/// Luminance (CIE Y) of a linear sRGB colour.
pub fn luminance(rgb: [f64; 3]) -> f64 {
    0.2126 * rgb[0] + 0.7152 * rgb[1] + 0.0722 * rgb[2]
}

/// One lobe of the fit: a Gaussian with a different width on each side of its peak.
fn lobe(lambda_nm: f64, mu: f64, below: f64, above: f64) -> f64 {
    let s = if lambda_nm < mu { below } else { above };
    let t = (lambda_nm - mu) / s;
    (-0.5 * t * t).exp()
}

/// The CIE 1931 colour matching functions at a wavelength (Wyman et al.'s fit).
pub fn cie1931_xyz_bar(lambda_nm: f64) -> [f64; 3] {
    let l = lambda_nm;
    [
        1.056 * lobe(l, 599.8, 37.9, 31.0) + 0.362 * lobe(l, 442.0, 16.0, 26.7)
            - 0.065 * lobe(l, 501.1, 20.4, 26.2),
        0.821 * lobe(l, 568.8, 46.9, 40.5) + 0.286 * lobe(l, 530.9, 16.3, 31.1),
        1.217 * lobe(l, 437.0, 11.8, 36.0) + 0.681 * lobe(l, 459.0, 26.0, 13.8),
    ]
}

/// Planck's law, spectral radiance up to a constant, at a wavelength and temperature.
fn planck(lambda_nm: f64, t_k: f64) -> f64 {
    // c2 = h c / k, in nm K.
    const C2: f64 = 1.438_776_877e7;
    let l = lambda_nm;
    1.0 / (l.powi(5) * ((C2 / (l * t_k)).exp() - 1.0))
}

/// CIE XYZ of a Planckian radiator, scaled to Y = 1: 360-830 nm in 1 nm steps.
pub fn planckian_xyz(cct_k: f64) -> [f64; 3] {
    let mut xyz = [0.0; 3];
    for n in 360..=830 {
        let l = n as f64;
        let p = planck(l, cct_k);
        let bar = cie1931_xyz_bar(l);
        for k in 0..3 {
            xyz[k] += p * bar[k];
        }
    }
    let y = xyz[1];
    xyz.map(|v| v / y)
}

/// CIE 1931 chromaticity (x, y) of a Planckian radiator.
pub fn planckian_xy(cct_k: f64) -> [f64; 2] {
    let [x, y, z] = planckian_xyz(cct_k);
    let s = x + y + z;
    [x / s, y / s]
}

/// Linear sRGB from CIE XYZ (IEC 61966-2-1).
pub fn srgb_from_xyz(xyz: [f64; 3]) -> [f64; 3] {
    let [x, y, z] = xyz;
    [
        3.2406 * x - 1.5372 * y - 0.4986 * z,
        -0.9689 * x + 1.8758 * y + 0.0415 * z,
        0.0557 * x - 0.2040 * y + 1.0570 * z,
    ]
}

/// The linear sRGB colour of light at a correlated colour temperature, with unit luminance:
/// what one lux of it is in each channel. Channels below zero (none above 1,900 K) are 0.
pub fn light_rgb(cct_k: f64) -> [f64; 3] {
    let rgb = srgb_from_xyz(planckian_xyz(cct_k)).map(|c| c.max(0.0));
    let y = luminance(rgb);
    rgb.map(|c| c / y)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Kim et al.'s cubic fit of the Planckian locus (US patent 7,024,034; 2002), 1667-25000 K.
    fn kim_xy(t: f64) -> [f64; 2] {
        let (t2, t3) = (t * t, t * t * t);
        let x = if t <= 4000.0 {
            -0.266_123_9e9 / t3 - 0.234_358_9e6 / t2 + 0.877_695_6e3 / t + 0.179_910
        } else {
            -3.025_846_9e9 / t3 + 2.107_037_9e6 / t2 + 0.222_634_7e3 / t + 0.240_390
        };
        let (x2, x3) = (x * x, x * x * x);
        let y = if t <= 2222.0 {
            -1.106_381_4 * x3 - 1.348_110_20 * x2 + 2.185_558_32 * x - 0.202_196_83
        } else if t <= 4000.0 {
            -0.954_947_6 * x3 - 1.374_185_93 * x2 + 2.091_370_15 * x - 0.167_488_67
        } else {
            3.081_758_0 * x3 - 5.873_386_70 * x2 + 3.751_129_97 * x - 0.370_014_83
        };
        [x, y]
    }

    #[test]
    fn issue_21_light_colour_follows_the_planckian_locus() {
        // CIE illuminant A: a Planckian radiator at 2856 K, x = 0.44757, y = 0.40745.
        let [x, y] = planckian_xy(2856.0);
        assert!(
            (x - 0.44757).abs() < 0.002 && (y - 0.40745).abs() < 0.002,
            "{x} {y}"
        );
        // Kim et al.'s independent fit of the locus, 2000-20000 K.
        // (The fit of the observer is off by 0.0027 in x at 2000 K, under 0.0015 from 2500 K.)
        for t in [2000.0, 3000.0, 4000.0, 5500.0, 6500.0, 12_000.0, 20_000.0] {
            let ours = planckian_xy(t);
            let kim = kim_xy(t);
            assert!(
                (ours[0] - kim[0]).abs() < 0.003 && (ours[1] - kim[1]).abs() < 0.003,
                "{t} K: {ours:?} against {kim:?}"
            );
        }
    }

    #[test]
    fn issue_21_light_rgb_is_unit_luminance_warm_to_blue() {
        let warm = light_rgb(3000.0);
        let sun = light_rgb(SUN_CCT_K);
        let d65 = light_rgb(OVERCAST_CCT_K);
        let sky = light_rgb(SKY_CCT_K);
        for c in [warm, sun, d65, sky] {
            assert!((luminance(c) - 1.0).abs() < 1e-9, "{c:?}");
        }
        // Red over blue falls with the temperature; 6,500 K is near sRGB's D65 white.
        let rb = |c: [f64; 3]| c[0] / c[2];
        assert!(rb(warm) > 2.0 && rb(warm) > rb(sun) && rb(sun) > rb(d65) && rb(d65) > rb(sky));
        assert!(d65.iter().all(|c| (c - 1.0).abs() < 0.06), "{d65:?}");
        assert!(sky[2] > 1.2 && sky[0] < 0.85, "{sky:?}");
    }
}
