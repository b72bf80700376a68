//! The scene: arena walls, home plate, resource cubes and the sun, from a TOML file into plain
//! data, validated once; the built-in default arena; the tag faces every object carries.

use std::path::Path;

use glam::{DVec2, DVec3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use crate::colour::{CCT_RANGE_K, INDOOR_CCT_K, SKY_CCT_K, SUN_CCT_K};
use crate::error::{Error, Result};
use crate::tag36h11;

/// Resource cube edge: Swarmathon base code and rules (0.05 m cube).
pub const CUBE_SIZE_M: f64 = 0.05;
/// Side of the tag's black square, the detector's `size: 0.038` in the base code.
pub const TAG_SIZE_M: f64 = 0.038;
/// Side of the whole tag image with its white ring: 10 cells where the black square is 8.
pub const TAG_TOTAL_M: f64 =
    TAG_SIZE_M * tag36h11::TOTAL_WIDTH as f64 / tag36h11::WIDTH_AT_BORDER as f64;
/// Tag id on every face of a resource cube: base code.
pub const RESOURCE_TAG_ID: u32 = 0;
/// Tag id around the home plate ("collection zone"): base code.
pub const HOME_TAG_ID: u32 = 256;
/// Home plate side: 1.016 m (40 in), the rules' "1 m x 1 m" collection zone.
pub const HOME_SIZE_M: f64 = 1.016;
/// Height of the home plate's top above the ground (a thin printed mat).
pub const HOME_THICKNESS_M: f64 = 0.002;
/// Home tags along each side of the plate, centred, one every [`HOME_TAG_SPACING_M`].
pub const HOME_TAGS_PER_SIDE: usize = 7;
/// Spacing of the home tags: an eighth of the plate's side.
pub const HOME_TAG_SPACING_M: f64 = HOME_SIZE_M / 8.0;
/// Distance from the plate's edge to the home tags' centres: half a tag image plus 1 cm.
pub const HOME_TAG_INSET_M: f64 = TAG_TOTAL_M / 2.0 + 0.01;
/// Wall height: competition rules (0.33 m).
pub const WALL_HEIGHT_M: f64 = 0.33;
/// Wall thickness: competition rules (0.05 m).
pub const WALL_THICKNESS_M: f64 = 0.05;
/// Preliminary round arena side: competition rules (15 m, 3 rovers).
pub const PRELIMINARY_ARENA_M: f64 = 15.0;
/// Rovers start this far from the centre, facing it: base code / official simulator.
pub const ROVER_START_RADIUS_M: f64 = 1.308;
/// Clustered layouts put cubes on this grid: the official simulator's arena generator.
pub const CLUSTER_GRID_M: f64 = 0.1;
/// Clearance between a 64-cube pile and anything else: the official generator.
pub const PILE64_CLEARANCE_M: f64 = 0.8;
/// Clearance from the home plate: the official generator.
pub const HOME_CLEARANCE_M: f64 = 0.5;
/// Clearance from the walls: the official generator and later rules.
pub const WALL_CLEARANCE_M: f64 = 0.5;
/// Clearance from a rover's start: the official generator.
pub const ROVER_CLEARANCE_M: f64 = 0.4;
/// Half the rover's body diagonal (0.26 x 0.205 m collision box): `shared/REFERENCE.md`.
pub const ROVER_RADIUS_M: f64 = 0.166;
/// Seed of the built-in default arena's cube layout.
pub const DEFAULT_LAYOUT_SEED: u64 = 2017;
/// Direct midday sun on the ground, lux: `shared/REFERENCE.md` ("on the order of 100,000").
pub const SUN_ILLUMINANCE_LUX: f64 = 100_000.0;
/// Diffuse illuminance from a clear sky beside the sun, lux (CIE clear sky at middle sun
/// elevations: 10-20 klx).
pub const SKY_ILLUMINANCE_LUX: f64 = 15_000.0;
/// Indoor diffuse overhead lighting, lux: `shared/REFERENCE.md` ("a few hundred").
pub const INDOOR_ILLUMINANCE_LUX: f64 = 300.0;
/// A dull overcast day's diffuse illuminance, lux (CIE overcast sky: about 1,000 to 10,000;
/// the bright end, a thin overcast).
pub const OVERCAST_ILLUMINANCE_LUX: f64 = 10_000.0;
/// The midday sun's elevation for the `midday-sun` preset: Kennedy Space Center (28.5 deg N)
/// at noon in April, when the Swarmathon finals ran, 90 - 28.5 + about 10 deg of declination.
pub const MIDDAY_SUN_ELEVATION_DEG: f64 = 71.0;
/// The `midday-sun` preset's azimuth: due south, compass-style from +x towards +y with +x east
/// and +y north.
pub const MIDDAY_SUN_AZIMUTH_DEG: f64 = 270.0;

// ---------------------------------------------------------------------------------------------
// The file.

/// `[arena]`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ArenaFile {
    /// Inside side of the square arena; 0 for no walls.
    pub size_m: f64,
    /// Wall height.
    #[serde(
        default = "default_wall_height",
        skip_serializing_if = "is_default_wall_height"
    )]
    pub wall_height_m: f64,
}

