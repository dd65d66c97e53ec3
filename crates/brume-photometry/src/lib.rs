//! brume-photometry: measured luminous intensity distributions.
//!
//! [`ies`] reads IES LM-63 files (headers of 1986/1991, 1995, 2002 and 2019; photometric types
//! A, B and C; `TILT=NONE`). Every malformed input is an error naming the line. No maintained,
//! permissively licensed crate reads all of this (`lidrs` has no licence and only type C,
//! `eulumdat` is AGPL), so it is written here. Sampling in a light's frame and EULUMDAT are
//! the next steps of the headlamp issue and are not here yet.

pub mod ies;

pub use ies::{IesFile, PhotometricType};
