//! The sensor: what turns the lens's image (radiance, cd/m^2) into 8-bit codes. Exposure time
//! and gain from a bounded auto-exposure, photo-electrons with shot noise, the full-well clip,
//! read noise, gain, vignetting, the sRGB transfer curve and 8-bit quantisation; the webcam
//! sees colour through a Bayer filter array and a cheap ISP ([`cfa`]).
//!
//! The default is a cheap VGA webcam sensor of the OmniVision OV7725 class, which is what the
//! Swarmie's webcam is built around in kind (its exact part is not documented): 6 um pixels,
//! 60 dB dynamic range, a rolling shutter whose shortest exposure is one row. The values are
//! typical of that class, each named below with where it comes from, except the auto-exposure's
//! shortest exposure, which is fitted to the report's Fig. 7 ([`WEBCAM_MIN_EXPOSURE_S`]). A parameter of zero turns
//! its stage off; the `gazebo` sensor is noise-free except for the official simulator's additive
//! Gaussian noise.

pub mod cfa;

use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};
pub use cfa::ColourFilter;

/// Lens f-number: typical fixed-focus webcam lens, f/2.0.
pub const WEBCAM_F_NUMBER: f64 = 2.0;
/// Lens transmission: a coated plastic webcam lens, about 90 %.
pub const WEBCAM_TRANSMISSION: f64 = 0.9;
/// Pixel pitch of an OV7725-class VGA sensor: 6.0 um.
pub const WEBCAM_PIXEL_UM: f64 = 6.0;
/// Quantum efficiency at 555 nm of a front-side-illuminated CMOS pixel of that era: about 0.4.
pub const WEBCAM_QE: f64 = 0.4;
/// Photons a second per lux per square micrometre at 555 nm: 1 lx = 1/683 W/m^2, one photon
/// 3.58e-19 J, so 4.09e15 photons/(s m^2 lx) = 4.09e3 per um^2.
pub const PHOTONS_PER_LUX_S_UM2: f64 = 4.09e3;
/// Full-well capacity of a 6 um pixel: 10,000 electrons (with the read noise, the class's 60 dB
/// dynamic range).
pub const WEBCAM_FULL_WELL_E: f64 = 10_000.0;
/// Read noise: 10 electrons (60 dB below the full well).
pub const WEBCAM_READ_NOISE_E: f64 = 10.0;
/// The sensor's shortest exposure: one row period of a VGA rolling shutter at 30 frames/s (510
/// rows a frame with blanking): 65 us. A manual exposure (`--exposure-ms`) and
/// `--min-exposure-ms` may go down to it.
pub const WEBCAM_ROW_EXPOSURE_S: f64 = 1.0 / (30.0 * 510.0);
/// The shortest exposure the webcam's auto-exposure chooses: 0.7 ms (about 11 rows), **fitted
/// to the report's Fig. 7**, where the midday sun washed the tags out and a polariser brought
/// them back. Neither the webcam's part nor its firmware's exposure limits are documented; at
/// the one-row floor the sun over-exposes white paper only 2.4 times and the tags read, while
/// from 0.5 to 1.1 ms noon reads fewer than half of the indoor fraction and the polariser at
/// least half; 0.7 ms is where the smaller of the two margins is largest
/// (docs/camera-realism.md, "The noon wash-out"). `--min-exposure-ms` overrides it.
pub const WEBCAM_MIN_EXPOSURE_S: f64 = 0.000_7;
/// Longest exposure: one frame at 30 frames/s.
pub const WEBCAM_MAX_EXPOSURE_S: f64 = 1.0 / 30.0;
/// Analogue gain range of the class's automatic gain control: 1x to 16x.
pub const WEBCAM_MAX_GAIN: f64 = 16.0;
/// Veiling glare of the webcam's lens: the fraction of the light reaching each point of the
/// image that its surfaces, single-layer coatings and dust scatter into a broad halo. ISO 9358
/// calls it the veiling glare index; camera lenses measure from about 1 % (multi-coated glass)
/// to several per cent (uncoated or plastic elements, no hood), so a cheap plastic webcam lens
/// is taken at 4 %. (Blooming, charge spilling from full pixels, is not modelled: CMOS pixels
/// drain excess charge through their reset transistor.)
pub const WEBCAM_VEILING_GLARE: f64 = 0.04;
/// The official simulator's camera noise: Gaussian, mean 0, stddev 0.007 of full scale
/// (`simulation/models/swarmie/model.sdf.erb`).
pub const GAZEBO_NOISE_STDDEV: f64 = 0.007;