fn default_wall_height() -> f64 {
    WALL_HEIGHT_M
}
fn is_default_wall_height(v: &f64) -> bool {
    *v == WALL_HEIGHT_M
}

/// `[home]`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct HomeFile {
    /// Centre of the plate on the ground.
    pub center_m: [f64; 2],
    /// The plate's tags: `ring` (default) or `collection-disk`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub tags: Option<HomeTags>,
}

/// How the home plate's id-256 tags are laid out.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[cfg_attr(feature = "clap", derive(clap::ValueEnum))]
#[serde(rename_all = "kebab-case")]
pub enum HomeTags {
    /// One ring of [`HOME_TAGS_PER_SIDE`] a side (28), inset from the edge.
    #[default]
    Ring,
    /// The official simulator's collection disk (`simulation/models/collection_disk`): a
    /// [`DISK_GRID`] x [`DISK_GRID`] grid over the plate, its border [`DISK_BORDER`] tags deep
    /// (192 tags), which the base code's drop-off thresholds were tuned on.
    CollectionDisk,
}

/// The collection disk's grid: 19 x 19 cells over the plate's 1.016 m (0.0535 m a cell, each
/// holding one 0.0475 m tag image).
pub const DISK_GRID: usize = 19;
/// The collection disk's border of tags, cells deep.
pub const DISK_BORDER: usize = 3;

/// One `[[cube]]`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CubeFile {
    /// Centre of the cube's footprint.
    pub position_m: [f64; 2],
    /// Rotation about the vertical, counter-clockwise.
    #[serde(default, skip_serializing_if = "is_zero")]
    pub yaw_deg: f64,
    /// The tag on its faces (default 0, the resource tag).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub tag_id: Option<u32>,
}

fn is_zero(v: &f64) -> bool {
    *v == 0.0
}

/// `[sun]`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SunFile {
    /// Height above the horizon; below 0 is night (no sun).
    pub elevation_deg: f64,
    /// Compass-style, from +x towards +y.
    pub azimuth_deg: f64,
    /// Illuminance on a surface facing the sun (default 100,000 lux).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub illuminance_lux: Option<f64>,
    /// Its light's correlated colour temperature (default 5,500 K).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub colour_temperature_k: Option<f64>,
}

/// `[ambient]`: the diffuse light from above (the sky outdoors, the ceiling indoors).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AmbientFile {
    /// Illuminance on a horizontal surface from the diffuse light alone.
    pub illuminance_lux: f64,
    /// Its correlated colour temperature (default: a blue sky's 12,000 K with a `[sun]`,
    /// indoor light's 4,000 K without).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub colour_temperature_k: Option<f64>,
}

/// A scene file as written: every key optional except where noted.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SceneFile {
    /// Walls; omitted means none.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub arena: Option<ArenaFile>,
    /// Home plate; omitted means none.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub home: Option<HomeFile>,
    /// Sun; omitted means indoors.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub sun: Option<SunFile>,
    /// Diffuse light; omitted means the sky's or the ceiling's default.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub ambient: Option<AmbientFile>,
    /// Resource cubes.
    #[serde(default, rename = "cube", skip_serializing_if = "Vec::is_empty")]
    pub cubes: Vec<CubeFile>,
    /// Other rovers standing in the arena.
    #[serde(default, rename = "rover", skip_serializing_if = "Vec::is_empty")]
    pub rovers: Vec<RoverFile>,
    /// The floor's material; omitted means concrete.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub ground: Option<GroundFile>,
    /// The walls' finish; omitted means painted.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub walls: Option<WallsFile>,
    /// The tags' print and laminate; omitted means every tag alike.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub tags: Option<TagPrint>,
}

/// `[ground]`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GroundFile {
    /// `concrete`, `gym-floor`, `carpet`, `asphalt`, `turf`, `regolith`.
    pub material: GroundMaterial,
    /// Seed of its procedural texture.
    #[serde(default)]
    pub seed: u64,
}

