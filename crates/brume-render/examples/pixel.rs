//! Prints the layers of one pixel of two EXRs (debugging aid): `pixel A.exr B.exr INDEX`.
fn main() {
    let a: Vec<String> = std::env::args().collect();
    let k: usize = a[3].parse().expect("pixel index");
    for p in [&a[1], &a[2]] {
        let f = brume_render::exr_io::read(std::path::Path::new(p)).expect("exr");
        println!("{p}: radiance {:?} surface {:?} airlight {:?} depth {}", f.radiance[k], f.surface[k], f.airlight[k], f.depth[k]);
    }
}
