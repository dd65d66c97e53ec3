//! brume-reference: what checks the renderer, kept apart from it.
//!
//! - [`reference`]: the CPU reference renderer, the same image as the GPU from first
//!   principles in f64 (its own ray–triangle intersection and surface lighting, and the
//!   airlight of every light from `brume_tables::reference`, which uses no table);
//! - [`compare`]: per-pixel relative error between two frames;
//! - [`probe`]: the airlight of single rays on the GPU (the renderer's shader code) and from
//!   the integrator;
//! - [`stability`]: every numerically hard regime swept through the probe.
//!
//! It depends on `brume-render` for scenes, frames and the shaders it probes, and on
//! `brume-tables` for the integrator. Nothing in the runtime may depend on it, and it must
//! share no approximation with the shaders: the integrator is independent of every table.

pub mod compare;
pub mod probe;
pub mod reference;
pub mod stability;