/// `[walls]`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct WallsFile {
    /// `painted`, `plywood`, `black-plastic`.
    pub material: WallMaterial,
}

/// One `[[rover]]`: another Swarmie.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RoverFile {
    /// Its base link on the ground (the body's centre between the wheels).
    pub position_m: [f64; 2],
    /// Heading, counter-clockwise from +x.
    #[serde(default, skip_serializing_if = "is_zero")]
    pub heading_deg: f64,
}

// ---------------------------------------------------------------------------------------------
// The validated scene.

/// Square walls centred on the origin.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Arena {
    /// Inside side.
    pub size_m: f64,
    /// Wall height.
    pub wall_height_m: f64,
}

/// A resource cube.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Cube {
    /// Footprint centre.
    pub position_m: DVec2,
    /// Rotation about z.
    pub yaw_rad: f64,
    /// Tag on all six faces.
    pub tag_id: u32,
}

/// The sun as a directional light.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Sun {
    /// Above the horizon.
    pub elevation_rad: f64,
    /// From +x towards +y.
    pub azimuth_rad: f64,
    /// On a surface facing the sun.
    pub illuminance_lux: f64,
    /// Its light's correlated colour temperature.
    pub colour_temperature_k: f64,
}

impl Sun {
    /// Unit vector from the ground towards the sun.
    pub fn direction(&self) -> DVec3 {
        let (se, ce) = self.elevation_rad.sin_cos();
        let (sa, ca) = self.azimuth_rad.sin_cos();
        DVec3::new(ce * ca, ce * sa, se)
    }
}

/// A validated scene, ready to render.
#[derive(Clone, Debug, PartialEq)]
pub struct Scene {
    /// Walls, if any.
    pub arena: Option<Arena>,
    /// Home plate centre, if any.
    pub home_m: Option<DVec2>,
    /// How its tags are laid out.
    pub home_tags: HomeTags,
    /// Resource cubes.
    pub cubes: Vec<Cube>,
    /// Other rovers.
    pub rovers: Vec<Rover>,
    /// The floor's material and the seed of its texture.
    pub ground: (GroundMaterial, u64),
    /// The walls' finish.
    pub walls: WallMaterial,
    /// The tags' print and laminate.
    pub tags: TagPrint,
    /// The sun, if it is up.
    pub sun: Option<Sun>,
    /// Diffuse illuminance from above on a horizontal surface.
    pub ambient_lux: f64,
    /// The diffuse light's correlated colour temperature.
    pub ambient_cct_k: f64,
}

fn finite(ctx: &str, key: &str, v: f64) -> Result<f64> {
    if v.is_finite() {
        Ok(v)
    } else {
        Err(Error::invalid(ctx, key, v, "use a finite number"))
    }
}

/// A light's colour temperature, `default` where not given; refused outside
/// [`CCT_RANGE_K`].
pub(crate) fn colour_temperature(
    ctx: &str,
    key: &str,
    v: Option<f64>,
    default: f64,
) -> Result<f64> {
    let v = v.unwrap_or(default);
    let [lo, hi] = CCT_RANGE_K;
    if !(lo..=hi).contains(&v) {
        return Err(Error::invalid(
            ctx,
            key,
            v,
            format!("use a colour temperature from {lo} to {hi} K"),
        ));
    }
    Ok(v)
}

impl SceneFile {
    /// Parses TOML text; `path` names it in messages.
    pub fn from_toml(text: &str, path: &Path) -> Result<Self> {
        crate::error::parse_toml(text, path)
    }

    /// As TOML text.
    pub fn to_toml(&self) -> String {
        // Plain tables of numbers always serialise.
        toml::to_string(self).unwrap_or_default()
    }

