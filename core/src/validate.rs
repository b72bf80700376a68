//! Checking the report's camera constants: its internal arithmetic (eq. 2-8), the paper
//! model's error against ground truth, and the constants in its own form that fit best.

use glam::DVec2;
use serde::Serialize;

use crate::map::{PaperModel, PAPER_C_HALF, PAPER_R_MAX};

/// One of the report's equations recomputed.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Inconsistency {
    /// Equation number.
    pub equation: u32,
    /// As printed.
    pub printed: &'static str,
    /// The value the printed formula gives.
    pub printed_formula_gives: f64,
    /// The value the report states.
    pub report_states: f64,
    /// The value of what the report evidently meant.
    pub intended_gives: f64,
    /// What is wrong.
    pub note: &'static str,
}

/// Eq. 2-8 recomputed from the report's measurements (0.195, 0.205, 1.40, 0.115, 0.56 at
/// 1.27 m; 240 x 320 pixels), in degrees and degrees a pixel.
pub fn report_inconsistencies() -> Vec<Inconsistency> {
    let d = f64::to_degrees;
    let (z, near, far, hw_near, hw_far, legible) =
        (0.195f64, 0.205f64, 1.40f64, 0.115f64, 0.56f64, 1.27f64);
    let slant_near = (near * near + z * z).sqrt();
    let slant_far = (legible * legible + z * z).sqrt();
    vec![
        Inconsistency {
            equation: 2,
            printed: "phi_min = atan2(0.195, 0.205) = 46 deg",
            printed_formula_gives: d(z.atan2(near)),
            report_states: 46.0,
            intended_gives: d(near.atan2(z)),
            note: "atan2's arguments are swapped: 46 deg is the angle from the vertical, atan(0.205/0.195)",
        },
        Inconsistency {
            equation: 3,
            printed: "phi_max = atan2(0.195, 1.40) = 82 deg",
            printed_formula_gives: d(z.atan2(far)),
            report_states: 82.0,
            intended_gives: d(far.atan2(z)),
            note: "the same swap: 82 deg is atan(1.40/0.195) from the vertical",
        },
        Inconsistency {
            equation: 4,
            printed: "phi_net = phi_max - phi_min = 36 deg",
            printed_formula_gives: d(z.atan2(far)) - d(z.atan2(near)),
            report_states: 36.0,
            intended_gives: d(far.atan2(z)) - d(near.atan2(z)),
            note: "consistent once eq. 2-3 are read from the vertical (the printed formulas give -36)",
        },
        Inconsistency {
            equation: 5,
            printed: "psi_min = atan2(sqrt(0.205^2 + 0.195^2), 0.115) = 44 deg",
            printed_formula_gives: d(slant_near.atan2(hw_near)),
            report_states: 44.0,
            intended_gives: 2.0 * d(hw_near.atan2(slant_near)),
            note: "44 deg is the full opening angle, 2 atan(0.115 / slant range); the printed atan2 gives the complement of the half-angle",
        },
        Inconsistency {
            equation: 6,
            printed: "psi_max = atan2(sqrt(1.27^2 + 0.195^2), 0.115) = 47 deg",
            printed_formula_gives: d(slant_far.atan2(hw_near)),
            report_states: 47.0,
            intended_gives: 2.0 * d(hw_far.atan2(slant_far)),
            note: "as eq. 5, and the half-width at 1.27 m is 0.56 m, not the 0.115 m printed",
        },
        Inconsistency {
            equation: 7,
            printed: "res_v = phi_net / r_max = 36 / 240 = 0.15 deg/px",
            printed_formula_gives: 36.0 / PAPER_R_MAX,
            report_states: 0.15,
            intended_gives: 36.0 / PAPER_R_MAX,
            note: "consistent",
        },
        Inconsistency {
            equation: 8,
            printed: "res_h = psi_net / (0.5 c_max) = 45 / 320 = 0.14 deg/px",
            printed_formula_gives: 45.0 / (0.5 * 2.0 * PAPER_C_HALF),
            report_states: 0.14,
            intended_gives: 45.0 / (2.0 * PAPER_C_HALF),
            note: "the printed denominator 0.5 c_max = 160 gives 0.28; 0.14 is 45 deg over all 320 columns (psi_net is the whole field)",
        },
    ]
}

