//! The on-disk cache of baked tables, so that the second start of a scene bakes nothing.
//!
//! One file per table, named by a hash of everything the table depends on (format version,
//! phase function and its parameter, grid). The file repeats those inputs and ends with a
//! checksum of all that precedes it; a file that is short, altered, of another version or for
//! other inputs is rebaked and replaced, never trusted. The folder is `BRUME_CACHE_DIR`, else
//! `$XDG_CACHE_HOME/brume`, else `~/.cache/brume`; `BRUME_CACHE_DIR=off` disables the cache.
//! FNV-1a is written here (ten lines) because the file names and checksums must be stable
//! across Rust releases, which `std`'s hasher does not promise.

use brume_tables::tail::{TailLayout, TailTable};
use brume_tables::Phase;
use std::path::{Path, PathBuf};

const MAGIC: &[u8; 8] = b"BRUMETBL";
/// Bump when the baking changes (tolerance, normaliser, layout meaning).
const FORMAT_VERSION: u32 = 3;

fn fnv1a(bytes: &[u8]) -> u64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for &b in bytes {
        h ^= b as u64;
        h = h.wrapping_mul(0x0100_0000_01b3);
    }
    h
}

/// Where cached tables live, or `None` when caching is off.
pub fn cache_dir() -> Option<PathBuf> {
    match std::env::var_os("BRUME_CACHE_DIR") {
        Some(v) if v.eq_ignore_ascii_case("off") => None,
        Some(v) if !v.is_empty() => Some(PathBuf::from(v)),
        _ => std::env::var_os("XDG_CACHE_HOME")
            .filter(|v| !v.is_empty())
            .map(|v| PathBuf::from(v).join("brume"))
            .or_else(|| std::env::var_os("HOME").map(|h| PathBuf::from(h).join(".cache/brume"))),
    }
}

/// The inputs a tail table depends on, as bytes.
fn key_bytes(phase: &Phase, layout: &TailLayout) -> Vec<u8> {
    let mut k = Vec::new();
    k.extend(FORMAT_VERSION.to_le_bytes());
    k.extend(phase.shader_id().to_le_bytes());
    k.extend(phase.g().to_le_bytes());
    for n in [layout.n_t as u64, layout.n_a as u64] {
        k.extend(n.to_le_bytes());
    }
    for x in [
        layout.ln_t_min,
        layout.ln_t_max,
        layout.rho_inner,
        layout.rho_outer,
        layout.ln_t_inner_lo,
        layout.ln_t_inner_hi,
        layout.ln_a_min,
        layout.ln_a_max,
    ] {
        k.extend(x.to_le_bytes());
    }
    k
}

pub fn file_for(dir: &Path, phase: &Phase, layout: &TailLayout) -> PathBuf {
    dir.join(format!("tail-{}-{:016x}.bin", phase.model_name(), fnv1a(&key_bytes(phase, layout))))
}

fn encode(table: &TailTable) -> Vec<u8> {
    let mut out = MAGIC.to_vec();
    out.extend(key_bytes(&table.phase, &table.layout));
    for v in &table.values {
        out.extend(v.to_le_bytes());
    }
    let sum = fnv1a(&out);
    out.extend(sum.to_le_bytes());
    out
}

/// Why a cache file was not used.
#[derive(Debug, PartialEq)]
pub enum Rejected {
    Missing,
    Corrupt(&'static str),
}

fn decode(bytes: &[u8], phase: &Phase, layout: &TailLayout) -> Result<TailTable, Rejected> {
    let key = key_bytes(phase, layout);
    let values = layout.n_t * layout.n_a;
    let expected = MAGIC.len() + key.len() + 4 * values + 8;
    if bytes.len() != expected {
        return Err(Rejected::Corrupt("wrong length"));
    }
    let (body, sum) = bytes.split_at(expected - 8);
    if fnv1a(body).to_le_bytes() != sum {
        return Err(Rejected::Corrupt("checksum mismatch"));
    }
    if &body[..8] != MAGIC || body[8..8 + key.len()] != key[..] {
        return Err(Rejected::Corrupt("made for other inputs or another version"));
    }
    let data = &body[8 + key.len()..];
    let values: Vec<f32> = data.chunks_exact(4).map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]])).collect();
    // The checksum catches accidents, not forgery: a file whose checksum was recomputed is
    // trusted (README, "Limits"), but never with values no bake can produce.
    if values.iter().any(|v| !v.is_finite()) {
        return Err(Rejected::Corrupt("non-finite values"));
    }
    Ok(TailTable { phase: *phase, layout: *layout, values })
}

pub fn load(path: &Path, phase: &Phase, layout: &TailLayout) -> Result<TailTable, Rejected> {
    let bytes = std::fs::read(path).map_err(|_| Rejected::Missing)?;
    decode(&bytes, phase, layout)
}

/// Writes atomically (temporary file, then rename); a failure only costs a rebake next time.
pub fn store(path: &Path, table: &TailTable) {
    let result = std::fs::create_dir_all(path.parent().expect("cache files are in a folder"))
        .map_err(|e| e.to_string())
        .and_then(|_| crate::output::write_atomically(path, &encode(table)).map_err(|e| e.to_string()));
    if let Err(e) = result {
        tracing::warn!("cannot write the table cache {}: {e}", path.display());
    }
}
