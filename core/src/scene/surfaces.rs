//! The arena's surfaces (`[ground] material`, `[walls] material`): the floors the Swarmies ran
//! on, as seeded procedural textures made at run time (nothing downloaded), and the walls'
//! finishes.
//!
//! A ground texture is one metre of floor (the ground model repeats its texture every metre),
//! 512 x 512 texels of 2 mm, tiling seamlessly; its structure is at the scales the 320 x 240
//! camera resolves between 0.2 and 1.4 m (a pixel covers 0.5 to 4 mm there): planks and grain,
//! pile, aggregate, blades, pebbles, and low-frequency mottling. Albedos are linear RGB.

use serde::{Deserialize, Serialize};

/// Texels a side of a generated ground texture (one metre).
pub const GROUND_TEXELS: u32 = 512;

/// The floor under the arena.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[cfg_attr(feature = "clap", derive(clap::ValueEnum))]
#[serde(rename_all = "kebab-case")]
pub enum GroundMaterial {
    /// Grey concrete, mean albedo 0.30: the assets' own `ground.png` (the default, as before).
    #[default]
    Concrete,
    /// A varnished maple gym or lab floor: 62.5 mm planks with grain, glossy.
    GymFloor,
    /// Grey-blue low-pile commercial carpet: fine pile, matte.
    Carpet,
    /// Dark asphalt with light aggregate.
    Asphalt,
    /// Green artificial turf: blades at texel scale.
    Turf,
    /// A red regolith (the Mars analogue): fines with pebbles.
    Regolith,
}

/// Every ground material, in the order the docs list them.
pub const GROUND_MATERIALS: [GroundMaterial; 6] = [
    GroundMaterial::Concrete,
    GroundMaterial::GymFloor,
    GroundMaterial::Carpet,
    GroundMaterial::Asphalt,
    GroundMaterial::Turf,
    GroundMaterial::Regolith,
];

impl GroundMaterial {
    /// The name scene files and configs use.
    pub fn name(self) -> &'static str {
        match self {
            GroundMaterial::Concrete => "concrete",
            GroundMaterial::GymFloor => "gym-floor",
            GroundMaterial::Carpet => "carpet",
            GroundMaterial::Asphalt => "asphalt",
            GroundMaterial::Turf => "turf",
            GroundMaterial::Regolith => "regolith",
        }
    }

    /// Mean linear albedo (R, G, B) the texture is made around: typical measured values
    /// (concrete 0.3, asphalt 0.05 to 0.1, dry red Mars-analogue soil 0.15 to 0.3 with red
    /// twice blue, maple under varnish 0.3 to 0.5, turf 0.05 to 0.15 in green).
    pub fn albedo(self) -> [f32; 3] {
        match self {
            GroundMaterial::Concrete => [0.30, 0.30, 0.30],
            GroundMaterial::GymFloor => [0.46, 0.31, 0.17],
            GroundMaterial::Carpet => [0.12, 0.13, 0.17],
            GroundMaterial::Asphalt => [0.08, 0.08, 0.08],
            GroundMaterial::Turf => [0.06, 0.15, 0.04],
            GroundMaterial::Regolith => [0.30, 0.15, 0.08],
        }
    }

    /// Perceptual roughness (glTF's): varnished wood is glossy, pile and fines are matte.
    pub fn roughness(self) -> f32 {
        match self {
            GroundMaterial::Concrete => 0.9,
            GroundMaterial::GymFloor => 0.3,
            GroundMaterial::Carpet => 1.0,
            GroundMaterial::Asphalt => 0.85,
            GroundMaterial::Turf => 0.75,
            GroundMaterial::Regolith => 0.95,
        }
    }

    /// The seeded texture: [`GROUND_TEXELS`] square, sRGB RGBA, row-major, tiling; `None` for
    /// concrete, whose texture is the assets' own.
    pub fn texture(self, seed: u64) -> Option<Vec<u8>> {
        let n = GROUND_TEXELS as usize;
        let s = (seed as u32) ^ ((seed >> 32) as u32).wrapping_mul(0x9E37_79B9);
        let texel: fn(f32, f32, u32) -> [f32; 3] = match self {
            GroundMaterial::Concrete => return None,
            GroundMaterial::GymFloor => gym_floor,
            GroundMaterial::Carpet => carpet,
            GroundMaterial::Asphalt => asphalt,
            GroundMaterial::Turf => turf,
            GroundMaterial::Regolith => regolith,
        };
        let albedo = self.albedo();
        let mut rgba = Vec::with_capacity(n * n * 4);
        for y in 0..n {
            for x in 0..n {
                let (u, v) = (x as f32 / n as f32, y as f32 / n as f32);
                let f = texel(u, v, s);
                for k in 0..3 {
                    rgba.push(srgb_code(albedo[k] * f[k]));
                }
                rgba.push(255);
            }
        }
        Some(rgba)
    }
}