/// Which sensor a camera carries: part of the camera preset or file (`swarmcam_sensor` in a
/// `camera_info` YAML file), never guessed from the camera's name.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum SensorModel {
    /// The Swarmie's colour webcam ([`Sensor::webcam`]): the default (`webcam_colour`, its
    /// name before it was, is the same).
    #[default]
    #[serde(alias = "webcam_colour")]
    Webcam,
    /// The same webcam without its colour filter array, each channel at every pixel under
    /// white light ([`Sensor::webcam_rgb`]: the `webcam` before issue 21's colour).
    WebcamRgb,
    /// The official simulator's camera ([`Sensor::gazebo`]).
    Gazebo,
}

/// A sensor's parameters.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Sensor {
    /// Name (`webcam`, `gazebo`).
    pub name: String,
    /// Lens f-number.
    pub f_number: f64,
    /// Lens transmission.
    pub transmission: f64,
    /// Photo-electrons a pixel collects per lux-second of sensor-plane illuminance.
    pub electrons_per_lux_s: f64,
    /// Electrons at which a pixel clips; 0 for an ideal pixel that never clips before the ADC.
    pub full_well_e: f64,
    /// Read noise, electrons RMS; 0 for none.
    pub read_noise_e: f64,
    /// Photon shot noise on or off.
    pub shot_noise: bool,
    /// Natural cos^4 vignetting on or off.
    pub vignetting: bool,
    /// Shortest and longest exposure the auto-exposure may choose; 0 and infinity for no bounds.
    pub exposure_range_s: [f64; 2],
    /// The shortest exposure the sensor can make at all (one row period): a manual exposure or
    /// a shorter auto-exposure floor ([`Sensor::with_min_exposure`]) may go down to it; 0 for
    /// no bound.
    #[serde(default)]
    pub shortest_exposure_s: f64,
    /// Largest analogue gain.
    pub max_gain: f64,
    /// Additive Gaussian noise on the output, fraction of full scale; 0 for none.
    pub output_noise_stddev: f64,
    /// The lens's veiling glare: the fraction of the light spread into a broad halo; 0 for none.
    pub veiling_glare: f64,
    /// The colour filter array and its ISP ([`cfa`]); `None` for a sensor that sees each
    /// channel at every pixel and needs no white balance (the official simulator's camera).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub colour: Option<ColourFilter>,
}

/// Exposure time and gain of one frame.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Exposure {
    /// Shutter open time.
    pub exposure_s: f64,
    /// Analogue gain.
    pub gain: f64,
}

impl Sensor {
    /// The sensor of a model.
    pub fn of(model: SensorModel) -> Self {
        match model {
            SensorModel::Webcam => Self::webcam(),
            SensorModel::WebcamRgb => Self::webcam_rgb(),
            SensorModel::Gazebo => Self::gazebo(),
        }
    }

    /// The Swarmie's webcam: its lens, exposure and noise, through a Bayer filter array and
    /// the ISP behind it ([`cfa`]); its lights take their colours.
    pub fn webcam() -> Self {
        Sensor {
            name: "webcam".into(),
            colour: Some(ColourFilter::webcam()),
            ..Self::webcam_rgb()
        }
    }

    /// The Swarmie's webcam without its colour filter array: each channel at every pixel, no
    /// white balance, its lights white (the webcam before issue 21's colour; the noise and
    /// glare models' tests use it, their formulas are per channel).
    pub fn webcam_rgb() -> Self {
        Sensor {
            name: "webcam_rgb".into(),
            f_number: WEBCAM_F_NUMBER,
            transmission: WEBCAM_TRANSMISSION,
            electrons_per_lux_s: PHOTONS_PER_LUX_S_UM2
                * WEBCAM_PIXEL_UM
                * WEBCAM_PIXEL_UM
                * WEBCAM_QE,
            full_well_e: WEBCAM_FULL_WELL_E,
            read_noise_e: WEBCAM_READ_NOISE_E,
            shot_noise: true,
            vignetting: true,
            exposure_range_s: [WEBCAM_MIN_EXPOSURE_S, WEBCAM_MAX_EXPOSURE_S],
            shortest_exposure_s: WEBCAM_ROW_EXPOSURE_S,
            max_gain: WEBCAM_MAX_GAIN,
            output_noise_stddev: 0.0,
            veiling_glare: WEBCAM_VEILING_GLARE,
            colour: None,
        }
    }