/// A ground point seen at a pixel: the pixel (AprilTag convention) and its true robot-frame
/// position.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Sample {
    /// (column, row).
    pub pixel: DVec2,
    /// True (x^r, y^r).
    pub robot: DVec2,
}

/// Error statistics of a model over samples.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct ErrorStats {
    /// Samples the model mapped.
    pub n: usize,
    /// Mean ground-point error.
    pub mean_m: f64,
    /// 95th percentile.
    pub p95_m: f64,
    /// Largest.
    pub max_m: f64,
    /// Mean of error / true distance from the point under the lens.
    pub mean_fraction: f64,
    /// 95th percentile of that fraction.
    pub p95_fraction: f64,
    /// Largest fraction.
    pub max_fraction: f64,
}

fn percentile(sorted: &[f64], q: f64) -> f64 {
    if sorted.is_empty() {
        return f64::NAN;
    }
    let i = ((sorted.len() - 1) as f64 * q).round() as usize;
    sorted[i]
}

/// Statistics of `errors_m` paired with the true ranges `ranges_m`.
pub fn stats(errors_m: &[f64], ranges_m: &[f64]) -> ErrorStats {
    let n = errors_m.len();
    let mut e = errors_m.to_vec();
    let mut f: Vec<f64> = errors_m
        .iter()
        .zip(ranges_m)
        .map(|(e, r)| e / r.max(1e-9))
        .collect();
    e.sort_by(f64::total_cmp);
    f.sort_by(f64::total_cmp);
    let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len().max(1) as f64;
    ErrorStats {
        n,
        mean_m: mean(&e),
        p95_m: percentile(&e, 0.95),
        max_m: e.last().copied().unwrap_or(f64::NAN),
        mean_fraction: mean(&f),
        p95_fraction: percentile(&f, 0.95),
        max_fraction: f.last().copied().unwrap_or(f64::NAN),
    }
}

/// Per-sample error of the paper model with the given constants (None where it fails).
pub fn paper_errors(model: &PaperModel, samples: &[Sample]) -> Vec<Option<f64>> {
    samples
        .iter()
        .map(|s| {
            model
                .equations(s.pixel.y, s.pixel.x)
                .ok()
                .map(|p| p.distance(s.robot))
        })
        .collect()
}

/// The paper model's constants (phi_min, res_v, res_h) that fit `samples` best, z_c and the
/// image size kept: least squares in metres of ground-point error. It starts from ordinary
/// least squares on the angles, where eq. 9 and 10 are linear once inverted
/// (atan(y^r / z_c) = (r_max - r) res_v + phi_min; atan(|x^r| / y^r) = |c - c_max/2| res_h).
pub fn fit_paper(samples: &[Sample]) -> PaperModel {
    let base = PaperModel::default();
    // Eq. 9: angle = a * (r_max - r) + b.
    let (mut sx, mut sy, mut sxx, mut sxy, mut n) = (0.0, 0.0, 0.0, 0.0, 0.0);
    for s in samples {
        if s.robot.y <= 0.0 {
            continue;
        }
        let x = base.r_max - s.pixel.y;
        let y = (s.robot.y / base.z_c_m).atan().to_degrees();
        sx += x;
        sy += y;
        sxx += x * x;
        sxy += x * y;
        n += 1.0;
    }
    let res_v = (n * sxy - sx * sy) / (n * sxx - sx * sx);
    let phi_min = (sy - res_v * sx) / n;
    // Eq. 10: angle = res_h * |c - c_half|, through the origin.
    let (mut num, mut den) = (0.0, 0.0);
    for s in samples {
        if s.robot.y <= 0.0 {
            continue;
        }
        let x = (s.pixel.x - base.c_half).abs();
        let y = (s.robot.x.abs() / s.robot.y).atan().to_degrees();
        num += x * y;
        den += x * x;
    }
    let linear = PaperModel {
        phi_min_deg: phi_min,
        res_v_deg: res_v,
        res_h_deg: num / den,
        ..base
    };
    refine_in_metres(linear, samples)
}