/// The arena walls' finish.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[cfg_attr(feature = "clap", derive(clap::ValueEnum))]
#[serde(rename_all = "kebab-case")]
pub enum WallMaterial {
    /// Light grey paint, albedo 0.75 (the default, as before).
    #[default]
    Painted,
    /// Bare plywood boards.
    Plywood,
    /// Black plastic sheet, satin.
    BlackPlastic,
}

/// Every wall material.
pub const WALL_MATERIALS: [WallMaterial; 3] = [
    WallMaterial::Painted,
    WallMaterial::Plywood,
    WallMaterial::BlackPlastic,
];

impl WallMaterial {
    /// The name scene files and configs use.
    pub fn name(self) -> &'static str {
        match self {
            WallMaterial::Painted => "painted",
            WallMaterial::Plywood => "plywood",
            WallMaterial::BlackPlastic => "black-plastic",
        }
    }

    /// Linear albedo (R, G, B) and perceptual roughness. The wall model stretches one texture
    /// over each whole wall, so walls are uniform.
    pub fn finish(self) -> ([f32; 3], f32) {
        match self {
            WallMaterial::Painted => ([0.75, 0.75, 0.72], 0.7),
            WallMaterial::Plywood => ([0.50, 0.36, 0.22], 0.8),
            WallMaterial::BlackPlastic => ([0.04, 0.04, 0.045], 0.45),
        }
    }
}

/// The tags' print and laminate (`[tags]`): each tag face's toner and paper albedo and its
/// laminate's roughness, drawn for each object from these ranges (the same for the same seed).
/// The default is every tag alike: toner 0.04 (laser toner is not perfectly black), paper
/// 0.85, laminate roughness 0.35.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct TagPrint {
    /// The black cells' albedo range.
    pub ink: [f64; 2],
    /// The white cells' and margin's albedo range.
    pub paper: [f64; 2],
    /// The laminate's perceptual roughness range.
    pub roughness: [f64; 2],
    /// Seed of the draws.
    pub seed: u64,
}

impl Default for TagPrint {
    fn default() -> Self {
        TagPrint {
            ink: [TAG_INK_ALBEDO; 2],
            paper: [TAG_PAPER_ALBEDO; 2],
            roughness: [TAG_LAMINATE_ROUGHNESS; 2],
            seed: 0,
        }
    }
}

/// Toner's albedo on the default tags (the shaders' `TAG_BLACK`).
pub const TAG_INK_ALBEDO: f64 = 0.04;
/// Paper's albedo on the default tags (the shaders' `TAG_WHITE`).
pub const TAG_PAPER_ALBEDO: f64 = 0.85;
/// The default laminate's roughness (the tag material's in `assets/cube.gltf`).
pub const TAG_LAMINATE_ROUGHNESS: f64 = 0.35;

impl TagPrint {
    /// The ranges are each low <= high, toner below paper, all within 0..1 (roughness from
    /// 0.05): the key that is not, if any.
    pub fn bad_key(&self) -> Option<&'static str> {
        let ok = |r: [f64; 2], lo: f64| {
            r.iter().all(|v| v.is_finite() && (lo..=1.0).contains(v)) && r[0] <= r[1]
        };
        if !ok(self.ink, 0.0) {
            Some("ink")
        } else if !ok(self.paper, 0.0) || self.paper[0] <= self.ink[1] {
            Some("paper")
        } else if !ok(self.roughness, 0.05) {
            Some("roughness")
        } else {
            None
        }
    }

    /// [`TagPrint::bad_key`] as an error naming `prefix` and the key (`tags.ink`, ...), with
    /// the range given; `ctx` names the file.
    pub fn check(&self, ctx: &str, prefix: &str) -> crate::error::Result<()> {
        let Some(key) = self.bad_key() else {
            return Ok(());
        };
        let r = match key {
            "ink" => self.ink,
            "paper" => self.paper,
            _ => self.roughness,
        };
        Err(crate::error::Error::invalid(
            ctx,
            format!("{prefix}.{key}"),
            format!("[{}, {}]", r[0], r[1]),
            "use [low, high] within 0 to 1 (roughness from 0.05), the ink darker than the paper",
        ))
    }

    /// (toner, paper, roughness) of object `key` (a tag face's object: see the renderer).
    pub fn of(&self, key: u32) -> [f32; 3] {
        let s = (self.seed as u32) ^ ((self.seed >> 32) as u32).wrapping_mul(0x9E37_79B9);
        let draw = |r: [f64; 2], k: u32| {
            (r[0] + (r[1] - r[0]) * hash(key, k, s ^ 0x7a95_0000) as f64) as f32
        };
        [
            draw(self.ink, 1),
            draw(self.paper, 2),
            draw(self.roughness, 3),
        ]
    }
}