    /// The official simulator's camera: a renderer's image with additive Gaussian noise.
    pub fn gazebo() -> Self {
        Sensor {
            name: "gazebo".into(),
            f_number: WEBCAM_F_NUMBER,
            transmission: 1.0,
            electrons_per_lux_s: PHOTONS_PER_LUX_S_UM2
                * WEBCAM_PIXEL_UM
                * WEBCAM_PIXEL_UM
                * WEBCAM_QE,
            full_well_e: WEBCAM_FULL_WELL_E,
            read_noise_e: 0.0,
            shot_noise: false,
            vignetting: false,
            exposure_range_s: [0.0, f64::INFINITY],
            shortest_exposure_s: 0.0,
            max_gain: 1.0,
            output_noise_stddev: GAZEBO_NOISE_STDDEV,
            veiling_glare: 0.0,
            colour: None,
        }
    }

    /// The same sensor without its random noise (shot, read and output noise): clean frames.
    pub fn noise_free(&self) -> Self {
        Sensor {
            shot_noise: false,
            read_noise_e: 0.0,
            output_noise_stddev: 0.0,
            ..self.clone()
        }
    }

    /// Sensor-plane illuminance per unit scene radiance on the optical axis: pi / (4 N^2) T.
    pub fn lux_per_nit(&self) -> f64 {
        std::f64::consts::PI / (4.0 * self.f_number * self.f_number) * self.transmission
    }

    /// Electrons per cd/m^2 of scene radiance on axis, for an exposure.
    pub fn electrons_per_nit(&self, e: &Exposure) -> f64 {
        self.lux_per_nit() * self.electrons_per_lux_s * e.exposure_s
    }

    /// Auto-exposure for a scene lit with `horizontal_lux` on the ground: a horizontal surface
    /// of albedo a images at a of full scale (incident-light metering, what a settled
    /// auto-exposure loop does on an average scene), with the exposure time clamped to the
    /// sensor's range and the rest made up by gain, up to its maximum. A scene too bright for
    /// the shortest exposure comes out over-exposed, as the real one did in midday sun.
    pub fn auto_exposure(&self, horizontal_lux: f64) -> Exposure {
        // a E / pi radiance -> a E / pi * lux_per_nit * k * t * g electrons = a * full well.
        let per_lux = self.lux_per_nit() * self.electrons_per_lux_s / std::f64::consts::PI;
        let tg = self.full_well_e / (per_lux * horizontal_lux.max(1e-9));
        let [lo, hi] = self.exposure_range_s;
        let t = tg.clamp(lo, hi);
        let gain = (tg / t).clamp(1.0, self.max_gain.max(1.0));
        Exposure {
            exposure_s: t,
            gain,
        }
    }

    /// The same sensor with another shortest auto-exposure (`--min-exposure-ms`): a webcam
    /// whose auto-exposure stops at `min_s`, longer ones over-exposing sunlit scenes more
    /// (docs/camera-realism.md, the noon wash-out). It must lie between the sensor's one-row
    /// floor ([`Sensor::shortest_exposure_s`]) and its longest exposure.
    pub fn with_min_exposure(&self, min_s: f64) -> Result<Self> {
        let (lo, hi) = (self.shortest_exposure_s, self.exposure_range_s[1]);
        if !(min_s.is_finite() && min_s > 0.0) || min_s < lo * (1.0 - 1e-9) || min_s > hi {
            return Err(Error::invalid(
                "sensor",
                "--min-exposure-ms",
                min_s * 1e3,
                format!(
                    "the {} sensor's shortest exposure can be set from {:.4} to {:.1} ms",
                    self.name,
                    lo * 1e3,
                    hi.min(1.0) * 1e3
                ),
            ));
        }
        let mut s = self.clone();
        s.exposure_range_s[0] = min_s;
        Ok(s)
    }