    /// The cubes, each checked: inside the walls (`half_inside`), a known tag id.
    fn validated_cubes(&self, ctx: &str, half_inside: Option<f64>) -> Result<Vec<Cube>> {
        let mut cubes = Vec::with_capacity(self.cubes.len());
        for (i, c) in self.cubes.iter().enumerate() {
            let key = format!("cube[{i}].position_m");
            let p = DVec2::new(
                finite(ctx, &key, c.position_m[0])?,
                finite(ctx, &key, c.position_m[1])?,
            );
            if let Some(half) = half_inside {
                if p.abs().max_element() + CUBE_SIZE_M / 2.0 > half {
                    return Err(Error::invalid(
                        ctx,
                        key,
                        format!("{:?}", c.position_m),
                        format!("the cube must lie inside the {} m arena", 2.0 * half),
                    ));
                }
            }
            let yaw = finite(ctx, &format!("cube[{i}].yaw_deg"), c.yaw_deg)?;
            let tag_id = c.tag_id.unwrap_or(RESOURCE_TAG_ID);
            if tag_id >= tag36h11::NCODES {
                return Err(Error::invalid(
                    ctx,
                    format!("cube[{i}].tag_id"),
                    tag_id,
                    "tag36h11 ids run from 0 to 586",
                ));
            }
            cubes.push(Cube {
                position_m: p,
                yaw_rad: yaw.to_radians(),
                tag_id,
            });
        }
        Ok(cubes)
    }

    /// The other rovers, each checked: finite, inside the walls, off the cubes and apart.
    fn validated_rovers(
        &self,
        ctx: &str,
        cubes: &[Cube],
        half_inside: Option<f64>,
    ) -> Result<Vec<Rover>> {
        let mut rovers = Vec::with_capacity(self.rovers.len());
        for (i, r) in self.rovers.iter().enumerate() {
            let key = format!("rover[{i}].position_m");
            rovers.push(Rover {
                position_m: DVec2::new(
                    finite(ctx, &key, r.position_m[0])?,
                    finite(ctx, &key, r.position_m[1])?,
                ),
                heading_rad: finite(ctx, &format!("rover[{i}].heading_deg"), r.heading_deg)?
                    .to_radians(),
            });
        }
        rover::check(ctx, &rovers, cubes, half_inside)?;
        Ok(rovers)
    }

    /// The tags' print and laminate, checked.
    fn validated_tags(&self, ctx: &str) -> Result<TagPrint> {
        let tags = self.tags.unwrap_or_default();
        tags.check(ctx, "tags")?;
        Ok(tags)
    }

    /// Validates into a [`Scene`]; `ctx` names the file in messages.
    pub fn validate(&self, ctx: &str) -> Result<Scene> {
        let arena = match &self.arena {
            Some(a) => {
                let size = finite(ctx, "arena.size_m", a.size_m)?;
                if size < 0.0 || (size > 0.0 && size < 1.0) || size > 200.0 {
                    return Err(Error::invalid(
                        ctx,
                        "arena.size_m",
                        size,
                        "use 0 for no walls, or 1 to 200 metres",
                    ));
                }
                let h = finite(ctx, "arena.wall_height_m", a.wall_height_m)?;
                if !(h > 0.0 && h <= 5.0) {
                    return Err(Error::invalid(
                        ctx,
                        "arena.wall_height_m",
                        h,
                        "use a height above 0 and at most 5 metres",
                    ));
                }
                (size > 0.0).then_some(Arena {
                    size_m: size,
                    wall_height_m: h,
                })
            }
            None => None,
        };
        let half_inside = arena.map(|a| a.size_m / 2.0);
        let home_m = match &self.home {
            Some(h) => {
                let c = DVec2::new(
                    finite(ctx, "home.center_m", h.center_m[0])?,
                    finite(ctx, "home.center_m", h.center_m[1])?,
                );
                if let Some(half) = half_inside {
                    if c.abs().max_element() + HOME_SIZE_M / 2.0 > half {
                        return Err(Error::invalid(
                            ctx,
                            "home.center_m",
                            format!("{:?}", h.center_m),
                            format!(
                                "the 1.016 m plate must lie inside the {} m arena",
                                2.0 * half
                            ),
                        ));
                    }
                }
                Some(c)
            }
            None => None,
        };
        let cubes = self.validated_cubes(ctx, half_inside)?;
        check_overlaps(ctx, &cubes)?;
        let rovers = self.validated_rovers(ctx, &cubes, half_inside)?;
        let tags = self.validated_tags(ctx)?;
        let sun = match &self.sun {
            Some(s) => {
                let el = finite(ctx, "sun.elevation_deg", s.elevation_deg)?;
                if !(-90.0..=90.0).contains(&el) {
                    return Err(Error::invalid(
                        ctx,
                        "sun.elevation_deg",
                        el,
                        "use -90 to 90 degrees (below 0 is night)",
                    ));
                }
                let az = finite(ctx, "sun.azimuth_deg", s.azimuth_deg)?;
                let lux = finite(
                    ctx,
                    "sun.illuminance_lux",
                    s.illuminance_lux.unwrap_or(SUN_ILLUMINANCE_LUX),
                )?;
                if lux < 0.0 {
                    return Err(Error::invalid(
                        ctx,
                        "sun.illuminance_lux",
                        lux,
                        "illuminance cannot be negative",
                    ));
                }
                let cct = colour_temperature(
                    ctx,
                    "sun.colour_temperature_k",
                    s.colour_temperature_k,
                    SUN_CCT_K,
                )?;
                (el > 0.0).then_some(Sun {
                    elevation_rad: el.to_radians(),
                    azimuth_rad: az.to_radians(),
                    illuminance_lux: lux,
                    colour_temperature_k: cct,
                })
            }
            None => None,
        };
        let ambient_lux = match &self.ambient {
            Some(a) => {
                let v = finite(ctx, "ambient.illuminance_lux", a.illuminance_lux)?;
                if v < 0.0 {
                    return Err(Error::invalid(
                        ctx,
                        "ambient.illuminance_lux",
                        v,
                        "illuminance cannot be negative",
                    ));
                }
                v
            }
            None if self.sun.is_some() => SKY_ILLUMINANCE_LUX,
            None => INDOOR_ILLUMINANCE_LUX,
        };
        let ambient_cct_k = colour_temperature(
            ctx,
            "ambient.colour_temperature_k",
            self.ambient.as_ref().and_then(|a| a.colour_temperature_k),
            if self.sun.is_some() {
                SKY_CCT_K
            } else {
                INDOOR_CCT_K
            },
        )?;
        Ok(Scene {
            arena,
            home_m,
            home_tags: self.home.as_ref().and_then(|h| h.tags).unwrap_or_default(),
            cubes,
            rovers,
            ground: self
                .ground
                .as_ref()
                .map_or((GroundMaterial::Concrete, 0), |g| (g.material, g.seed)),
            walls: self
                .walls
                .as_ref()
                .map_or(WallMaterial::Painted, |w| w.material),
            tags,
            sun,
            ambient_lux,
            ambient_cct_k,
        })
    }
}