/// The linear mean (R, G, B) of an sRGB RGBA texture: what its albedo averages to.
pub fn texture_mean(rgba: &[u8]) -> [f64; 3] {
    let lin = |c: u8| {
        let s = c as f64 / 255.0;
        if s <= 0.04045 {
            s / 12.92
        } else {
            ((s + 0.055) / 1.055).powf(2.4)
        }
    };
    let n = (rgba.len() / 4).max(1) as f64;
    let mut m = [0.0; 3];
    for p in rgba.chunks(4) {
        for (mk, &c) in m.iter_mut().zip(p) {
            *mk += lin(c) / n;
        }
    }
    m
}

/// 8-bit sRGB code of a linear value.
fn srgb_code(linear: f32) -> u8 {
    let l = linear.clamp(0.0, 1.0);
    let s = if l <= 0.0031308 {
        12.92 * l
    } else {
        1.055 * l.powf(1.0 / 2.4) - 0.055
    };
    (s * 255.0).round() as u8
}

/// A hash of a lattice point and a seed, in 0..1.
fn hash(i: u32, j: u32, seed: u32) -> f32 {
    let mut h =
        i.wrapping_mul(374761393) ^ j.wrapping_mul(668265263) ^ seed.wrapping_mul(2246822519);
    h = (h ^ (h >> 13)).wrapping_mul(1274126177);
    ((h ^ (h >> 16)) & 0xffff) as f32 / 65535.0
}

/// Deterministic value noise in 0..1, tiling with period `period` cells (`x`, `y` in cells).
/// The same function made the assets' textures (`make_assets`).
pub fn value_noise(x: f32, y: f32, period: u32, seed: u32) -> f32 {
    let cell = |i: i32, j: i32| {
        hash(
            i.rem_euclid(period as i32) as u32,
            j.rem_euclid(period as i32) as u32,
            seed,
        )
    };
    let (i, j) = (x.floor() as i32, y.floor() as i32);
    let (fx, fy) = (x - x.floor(), y - y.floor());
    let s = |t: f32| t * t * (3.0 - 2.0 * t);
    let (sx, sy) = (s(fx), s(fy));
    let a = cell(i, j) + (cell(i + 1, j) - cell(i, j)) * sx;
    let b = cell(i, j + 1) + (cell(i + 1, j + 1) - cell(i, j + 1)) * sx;
    a + (b - a) * sy
}

/// Octaves of value noise over the unit tile, from `period` cells a metre up, centred on 0
/// (about -0.5 to 0.5).
fn fractal(u: f32, v: f32, period: u32, octaves: u32, seed: u32) -> f32 {
    let (mut sum, mut amp, mut p, mut norm) = (0.0, 1.0, period, 0.0);
    for o in 0..octaves {
        sum += amp * (value_noise(u * p as f32, v * p as f32, p, seed.wrapping_add(o)) - 0.5);
        norm += amp;
        amp *= 0.5;
        p *= 2;
    }
    sum / norm
}

/// One texel's own random value in 0..1 (texel-scale grain), tiling with the texture.
fn grain(u: f32, v: f32, seed: u32) -> f32 {
    let n = GROUND_TEXELS as f32;
    hash((u * n) as u32, (v * n) as u32, seed ^ 0x5bd1_e995)
}

fn grey(f: f32) -> [f32; 3] {
    [f, f, f]
}

