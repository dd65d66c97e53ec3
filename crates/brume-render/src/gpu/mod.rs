//! Everything shared between the host and the shaders: the data layout ([`layout`]), the
//! per-frame data ([`frame_data`]), pass interfaces ([`interface`]) and how a shader is
//! compiled for a variant ([`program`]).

pub mod frame_data;
pub mod interface;
pub mod layout;
pub mod program;
