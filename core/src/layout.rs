//! Resource layouts as the official simulator's arena generator builds them: uniform, four
//! clustered piles, or a power law of piles (`shared/REFERENCE.md`, "Resource distributions").
//! Every layout keeps the generator's clearances from the walls, the home plate, the rovers'
//! start poses and the other piles, and puts pile cubes on its 0.1 m grid.

use glam::DVec2;
use rand::Rng;
use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};
use crate::scene::{
    clustered_layout, rover_start_poses, CLUSTER_GRID_M, CUBE_SIZE_M, HOME_CLEARANCE_M,
    HOME_SIZE_M, PILE64_CLEARANCE_M, ROVER_CLEARANCE_M, ROVER_RADIUS_M, WALL_CLEARANCE_M,
};

/// Cube counts the official generator offers.
pub const OFFICIAL_COUNTS: [usize; 5] = [256, 128, 64, 32, 16];
/// Uniform layouts draw from U(-d, d) with d = arena / 2 minus this: the official generator.
pub const UNIFORM_MARGIN_M: f64 = 0.6;
/// Clearance around a 16-cube pile: the official generator.
pub const PILE16_CLEARANCE_M: f64 = 0.6;
/// Clearance around a 4-cube pile: the official generator.
pub const PILE4_CLEARANCE_M: f64 = 0.2;
/// Clearance around a single cube: the official generator.
pub const SINGLE_CLEARANCE_M: f64 = 0.1;
/// Placement attempts for one pile before it is given up (a small arena may not fit them all).
const MAX_TRIES: usize = 2_000;

/// How the resource cubes are spread.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[cfg_attr(feature = "clap", derive(clap::ValueEnum))]
#[serde(rename_all = "kebab-case")]
pub enum Distribution {
    /// Each cube anywhere, redrawn where the spot is taken.
    Uniform,
    /// Four square or oblong piles.
    Clustered,
    /// 256 cubes in 85 piles: one 8 x 8, four 4 x 4, sixteen 2 x 2, 64 singles.
    PowerLaw,
}

impl Distribution {
    /// The name as files and labels write it.
    pub fn name(self) -> &'static str {
        match self {
            Distribution::Uniform => "uniform",
            Distribution::Clustered => "clustered",
            Distribution::PowerLaw => "power-law",
        }
    }
}

/// A square pile of `cols` x `rows` cubes on the grid and the clearance it keeps.
#[derive(Clone, Copy, Debug)]
struct Pile {
    cols: usize,
    rows: usize,
    clearance_m: f64,
}

impl Pile {
    fn half_extent(&self) -> DVec2 {
        DVec2::new(
            (self.cols as f64 - 1.0) * CLUSTER_GRID_M + CUBE_SIZE_M,
            (self.rows as f64 - 1.0) * CLUSTER_GRID_M + CUBE_SIZE_M,
        ) / 2.0
    }

    fn radius(&self) -> f64 {
        self.half_extent().length()
    }
}

/// The cube positions of a layout. `count` must be one the generator offers (the power law is
/// always 256); fewer come back where the arena cannot fit every pile.
pub fn layout(
    rng: &mut impl Rng,
    arena_m: f64,
    distribution: Distribution,
    count: usize,
) -> Result<Vec<DVec2>> {
    if !OFFICIAL_COUNTS.contains(&count) {
        return Err(Error::invalid(
            "layout",
            "count",
            count,
            "use 256, 128, 64, 32 or 16 (the official generator's counts)",
        ));
    }
    Ok(match distribution {
        Distribution::Clustered => clustered_layout(rng, arena_m, count),
        Distribution::Uniform => uniform(rng, arena_m, count),
        Distribution::PowerLaw => {
            let mut piles = vec![Pile {
                cols: 8,
                rows: 8,
                clearance_m: PILE64_CLEARANCE_M,
            }];
            piles.extend(std::iter::repeat_n(
                Pile {
                    cols: 4,
                    rows: 4,
                    clearance_m: PILE16_CLEARANCE_M,
                },
                4,
            ));
            piles.extend(std::iter::repeat_n(
                Pile {
                    cols: 2,
                    rows: 2,
                    clearance_m: PILE4_CLEARANCE_M,
                },
                16,
            ));
            piles.extend(std::iter::repeat_n(
                Pile {
                    cols: 1,
                    rows: 1,
                    clearance_m: SINGLE_CLEARANCE_M,
                },
                64,
            ));
            place_piles(rng, arena_m, &piles)
        }
    })
}