/// Maple planks 62.5 mm wide along u, each its own shade, with long grain, staggered end
/// joints and dark seams.
fn gym_floor(u: f32, v: f32, seed: u32) -> [f32; 3] {
    const PLANKS: u32 = 16;
    let row = ((v * PLANKS as f32) as u32).min(PLANKS - 1);
    let across = v * PLANKS as f32 - row as f32;
    // Each row's boards are 0.5 m long, starting at a seeded offset.
    let offset = hash(row, 7, seed);
    let along = (u * 2.0 + offset).fract();
    let board = ((u * 2.0 + offset) as u32) % 2;
    let shade = 0.82 + 0.36 * hash(row, board, seed ^ 0x1234);
    // Grain: stretched along the plank (periods 4 and 256 a metre).
    let g = value_noise(u * 4.0, v * 256.0, 256, seed ^ 0x77) - 0.5;
    let fine = value_noise(u * 16.0, v * 512.0, 512, seed ^ 0x78) - 0.5;
    let seam = !(0.03..=0.97).contains(&across) || !(0.004..=0.996).contains(&along);
    let f = if seam {
        0.35
    } else {
        shade * (1.0 + 0.25 * g + 0.12 * fine)
    };
    // Maple darkens to amber with its grain.
    [f, f * (1.0 - 0.05 * g), f * (1.0 - 0.12 * g)]
}

/// Pile: every texel its own shade, in loops of about 4 mm, over a mottle.
fn carpet(u: f32, v: f32, seed: u32) -> [f32; 3] {
    let pile = grain(u, v, seed) - 0.5;
    let loops = value_noise(u * 256.0, v * 256.0, 256, seed ^ 0x44) - 0.5;
    let mottle = fractal(u, v, 16, 3, seed);
    grey(1.0 + 0.45 * pile + 0.6 * loops + 0.25 * mottle)
}

/// Dark binder with light stones of 2 to 8 mm and patches.
fn asphalt(u: f32, v: f32, seed: u32) -> [f32; 3] {
    let patches = fractal(u, v, 8, 3, seed);
    let stones = value_noise(u * 170.0, v * 170.0, 170, seed ^ 0xa5);
    let f = if stones > 0.78 {
        2.6 + 2.0 * (stones - 0.78)
    } else if stones < 0.12 {
        0.55
    } else {
        1.0 + 0.25 * (grain(u, v, seed) - 0.5)
    };
    grey(f * (1.0 + 0.4 * patches))
}

/// Blades at texel scale, light tips and dark thatch, over a mottle; green.
fn turf(u: f32, v: f32, seed: u32) -> [f32; 3] {
    let blade = grain(u, v, seed);
    let tufts = value_noise(u * 100.0, v * 100.0, 100, seed ^ 0x33) - 0.5;
    let mottle = fractal(u, v, 8, 2, seed ^ 0x34);
    let f = (0.55 + 0.9 * blade) * (1.0 + 0.5 * tufts + 0.3 * mottle);
    // Tips are yellower, thatch browner.
    [f * (0.9 + 0.3 * blade), f, f * (0.8 + 0.2 * blade)]
}

