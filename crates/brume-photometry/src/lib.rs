//! brume-photometry: measured luminous intensity distributions.
//!
//! - [`ies`] reads IES LM-63 files (headers of 1986/1991, 1995, 2002 and 2019; photometric
//!   types A, B and C; `TILT=NONE`).
//! - [`ldt`] reads EULUMDAT files (symmetry indicators 0–4).
//! - [`profile`] completes either into a full goniometric web by the file's symmetry and samples
//!   it in a light's frame: the one `I(ω)` that the GPU, the CPU integrator and the tables share.
//!
//! Every malformed input is an error naming the line. No maintained, permissively licensed
//! crate reads all of this (`lidrs` has no licence and only type C, `eulumdat` is AGPL), so it
//! is written here.

pub mod ies;
pub mod ldt;
pub mod profile;

pub use ies::{IesFile, PhotometricType};
pub use ldt::LdtFile;
pub use profile::{DarkSides, LightFrame, Profile, ProfileError, System, WebCursor};

/// The files in `folders` that [`Profile::load`] reads by their name (`.ies`, `.ldt`), sorted.
pub fn profile_files(folders: &[std::path::PathBuf]) -> std::io::Result<Vec<std::path::PathBuf>> {
    let mut files = Vec::new();
    for folder in folders {
        for entry in std::fs::read_dir(folder)? {
            let path = entry?.path();
            if path.extension().is_some_and(|x| x == "ies" || x == "ldt") {
                files.push(path);
            }
        }
    }
    files.sort();
    Ok(files)
}

/// Index of the grid cell holding `x` and the fraction across it (clamped to the grid).
pub(crate) fn locate(grid: &[f64], x: f64) -> (usize, f64) {
    locate_near(grid, x, &mut 0)
}

/// [`locate`], trying the cell `hint` (the last one found, updated) and its two neighbours
/// before a search: along an arc the web's cell changes only where the arc crosses a line of
/// the web, so a walk along it seldom searches (the search was 12 % of the slice tables'
/// build). The same answer as the search: the last `i` with `grid[i] <= x`.
pub(crate) fn locate_near(grid: &[f64], x: f64, hint: &mut usize) -> (usize, f64) {
    if grid.len() == 1 || x <= grid[0] {
        *hint = 0;
        return (0, 0.0);
    }
    let last = grid.len() - 1;
    if x >= grid[last] {
        *hint = last;
        return (last, 0.0);
    }
    // grid[0] < x < grid[last]: the cell i with grid[i] <= x < grid[i + 1], i < last.
    let holds = |i: usize| i < last && grid[i] <= x && x < grid[i + 1];
    let h = *hint;
    let i = if holds(h) {
        h
    } else if holds(h + 1) {
        h + 1
    } else if h > 0 && holds(h - 1) {
        h - 1
    } else {
        grid.partition_point(|&g| g <= x) - 1
    };
    *hint = i;
    (i, (x - grid[i]) / (grid[i + 1] - grid[i]))
}

/// The largest candela value accepted after every factor is applied. The GPU works in f32;
/// 1e12 cd (ten million times a headlamp's peak) leaves room for the 1/d² and σs factors.
pub const MAX_CANDELA: f64 = 1e12;
/// The range of a photometric factor (multiplier, ballast, conversion factor).
pub const FACTOR_RANGE: (f64, f64) = (1e-6, 1e6);

/// A photometric factor must be positive and of ordinary size: an error `(line, message)` if not.
pub(crate) fn check_factor(line: usize, what: &str, v: f64) -> Result<(), (usize, String)> {
    let (lo, hi) = FACTOR_RANGE;
    if !(v >= lo && v <= hi) {
        return Err((line, format!("{what} {v} is out of range; give a positive factor from {lo:e} to {hi:e}")));
    }
    Ok(())
}

/// A candela value (factors applied) must be at most [`MAX_CANDELA`].
pub(crate) fn check_candela(line: usize, cd: f64) -> Result<(), (usize, String)> {
    if !(cd <= MAX_CANDELA) {
        return Err((line, format!("the intensity {cd:e} cd (factors applied) is above brume's limit of {MAX_CANDELA:e} cd")));
    }
    Ok(())
}

#[cfg(test)]
mod locate_tests {
    use super::*;

    #[test]
    fn a_hinted_locate_finds_what_the_search_finds_from_any_hint() {
        let grids: [&[f64]; 4] = [&[0.0, 5.0, 10.0, 20.0, 45.0, 90.0], &[0.0, 0.5, 0.5, 1.0, 2.0], &[3.0], &[-90.0, 90.0]];
        for grid in grids {
            let xs: Vec<f64> = (-20..=220)
                .map(|k| -100.0 + k as f64 * 0.9)
                .chain(grid.iter().copied())
                .chain([f64::INFINITY, f64::NEG_INFINITY])
                .collect();
            for &x in &xs {
                let expected = if grid.len() == 1 || x <= grid[0] {
                    (0, 0.0)
                } else if x >= grid[grid.len() - 1] {
                    (grid.len() - 1, 0.0)
                } else {
                    let i = grid.partition_point(|&g| g <= x) - 1;
                    (i, (x - grid[i]) / (grid[i + 1] - grid[i]))
                };
                for start in 0..grid.len() + 2 {
                    let mut hint = start;
                    assert_eq!(locate_near(grid, x, &mut hint), expected, "grid {grid:?}, x {x}, hint {start}");
                    assert_eq!(hint, expected.0);
                }
            }
        }
    }
}