/// Cubes closer than a cube's width would interpenetrate: refuse them.
fn check_overlaps(ctx: &str, cubes: &[Cube]) -> Result<()> {
    // Sort by x and sweep, so that 256 cubes cost nothing.
    let mut order: Vec<usize> = (0..cubes.len()).collect();
    order.sort_by(|&a, &b| cubes[a].position_m.x.total_cmp(&cubes[b].position_m.x));
    // Two cubes of any yaw whose centres are at least a diagonal apart cannot touch; closer
    // than a side, they always do. In between, they are allowed (a cluster on a 0.1 m grid never
    // comes near).
    let min = CUBE_SIZE_M * 0.999;
    for (n, &i) in order.iter().enumerate() {
        for &j in &order[n + 1..] {
            if cubes[j].position_m.x - cubes[i].position_m.x >= min {
                break;
            }
            if cubes[i].position_m.distance(cubes[j].position_m) < min {
                let (a, b) = (i.min(j), i.max(j));
                return Err(Error::invalid(
                    ctx,
                    format!("cube[{b}].position_m"),
                    format!("{:?}", cubes[b].position_m.to_array()),
                    format!("it overlaps cube[{a}]; keep centres at least 0.05 m apart"),
                ));
            }
        }
    }
    Ok(())
}

impl Scene {
    /// Reads and validates a scene file.
    pub fn from_file(path: &Path) -> Result<Self> {
        let text = std::fs::read_to_string(path).map_err(|reason| Error::Io {
            path: path.to_path_buf(),
            reason,
        })?;
        SceneFile::from_toml(&text, path)?.validate(&path.display().to_string())
    }

    /// The built-in default arena (see [`default_scene_file`]).
    pub fn default_arena() -> Self {
        // The built-in file is valid by construction (tested).
        default_scene_file()
            .validate("built-in default scene")
            .unwrap_or_else(|e| unreachable!("{e}"))
    }

    /// The sky or ceiling light on a horizontal surface plus the sun's, lux.
    pub fn horizontal_illuminance_lux(&self) -> f64 {
        self.ambient_lux
            + self
                .sun
                .map(|s| s.illuminance_lux * s.elevation_rad.sin())
                .unwrap_or(0.0)
    }
}