    /// A fixed exposure time (`--exposure-ms`), with the gain the auto-exposure would add. It
    /// may be shorter than the auto-exposure's floor, down to the sensor's one row.
    pub fn manual_exposure(&self, horizontal_lux: f64, exposure_s: f64) -> Result<Exposure> {
        let (lo, hi) = (self.shortest_exposure_s, self.exposure_range_s[1]);
        if !(exposure_s.is_finite() && exposure_s > 0.0) {
            return Err(Error::invalid(
                "sensor",
                "--exposure-ms",
                exposure_s * 1e3,
                "use an exposure above 0 ms",
            ));
        }
        if exposure_s < lo * (1.0 - 1e-9) || exposure_s > hi {
            return Err(Error::invalid(
                "sensor",
                "--exposure-ms",
                exposure_s * 1e3,
                format!(
                    "the {} sensor exposes from {:.4} to {:.1} ms",
                    self.name,
                    lo * 1e3,
                    hi * 1e3
                ),
            ));
        }
        let per_lux = self.lux_per_nit() * self.electrons_per_lux_s / std::f64::consts::PI;
        let tg = self.full_well_e / (per_lux * horizontal_lux.max(1e-9));
        Ok(Exposure {
            exposure_s,
            gain: (tg / exposure_s).clamp(1.0, self.max_gain.max(1.0)),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::PI;

    #[test]
    fn auto_exposure_indoors_and_in_the_sun() {
        let s = Sensor::webcam();
        // Indoors, 300 lux: about 10 ms at unit gain.
        let e = s.auto_exposure(300.0);
        assert!(
            (e.exposure_s - 0.0102).abs() < 0.001 && e.gain == 1.0,
            "{e:?}"
        );
        // A dim room, 20 lux: the longest exposure and some gain.
        let e = s.auto_exposure(20.0);
        assert_eq!(e.exposure_s, WEBCAM_MAX_EXPOSURE_S);
        assert!(e.gain > 4.0 && e.gain < 5.0, "{e:?}");
        // Midday, 110,000 lux: the auto-exposure's floor, fitted to Fig. 7, over-exposes white
        // paper about 21 times (the sun asks for 28 us); at the sensor's one-row floor, 2.4.
        let e = s.auto_exposure(110_000.0);
        assert_eq!((e.exposure_s, e.gain), (WEBCAM_MIN_EXPOSURE_S, 1.0));
        let white = |e: &Exposure| {
            0.85 * 110_000.0 / std::f64::consts::PI * s.electrons_per_nit(e) / s.full_well_e
        };
        assert!(white(&e) > 20.0 && white(&e) < 26.0, "{}", white(&e));
        let row = s.with_min_exposure(WEBCAM_ROW_EXPOSURE_S).unwrap();
        let e = row.auto_exposure(110_000.0);
        assert_eq!(e.exposure_s, WEBCAM_ROW_EXPOSURE_S);
        assert!(white(&e) > 1.8 && white(&e) < 2.2, "{}", white(&e));
        // A manual exposure may be shorter than the auto-exposure's floor, down to one row.
        assert!(s.manual_exposure(110_000.0, 0.0001).is_ok());
        assert!(s.manual_exposure(110_000.0, 0.00005).is_err());
        assert!(s.manual_exposure(300.0, 0.0).is_err());
        assert!(s.manual_exposure(300.0, 1.0).is_err());
        assert!(s.manual_exposure(300.0, 0.005).unwrap().gain > 1.9);
        // A webcam whose auto-exposure stops at 1.5 ms: indoors unchanged, midday over-exposed
        // 54 times (the sun asks for 28 us); out of range or not a number, an error.
        let slow = s.with_min_exposure(0.0015).unwrap();
        assert_eq!(slow.auto_exposure(300.0), s.auto_exposure(300.0));
        let e = slow.auto_exposure(110_000.0);
        assert_eq!((e.exposure_s, e.gain), (0.0015, 1.0));
        let needed = s.full_well_e / (s.electrons_per_nit(&e) / e.exposure_s * 110_000.0 / PI);
        assert!((e.exposure_s / needed - 54.4).abs() < 0.5, "{needed}");
        for bad in [0.0, -1.0, f64::NAN, 1e-5, 0.1] {
            assert!(s.with_min_exposure(bad).is_err(), "{bad}");
        }
        assert!(Sensor::gazebo().with_min_exposure(0.0015).is_ok());
    }
}