/// Mean squared ground-point error of a paper model over samples (failures count 1 m^2).
fn mean_square_error(m: &PaperModel, samples: &[Sample]) -> f64 {
    let e: f64 = paper_errors(m, samples)
        .iter()
        .map(|e| e.map(|e| e * e).unwrap_or(1.0))
        .sum();
    e / samples.len().max(1) as f64
}

/// From the angle fit, lowers the mean squared error in metres: cyclic golden-section searches
/// over each constant in turn, in shrinking brackets.
fn refine_in_metres(start: PaperModel, samples: &[Sample]) -> PaperModel {
    let mut m = start;
    let mut span = [2.0, 0.01, 0.01]; // degrees, degrees a pixel, degrees a pixel
    for _ in 0..8 {
        for k in 0..3 {
            let get = |m: &PaperModel| [m.phi_min_deg, m.res_v_deg, m.res_h_deg][k];
            let set = |m: &mut PaperModel, v: f64| match k {
                0 => m.phi_min_deg = v,
                1 => m.res_v_deg = v,
                _ => m.res_h_deg = v,
            };
            let centre = get(&m);
            let cost = |v: f64| {
                let mut t = m;
                set(&mut t, v);
                mean_square_error(&t, samples)
            };
            let best =
                crate::optimize::golden_section_min(cost, centre - span[k], centre + span[k], 40);
            if cost(best) < cost(centre) {
                set(&mut m, best);
            }
            span[k] *= 0.5;
        }
    }
    m
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn inconsistencies_have_the_numbers() {
        let v = report_inconsistencies();
        let eq = |n: u32| v.iter().find(|i| i.equation == n).unwrap();
        assert!((eq(2).printed_formula_gives - 43.57).abs() < 0.01);
        assert!((eq(2).intended_gives - 46.43).abs() < 0.01);
        assert!((eq(3).intended_gives - 82.07).abs() < 0.01);
        assert!((eq(5).intended_gives - 44.24).abs() < 0.05);
        assert!((eq(6).intended_gives - 47.10).abs() < 0.05);
        assert!((eq(8).printed_formula_gives - 0.28125).abs() < 1e-9);
    }

    #[test]
    fn fit_recovers_constants_of_a_paper_world() {
        // Ground truth generated by a paper model with other constants: the fit finds them.
        let truth = PaperModel {
            phi_min_deg: 44.0,
            res_v_deg: 0.16,
            res_h_deg: 0.13,
            ..PaperModel::default()
        };
        let samples: Vec<Sample> = (0..24)
            .flat_map(|j| {
                (0..32).map(move |i| DVec2::new(i as f64 * 10.0 + 5.0, j as f64 * 10.0 + 5.0))
            })
            .map(|p| Sample {
                pixel: p,
                robot: truth.equations(p.y, p.x).unwrap(),
            })
            .collect();
        let fit = fit_paper(&samples);
        assert!((fit.phi_min_deg - 44.0).abs() < 1e-9, "{fit:?}");
        assert!((fit.res_v_deg - 0.16).abs() < 1e-9);
        assert!((fit.res_h_deg - 0.13).abs() < 1e-9);
        let e = stats(&[0.1, 0.2, 0.3], &[1.0, 1.0, 2.0]);
        assert!((e.mean_m - 0.2).abs() < 1e-12 && e.max_fraction == 0.2);
    }
}