/// The built-in default arena: the preliminary 15 m arena with 0.33 m walls, the home plate at
/// the centre, 256 cubes in the official four-pile clustered layout (seed
/// [`DEFAULT_LAYOUT_SEED`]), and the sun at 45 deg elevation from azimuth 135 deg.
pub fn default_scene_file() -> SceneFile {
    let mut rng = ChaCha8Rng::seed_from_u64(DEFAULT_LAYOUT_SEED);
    let cubes = clustered_layout(&mut rng, PRELIMINARY_ARENA_M, 256)
        .into_iter()
        .map(|p| CubeFile {
            // Round to the millimetre so that the printed file reads cleanly.
            position_m: [
                (p.x * 1000.0).round() / 1000.0,
                (p.y * 1000.0).round() / 1000.0,
            ],
            yaw_deg: 0.0,
            tag_id: None,
        })
        .collect();
    SceneFile {
        arena: Some(ArenaFile {
            size_m: PRELIMINARY_ARENA_M,
            wall_height_m: WALL_HEIGHT_M,
        }),
        home: Some(HomeFile {
            tags: None,
            center_m: [0.0, 0.0],
        }),
        sun: Some(SunFile {
            elevation_deg: 45.0,
            azimuth_deg: 135.0,
            illuminance_lux: None,
            colour_temperature_k: None,
        }),
        ambient: None,
        cubes,
        rovers: Vec::new(),
        ground: None,
        walls: None,
        tags: None,
    }
}

/// Start poses of `n` rovers: evenly round a circle of [`ROVER_START_RADIUS_M`], facing the
/// centre, the first on +x.
pub fn rover_start_poses(n: usize) -> Vec<crate::frames::Pose2> {
    (0..n)
        .map(|i| {
            let a = std::f64::consts::TAU * i as f64 / n as f64;
            crate::frames::Pose2 {
                x_m: ROVER_START_RADIUS_M * a.cos(),
                y_m: ROVER_START_RADIUS_M * a.sin(),
                heading_rad: a + std::f64::consts::PI,
            }
        })
        .collect()
}

/// Pile shape (columns, rows) for a clustered layout of `count` cubes in four piles, as the
/// official arena generator builds it; `None` for a count it does not offer.
pub fn cluster_shape(count: usize) -> Option<(usize, usize)> {
    match count {
        256 => Some((8, 8)),
        128 => Some((8, 4)),
        64 => Some((4, 4)),
        32 => Some((4, 2)),
        16 => Some((2, 2)),
        _ => None,
    }
}

/// Cube positions for the official clustered layout: four piles on a 0.1 m grid, each placed
/// uniformly at random inside the arena where it keeps its clearances from the walls, the
/// home plate, the rovers' start poses and the other piles.
pub fn clustered_layout(rng: &mut impl Rng, arena_m: f64, count: usize) -> Vec<DVec2> {
    let (cols, rows) = cluster_shape(count).unwrap_or((8, 8));
    let half_extent = DVec2::new(
        (cols as f64 - 1.0) * CLUSTER_GRID_M + CUBE_SIZE_M,
        (rows as f64 - 1.0) * CLUSTER_GRID_M + CUBE_SIZE_M,
    ) / 2.0;
    let pile_radius = half_extent.length();
    let home_radius = HOME_SIZE_M / std::f64::consts::SQRT_2;
    let limit = arena_m / 2.0 - WALL_CLEARANCE_M - half_extent.max_element();
    let starts = rover_start_poses(3);
    let mut centres: Vec<DVec2> = Vec::new();
    let mut tries = 0;
    while centres.len() < 4 && tries < 100_000 {
        tries += 1;
        let c = DVec2::new(
            rng.random_range(-limit..limit),
            rng.random_range(-limit..limit),
        );
        let clear_home = c.length() >= pile_radius + home_radius + HOME_CLEARANCE_M;
        let clear_rovers = starts
            .iter()
            .all(|s| c.distance(s.position()) >= pile_radius + ROVER_RADIUS_M + ROVER_CLEARANCE_M);
        let clear_piles = centres
            .iter()
            .all(|o| c.distance(*o) >= 2.0 * pile_radius + PILE64_CLEARANCE_M);
        if clear_home && clear_rovers && clear_piles {
            // Snap to the grid so that every cube sits on it.
            centres.push((c / CLUSTER_GRID_M).round() * CLUSTER_GRID_M);
        }
    }
    let mut out = Vec::with_capacity(count);
    for c in centres {
        for j in 0..rows {
            for i in 0..cols {
                out.push(
                    c + DVec2::new(
                        (i as f64 - (cols as f64 - 1.0) / 2.0) * CLUSTER_GRID_M,
                        (j as f64 - (rows as f64 - 1.0) / 2.0) * CLUSTER_GRID_M,
                    ),
                );
            }
        }
    }
    out
}

mod lighting;
mod rover;
mod surfaces;
mod tags;

