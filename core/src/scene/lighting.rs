//! Lighting presets and the sun from the command line.

use crate::colour::{INDOOR_CCT_K, OVERCAST_CCT_K, SKY_CCT_K, SUN_CCT_K};
use crate::error::{Error, Result};

use super::{
    Scene, SceneFile, Sun, SunFile, INDOOR_ILLUMINANCE_LUX, MIDDAY_SUN_AZIMUTH_DEG,
    MIDDAY_SUN_ELEVATION_DEG, OVERCAST_ILLUMINANCE_LUX, SKY_ILLUMINANCE_LUX, SUN_ILLUMINANCE_LUX,
};

/// A lighting preset (`--lighting`), replacing a scene's `[sun]` and `[ambient]`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[cfg_attr(feature = "clap", derive(clap::ValueEnum))]
#[serde(rename_all = "kebab-case")]
pub enum Lighting {
    /// Diffuse overhead light, 300 lux at 4,000 K, no sun.
    Indoor,
    /// Diffuse sky light, 10,000 lux at 6,500 K, no sun.
    Overcast,
    /// The sun at 71 deg, 100,000 lux at 5,500 K, and 15,000 lux of clear blue sky (12,000 K).
    MiddaySun,
}

impl Lighting {
    /// Every preset, in the order tables list them.
    pub const ALL: [Lighting; 3] = [Lighting::Indoor, Lighting::Overcast, Lighting::MiddaySun];

    /// Its name, as `--lighting`, configs and scenarios write it: the inverse of
    /// [`Lighting::from_name`].
    pub fn name(self) -> &'static str {
        match self {
            Lighting::Indoor => "indoor",
            Lighting::Overcast => "overcast",
            Lighting::MiddaySun => "midday-sun",
        }
    }

    /// The preset a name gives: `indoor`, `overcast`, `midday-sun`.
    pub fn from_name(name: &str) -> Result<Self> {
        match name {
            "indoor" => Ok(Lighting::Indoor),
            "overcast" => Ok(Lighting::Overcast),
            "midday-sun" => Ok(Lighting::MiddaySun),
            other => Err(Error::invalid(
                "lighting",
                "--lighting",
                other,
                "use indoor, overcast or midday-sun",
            )),
        }
    }
}

impl Scene {
    /// Replaces the scene's light with a preset.
    pub fn set_lighting(&mut self, preset: Lighting) {
        match preset {
            Lighting::Indoor => {
                self.sun = None;
                self.ambient_lux = INDOOR_ILLUMINANCE_LUX;
                self.ambient_cct_k = INDOOR_CCT_K;
            }
            Lighting::Overcast => {
                self.sun = None;
                self.ambient_lux = OVERCAST_ILLUMINANCE_LUX;
                self.ambient_cct_k = OVERCAST_CCT_K;
            }
            Lighting::MiddaySun => {
                self.sun = Some(Sun {
                    elevation_rad: MIDDAY_SUN_ELEVATION_DEG.to_radians(),
                    azimuth_rad: MIDDAY_SUN_AZIMUTH_DEG.to_radians(),
                    illuminance_lux: SUN_ILLUMINANCE_LUX,
                    colour_temperature_k: SUN_CCT_K,
                });
                self.ambient_lux = SKY_ILLUMINANCE_LUX;
                self.ambient_cct_k = SKY_CCT_K;
            }
        }
    }

    /// Sets the sun's angles and illuminance, each where given (`--sun-elevation`,
    /// `--sun-azimuth`, `--sun-lux`); a sun below the horizon is night (no sun).
    pub fn set_sun(
        &mut self,
        elevation_deg: Option<f64>,
        azimuth_deg: Option<f64>,
        lux: Option<f64>,
    ) -> Result<()> {
        if elevation_deg.is_none() && azimuth_deg.is_none() && lux.is_none() {
            return Ok(());
        }
        let current = self.sun.unwrap_or(Sun {
            elevation_rad: 45f64.to_radians(),
            azimuth_rad: 135f64.to_radians(),
            illuminance_lux: SUN_ILLUMINANCE_LUX,
            colour_temperature_k: SUN_CCT_K,
        });
        let file = SunFile {
            elevation_deg: elevation_deg.unwrap_or(current.elevation_rad.to_degrees()),
            azimuth_deg: azimuth_deg.unwrap_or(current.azimuth_rad.to_degrees()),
            illuminance_lux: Some(lux.unwrap_or(current.illuminance_lux)),
            colour_temperature_k: Some(current.colour_temperature_k),
        };
        let had_sun = self.sun.is_some();
        let with_sun = SceneFile {
            sun: Some(file),
            ..Default::default()
        }
        .validate("command line")?;
        self.sun = with_sun.sun;
        if !had_sun && self.ambient_lux == INDOOR_ILLUMINANCE_LUX {
            // Outdoors now: the clear sky's light instead of the ceiling's.
            self.ambient_lux = SKY_ILLUMINANCE_LUX;
            self.ambient_cct_k = SKY_CCT_K;
        }
        Ok(())
    }
}