/// Whether a circle of `radius` at `c` keeps its clearances from the home plate and the
/// rovers' start poses (`starts`).
fn clear_of_home_and_rovers(c: DVec2, radius: f64, starts: &[DVec2]) -> bool {
    let home_radius = HOME_SIZE_M / std::f64::consts::SQRT_2;
    c.length() >= radius + home_radius + HOME_CLEARANCE_M
        && starts
            .iter()
            .all(|s| c.distance(*s) >= radius + ROVER_RADIUS_M + ROVER_CLEARANCE_M)
}

fn starts() -> Vec<DVec2> {
    rover_start_poses(3).iter().map(|p| p.position()).collect()
}

fn uniform(rng: &mut impl Rng, arena_m: f64, count: usize) -> Vec<DVec2> {
    let d = arena_m / 2.0 - UNIFORM_MARGIN_M;
    let mut out: Vec<DVec2> = Vec::with_capacity(count);
    if d <= 0.0 {
        return out;
    }
    let radius = CUBE_SIZE_M / std::f64::consts::SQRT_2;
    let spacing = 2.0 * radius + SINGLE_CLEARANCE_M;
    let starts = starts();
    // Cubes already placed, bucketed on a grid of cells one spacing wide: a cube closer than
    // the spacing lies in the same or a neighbouring cell, so the test below sees every cube
    // that could take the spot (the same decisions as testing them all, in small arenas far
    // faster: a full 4.8 m arena makes 2,000 draws for each cube that no longer fits).
    let cells = ((2.0 * d / spacing).ceil() as i64).max(1);
    let cell = |p: DVec2| {
        let c = ((p + DVec2::splat(d)) / spacing).floor();
        (
            (c.x as i64).clamp(0, cells - 1),
            (c.y as i64).clamp(0, cells - 1),
        )
    };
    let mut grid: Vec<Vec<DVec2>> = vec![Vec::new(); (cells * cells) as usize];
    for _ in 0..count {
        for _ in 0..MAX_TRIES {
            let p = DVec2::new(rng.random_range(-d..d), rng.random_range(-d..d));
            let (cx, cy) = cell(p);
            let taken = (cx - 1..=cx + 1)
                .filter(|x| (0..cells).contains(x))
                .flat_map(|x| {
                    (cy - 1..=cy + 1)
                        .filter(|y| (0..cells).contains(y))
                        .map(move |y| (y * cells + x) as usize)
                })
                .any(|k| grid[k].iter().any(|q| q.distance(p) < spacing));
            if !taken && clear_of_home_and_rovers(p, radius, &starts) {
                grid[(cy * cells + cx) as usize].push(p);
                out.push(p);
                break;
            }
        }
    }
    out
}

