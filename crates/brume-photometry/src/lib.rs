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
pub use profile::{DarkSides, LightFrame, Profile, ProfileError, System};

/// Index of the grid cell holding `x` and the fraction across it (clamped to the grid).
pub(crate) fn locate(grid: &[f64], x: f64) -> (usize, f64) {
    if grid.len() == 1 || x <= grid[0] {
        return (0, 0.0);
    }
    let last = grid.len() - 1;
    if x >= grid[last] {
        return (last, 0.0);
    }
    let i = grid.partition_point(|&g| g <= x) - 1;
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