/// Red fines over several scales, with pebbles of 4 to 16 mm, some darker basalt, some paler.
fn regolith(u: f32, v: f32, seed: u32) -> [f32; 3] {
    let fines = fractal(u, v, 4, 6, seed);
    let pebbles = value_noise(u * 90.0, v * 90.0, 90, seed ^ 0x91);
    let kind = value_noise(u * 90.0, v * 90.0, 90, seed ^ 0x92);
    let base = 1.0 + 0.6 * fines + 0.15 * (grain(u, v, seed) - 0.5);
    if pebbles > 0.8 {
        if kind > 0.5 {
            [0.45, 0.7, 1.0] // basalt: dark, less red
        } else {
            [1.4, 1.45, 1.5] // pale rock
        }
    } else {
        [base, base * (1.0 - 0.1 * fines), base * (1.0 - 0.2 * fines)]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn textures_keep_their_albedo_colour_and_seed() {
        for g in GROUND_MATERIALS {
            let Some(t) = g.texture(7) else {
                assert_eq!(g, GroundMaterial::Concrete);
                continue;
            };
            assert_eq!(t.len(), (GROUND_TEXELS * GROUND_TEXELS * 4) as usize);
            assert_eq!(g.texture(7), Some(t.clone()), "{g:?}: not deterministic");
            assert_ne!(
                g.texture(8),
                Some(t.clone()),
                "{g:?}: the seed changes nothing"
            );
            let m = texture_mean(&t);
            let a = g.albedo();
            for k in 0..3 {
                let r = m[k] / a[k] as f64;
                assert!(
                    (0.8..1.25).contains(&r),
                    "{g:?} channel {k}: mean {} against {}",
                    m[k],
                    a[k]
                );
            }
        }
        // Colour where it should be.
        let m = |g: GroundMaterial| texture_mean(&g.texture(1).unwrap());
        let (turf, red, wood) = (
            m(GroundMaterial::Turf),
            m(GroundMaterial::Regolith),
            m(GroundMaterial::GymFloor),
        );
        assert!(
            turf[1] > 2.0 * turf[0] && turf[1] > 2.0 * turf[2],
            "{turf:?}"
        );
        assert!(red[0] > 1.6 * red[1] && red[1] > 1.4 * red[2], "{red:?}");
        assert!(wood[0] > wood[1] && wood[1] > wood[2], "{wood:?}");
    }

    #[test]
    fn textures_tile_and_vary_at_the_cameras_scales() {
        let n = GROUND_TEXELS as usize;
        for g in GROUND_MATERIALS {
            let Some(t) = g.texture(3) else { continue };
            let at = |x: usize, y: usize| t[(y * n + x) * 4 + 1] as f64;
            // Across the tile's seam the texels differ no more than between neighbours inside
            // it: the mean absolute step, over every row, at the seam and at the middle.
            let step = |x0: usize, x1: usize| {
                (0..n).map(|y| (at(x0, y) - at(x1, y)).abs()).sum::<f64>() / n as f64
            };
            let (seam, inside) = (step(n - 1, 0), step(n / 2 - 1, n / 2));
            assert!(
                seam < 2.0 * inside + 4.0,
                "{g:?}: seam {seam}, inside {inside}"
            );
            // Variation a camera pixel sees: the spread of 4 mm (2 x 2 texel) means.
            let cells: Vec<f64> = (0..n / 2)
                .flat_map(|j| (0..n / 2).map(move |i| (i, j)))
                .map(|(i, j)| {
                    (at(2 * i, 2 * j)
                        + at(2 * i + 1, 2 * j)
                        + at(2 * i, 2 * j + 1)
                        + at(2 * i + 1, 2 * j + 1))
                        / 4.0
                })
                .collect();
            let mu = cells.iter().sum::<f64>() / cells.len() as f64;
            let sd =
                (cells.iter().map(|c| (c - mu).powi(2)).sum::<f64>() / cells.len() as f64).sqrt();
            assert!(sd > 0.05 * mu, "{g:?}: 4 mm cells vary {sd} around {mu}");
        }
    }

    #[test]
    fn tag_print_draws_within_its_ranges() {
        assert_eq!(TagPrint::default().of(3), [0.04, 0.85, 0.35]);
        let p = TagPrint {
            ink: [0.02, 0.08],
            paper: [0.75, 0.9],
            roughness: [0.2, 0.5],
            seed: 9,
        };
        assert!(p.bad_key().is_none());
        let draws: Vec<[f32; 3]> = (0..200).map(|k| p.of(k)).collect();
        for d in &draws {
            assert!(
                (0.02..=0.08).contains(&d[0])
                    && (0.75..=0.9).contains(&d[1])
                    && (0.2..=0.5).contains(&d[2]),
                "{d:?}"
            );
        }
        let spread = draws.iter().map(|d| d[0]).fold(0.0f32, f32::max)
            - draws.iter().map(|d| d[0]).fold(1.0f32, f32::min);
        assert!(spread > 0.05, "{spread}");
        assert_eq!(p.of(5), p.of(5));
        assert_ne!(p.of(5), TagPrint { seed: 10, ..p }.of(5));
        assert_eq!(
            TagPrint {
                ink: [0.5, 0.9],
                ..p
            }
            .bad_key(),
            Some("paper")
        );
        assert_eq!(
            TagPrint {
                roughness: [0.0, 0.5],
                ..p
            }
            .bad_key(),
            Some("roughness")
        );
    }

    #[test]
    fn names_are_the_files() {
        for g in GROUND_MATERIALS {
            let v: GroundMaterial = serde_json::from_value(serde_json::json!(g.name())).unwrap();
            assert_eq!(v, g);
        }
        for w in WALL_MATERIALS {
            let v: WallMaterial = serde_json::from_value(serde_json::json!(w.name())).unwrap();
            assert_eq!(v, w);
        }
    }
}