/// Places piles largest first, each uniformly where it keeps its clearances, snapped to the
/// grid; a pile that finds no place in [`MAX_TRIES`] draws is left out.
fn place_piles(rng: &mut impl Rng, arena_m: f64, piles: &[Pile]) -> Vec<DVec2> {
    let mut placed: Vec<(DVec2, Pile)> = Vec::new();
    let starts = starts();
    for pile in piles {
        let limit = arena_m / 2.0 - WALL_CLEARANCE_M - pile.half_extent().max_element();
        if limit <= 0.0 {
            continue;
        }
        for _ in 0..MAX_TRIES {
            let c = DVec2::new(
                rng.random_range(-limit..limit),
                rng.random_range(-limit..limit),
            );
            let c = (c / CLUSTER_GRID_M).round() * CLUSTER_GRID_M;
            let clear = placed.iter().all(|(o, p)| {
                c.distance(*o) >= pile.radius() + p.radius() + pile.clearance_m.max(p.clearance_m)
            });
            if clear && clear_of_home_and_rovers(c, pile.radius(), &starts) {
                placed.push((c, *pile));
                break;
            }
        }
    }
    let mut out = Vec::new();
    for (c, p) in placed {
        for j in 0..p.rows {
            for i in 0..p.cols {
                out.push(
                    c + DVec2::new(
                        (i as f64 - (p.cols as f64 - 1.0) / 2.0) * CLUSTER_GRID_M,
                        (j as f64 - (p.rows as f64 - 1.0) / 2.0) * CLUSTER_GRID_M,
                    ),
                );
            }
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    fn check_clearances(cubes: &[DVec2], arena_m: f64) {
        let half = arena_m / 2.0 - WALL_CLEARANCE_M;
        for (i, c) in cubes.iter().enumerate() {
            assert!(c.abs().max_element() <= half + 1e-9, "{c} near a wall");
            assert!(
                c.length() > HOME_SIZE_M / 2.0 + HOME_CLEARANCE_M,
                "{c} on home"
            );
            for d in &cubes[i + 1..] {
                assert!(
                    c.distance(*d) >= CLUSTER_GRID_M - 1e-9,
                    "{c} and {d} overlap"
                );
            }
        }
    }

    #[test]
    fn power_law_is_256_cubes_in_85_piles() {
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        let cubes = layout(&mut rng, 15.0, Distribution::PowerLaw, 256).unwrap();
        assert_eq!(cubes.len(), 256);
        check_clearances(&cubes, 15.0);
        // Piles: cubes whose grid neighbours (0.1 m) chain together.
        let mut pile = vec![usize::MAX; cubes.len()];
        let mut sizes = Vec::new();
        for start in 0..cubes.len() {
            if pile[start] != usize::MAX {
                continue;
            }
            let id = sizes.len();
            let mut stack = vec![start];
            pile[start] = id;
            let mut n = 0;
            while let Some(i) = stack.pop() {
                n += 1;
                for j in 0..cubes.len() {
                    if pile[j] == usize::MAX && cubes[i].distance(cubes[j]) < 0.11 {
                        pile[j] = id;
                        stack.push(j);
                    }
                }
            }
            sizes.push(n);
        }
        sizes.sort_unstable();
        let count = |s: usize| sizes.iter().filter(|&&n| n == s).count();
        assert_eq!(
            (sizes.len(), count(64), count(16), count(4), count(1)),
            (85, 1, 4, 16, 64)
        );
    }

    #[test]
    fn uniform_and_clustered_keep_their_counts_and_clearances() {
        for (arena, dist) in [
            (15.0, Distribution::Uniform),
            (23.1, Distribution::Uniform),
            (23.1, Distribution::Clustered),
        ] {
            for count in OFFICIAL_COUNTS {
                let mut rng = ChaCha8Rng::seed_from_u64(count as u64);
                let cubes = layout(&mut rng, arena, dist, count).unwrap();
                assert_eq!(cubes.len(), count, "{dist:?} {count} in {arena} m");
                check_clearances(&cubes, arena);
            }
        }
        let mut rng = ChaCha8Rng::seed_from_u64(0);
        assert!(layout(&mut rng, 15.0, Distribution::Uniform, 100).is_err());
    }

    #[test]
    fn a_small_arena_fits_what_it_can() {
        // The report's 4.8 m practice arena cannot hold the 8 x 8 pile with its clearances
        // round the home plate and the rovers; the layout leaves out what does not fit.
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        let cubes = layout(&mut rng, 4.8, Distribution::PowerLaw, 256).unwrap();
        assert!(cubes.len() < 256);
        check_clearances(&cubes, 4.8);
    }

    /// The uniform layout tested against every placed cube, the plain way.
    fn uniform_every_cube(rng: &mut impl Rng, arena_m: f64, count: usize) -> Vec<DVec2> {
        let d = arena_m / 2.0 - UNIFORM_MARGIN_M;
        let radius = CUBE_SIZE_M / std::f64::consts::SQRT_2;
        let starts = starts();
        let mut out: Vec<DVec2> = Vec::new();
        for _ in 0..count {
            for _ in 0..MAX_TRIES {
                let p = DVec2::new(rng.random_range(-d..d), rng.random_range(-d..d));
                let taken = out
                    .iter()
                    .any(|q| q.distance(p) < 2.0 * radius + SINGLE_CLEARANCE_M);
                if !taken && clear_of_home_and_rovers(p, radius, &starts) {
                    out.push(p);
                    break;
                }
            }
        }
        out
    }

    #[test]
    fn the_uniform_grid_decides_as_testing_every_cube_does() {
        for (arena, count) in [(4.8, 256), (4.8, 64), (15.0, 256), (1.3, 16)] {
            for seed in 0..5 {
                let a = uniform(&mut ChaCha8Rng::seed_from_u64(seed), arena, count);
                let b = uniform_every_cube(&mut ChaCha8Rng::seed_from_u64(seed), arena, count);
                assert_eq!(a, b, "arena {arena}, {count} cubes, seed {seed}");
            }
        }
    }
}
