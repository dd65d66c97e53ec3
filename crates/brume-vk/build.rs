//! Debian's `libshaderc_combined.a` does not contain glslang and SPIRV-Tools (and Debian's
//! `libshaderc.so` lacks their symbols), so the static libraries Debian ships beside it are
//! linked here, in dependency order, with the crate's `prefer-static-linking` feature. Building
//! shaderc from source instead would cost about 15 minutes of 2 CI cores on every clean clone.
fn main() {
    let dir = std::env::var("SHADERC_LIB_DIR").unwrap_or_else(|_| "/usr/lib/x86_64-linux-gnu".into());
    println!("cargo:rustc-link-search=native={dir}");
    for lib in ["glslang", "MachineIndependent", "GenericCodeGen", "OSDependent", "OGLCompiler", "SPIRV", "SPIRV-Tools-opt", "SPIRV-Tools"]
    {
        if std::path::Path::new(&dir).join(format!("lib{lib}.a")).exists() {
            println!("cargo:rustc-link-lib=static={lib}");
        }
    }
    println!("cargo:rustc-link-lib=dylib=stdc++");
    println!("cargo:rerun-if-env-changed=SHADERC_LIB_DIR");
}
