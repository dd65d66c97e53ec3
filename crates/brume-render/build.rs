//! Embeds every file of `shaders/` in the library (`shaders.rs` includes the generated list),
//! so that brume runs from anywhere and a new shader needs no entry by hand.
use std::fmt::Write as _;

fn main() {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../shaders");
    println!("cargo:rerun-if-changed={}", dir.display());
    let mut names: Vec<String> = std::fs::read_dir(&dir)
        .expect("the shaders/ folder")
        .map(|e| e.expect("a shader file").file_name().into_string().expect("shader names are UTF-8"))
        .collect();
    names.sort();
    let mut out = String::from("&[\n");
    for n in &names {
        let path = dir.join(n).canonicalize().expect("shader path");
        println!("cargo:rerun-if-changed={}", path.display());
        writeln!(out, "    ({n:?}, include_str!({:?})),", path.display().to_string()).unwrap();
    }
    out.push(']');
    let target = std::path::Path::new(&std::env::var("OUT_DIR").unwrap()).join("shader_sources.rs");
    std::fs::write(target, out).expect("write the shader list");
}
