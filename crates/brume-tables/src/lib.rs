//! brume-tables: the f64 side of brume.
//!
//! - [`phase`]: phase functions, normalised to 1 over the sphere.
//! - [`quad`]: adaptive Gauss–Kronrod quadrature with global error control.
//! - [`geometry`]: the quantities of one ray and one light (`tp`, `h`, `T0`, `T1`).
//! - [`cull`]: an upper bound on the airlight one light adds to a screen tile (light culling).
//! - [`reference`]: the reference integrator of the distance form; it uses no table.
//! - [`great_circle`]: running integrals `D_n(ψ)` of an intensity distribution over great circles.
//! - [`tail`]: the exact tail `R(a, T)` of the angular form and its baked 2-D table.
//!
//! The equations are in the project's `docs/airlight-math.md`, what brume does with them in
//! `docs/method.md`.

pub mod cull;
pub mod geometry;
pub mod great_circle;
pub mod paper;
pub mod phase;
pub mod quad;
pub mod reference;
pub mod tail;
pub mod vec3;

pub use geometry::RayLight;
pub use phase::Phase;
pub use tail::TailTable;