pub use lighting::Lighting;
pub use rover::{
    rover_fits, Rover, ROVER_BODY_M, ROVER_CAMERA_AT_M, ROVER_FOOTPRINT_M, ROVER_GRIPPER_REACH_M,
    ROVER_WHEEL_AT_M, ROVER_WHEEL_M,
};
pub use surfaces::{
    texture_mean, value_noise, GroundMaterial, TagPrint, WallMaterial, GROUND_MATERIALS,
    GROUND_TEXELS, TAG_INK_ALBEDO, TAG_LAMINATE_ROUGHNESS, TAG_PAPER_ALBEDO, WALL_MATERIALS,
};
pub use tags::{
    collection_disk_layout, face_axes, home_tag_layout, Face, TagFace, TagObject, APRILTAG_CORNERS,
    CUBE_FACES,
};

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn default_scene_is_valid_and_keeps_clearances() {
        let s = Scene::default_arena();
        assert_eq!(s.cubes.len(), 256);
        assert_eq!(s.arena.unwrap().size_m, 15.0);
        let half = 7.5 - WALL_CLEARANCE_M;
        for c in &s.cubes {
            assert!(
                c.position_m.abs().max_element() <= half,
                "{:?}",
                c.position_m
            );
            assert!(c.position_m.length() > HOME_SIZE_M / 2.0 + HOME_CLEARANCE_M);
        }
        // Round trip through TOML.
        let text = default_scene_file().to_toml();
        let back = SceneFile::from_toml(&text, Path::new("x.toml")).unwrap();
        assert_eq!(back.validate("x").unwrap(), s);
    }

    #[test]
    fn rovers_read_and_write() {
        let text = "[[cube]]\nposition_m = [1.0, 0.0]\n[[rover]]\nposition_m = [0.5, 0.4]\nheading_deg = 30.0\n[[rover]]\nposition_m = [-1.0, 0.0]\n";
        let f = SceneFile::from_toml(text, Path::new("r.toml")).unwrap();
        let s = f.validate("r").unwrap();
        assert_eq!(s.rovers.len(), 2);
        assert!((s.rovers[0].heading_rad - 30f64.to_radians()).abs() < 1e-12);
        assert_eq!(s.rovers[1].heading_rad, 0.0);
        let back = SceneFile::from_toml(&f.to_toml(), Path::new("x.toml")).unwrap();
        assert_eq!(back, f);
    }

    #[test]
    fn unknown_keys_and_bad_values_are_named() {
        let e = SceneFile::from_toml("[arena]\nsize = 3\n", Path::new("s.toml")).unwrap_err();
        let m = e.to_string();
        assert!(
            m.contains("s.toml") && m.contains("size") && m.contains("line 2"),
            "{m}"
        );
        // A value of the wrong type, in a table and in an array of tables: named by its path.
        for (text, key) in [
            ("[sun]\nelevation_deg = \"high\"\n", "`sun.elevation_deg`"),
            (
                "[[cube]]\nposition_m = [0.0, \"a\"]\n",
                "`cube[0].position_m",
            ),
        ] {
            let m = SceneFile::from_toml(text, Path::new("s.toml"))
                .unwrap_err()
                .to_string();
            assert!(m.contains("s.toml") && m.contains(key), "{text}: {m}");
        }
        let f = SceneFile::from_toml(
            "[[cube]]\nposition_m = [9.0, 0.0]\n[arena]\nsize_m = 15.0\n",
            Path::new("s.toml"),
        )
        .unwrap();
        let m = f.validate("s.toml").unwrap_err().to_string();
        assert!(m.contains("cube[0].position_m"), "{m}");
        let f = SceneFile::from_toml(
            "[[cube]]\nposition_m = [0.0, 0.0]\n[[cube]]\nposition_m = [0.01, 0.0]\n",
            Path::new("s.toml"),
        )
        .unwrap();
        let m = f.validate("s.toml").unwrap_err().to_string();
        assert!(
            m.contains("cube[1]") && m.contains("overlaps cube[0]"),
            "{m}"
        );
    }

    #[test]
    fn lighting_presets_and_sun_overrides() {
        let mut s = Scene::default_arena();
        s.set_lighting(Lighting::MiddaySun);
        let e = s.horizontal_illuminance_lux();
        assert!((e - (100_000.0 * 71f64.to_radians().sin() + 15_000.0)).abs() < 1e-6);
        s.set_sun(Some(20.0), None, Some(50_000.0)).unwrap();
        let sun = s.sun.unwrap();
        assert!(
            (sun.elevation_rad.to_degrees() - 20.0).abs() < 1e-9 && sun.illuminance_lux == 50_000.0
        );
        s.set_sun(Some(-5.0), None, None).unwrap();
        assert!(s.sun.is_none(), "below the horizon is night");
        assert!(s
            .set_sun(Some(95.0), None, None)
            .unwrap_err()
            .to_string()
            .contains("sun.elevation_deg"));
        s.set_lighting(Lighting::Indoor);
        assert_eq!(s.horizontal_illuminance_lux(), 300.0);
        assert!(Lighting::from_name("dusk")
            .unwrap_err()
            .to_string()
            .contains("dusk"));
    }

    #[test]
    fn night_sun_is_no_sun() {
        let f = SceneFile::from_toml(
            "[sun]\nelevation_deg = -10.0\nazimuth_deg = 0.0\n",
            Path::new("s.toml"),
        )
        .unwrap();
        let s = f.validate("s").unwrap();
        assert!(s.sun.is_none());
        assert_eq!(s.ambient_lux, SKY_ILLUMINANCE_LUX);
    }

    #[test]
    fn tag_faces_are_on_the_cube_surface_and_face_out() {
        let s = SceneFile {
            cubes: vec![CubeFile {
                position_m: [1.0, 2.0],
                yaw_deg: 30.0,
                tag_id: None,
            }],
            ..Default::default()
        }
        .validate("t")
        .unwrap();
        let faces = s.tag_faces();
        assert_eq!(faces.len(), 6);
        let centre = DVec3::new(1.0, 2.0, 0.025);
        for f in faces {
            assert!((f.normal().length() - 1.0).abs() < 1e-12);
            assert!((f.center - centre).dot(f.normal()) > 0.0249);
            assert!(f.right.dot(f.down).abs() < 1e-12);
            // Corners 0 and 1 are the bottom edge (+down), 1 and 2 the right edge.
            let c = f.corners();
            assert!((c[1] - c[0]).dot(f.right) > 0.0 && (c[0] - c[3]).dot(f.down) > 0.0);
            assert!(((c[1] - c[0]).length() - TAG_SIZE_M).abs() < 1e-12);
        }
        // The +x side face reads upright: its top edge is higher.
        let f = s.tag_faces()[0];
        assert!(f.corners()[3].z > f.corners()[0].z);
    }

    #[test]
    fn home_ring_fits_on_the_plate() {
        let tags = home_tag_layout();
        assert_eq!(tags.len(), 4 * HOME_TAGS_PER_SIDE);
        for (i, a) in tags.iter().enumerate() {
            assert!(
                a.center.truncate().abs().max_element() + TAG_TOTAL_M / 2.0 < HOME_SIZE_M / 2.0
            );
            for b in &tags[i + 1..] {
                assert!(a.center.distance(b.center) > TAG_TOTAL_M * 1.2);
            }
        }
    }

    /// The collection disk: 192 tags, each whole on the plate, none touching another, each
    /// read from inside the plate (its top towards the centre), and a scene file names it.
    #[test]
    fn the_collection_disk_fits_on_the_plate() {
        let tags = collection_disk_layout();
        assert_eq!(tags.len(), 192);
        for (i, a) in tags.iter().enumerate() {
            let c = a.center.truncate();
            assert!(c.abs().max_element() + TAG_TOTAL_M / 2.0 < HOME_SIZE_M / 2.0);
            // "down" in the tag image points away from the centre.
            assert!(a.down.truncate().dot(c) > 0.0, "{a:?}");
            for b in &tags[i + 1..] {
                let d = (a.center - b.center).truncate().abs().max_element();
                assert!(d >= TAG_TOTAL_M + 0.005, "{a:?} {b:?}");
            }
        }
        let toml = "[home]\ncenter_m = [0.0, 0.0]\ntags = \"collection-disk\"\n";
        let s = SceneFile::from_toml(toml, std::path::Path::new("t.toml"))
            .and_then(|f| f.validate("t.toml"))
            .unwrap();
        assert_eq!(s.home_tags, HomeTags::CollectionDisk);
        assert_eq!(s.tag_faces().len(), 192);
        let bad = SceneFile::from_toml(
            "[home]\ncenter_m = [0.0, 0.0]\ntags = \"disc\"\n",
            std::path::Path::new("t.toml"),
        )
        .unwrap_err()
        .to_string();
        assert!(bad.contains("t.toml") && bad.contains("tags"), "{bad}");
    }
}
