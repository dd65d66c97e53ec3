//! Zero-copy through the C ABI (issue 11, item 4): a host with its own Vulkan instance in the
//! same process shares its memory as file descriptors; brume's frame on it equals
//! `brume_composite` of the same data. One test, so that no other test of this binary opens
//! descriptors while it checks which were closed.

use brume::*;
use brume_vk::external::{ExternalBuffer, MemoryFd};
use brume_vk::vk;
use std::ffi::{CStr, CString};
use std::path::Path;

fn message() -> String {
    unsafe { CStr::from_ptr(brume_last_error()) }.to_string_lossy().into_owned()
}

fn is_open(fd: i32) -> bool {
    Path::new(&format!("/proc/self/fd/{fd}")).exists()
}

fn shared(m: &MemoryFd) -> BrumeSharedMemory {
    BrumeSharedMemory { fd: m.fd, memory_type_index: m.memory_type_index, size: m.size }
}

#[test]
fn a_host_s_shared_memory_gives_the_composite_of_its_data() {
    std::env::set_var("BRUME_VALIDATION", "1");
    let scene = CString::new(Path::new(env!("CARGO_MANIFEST_DIR")).join("../../tests/scenes/light-ahead.toml").to_str().unwrap()).unwrap();
    let options = BrumeOpenOptions {
        struct_size: std::mem::size_of::<BrumeOpenOptions>() as u32,
        mode: BRUME_MODE_COMPOSITOR,
        frames_in_flight: 2,
        light_capacity: 0,
        pixel_records: 0,
    };
    let mut r = std::ptr::null_mut();
    assert_eq!(unsafe { brume_open_with(scene.as_ptr(), &options, &mut r) }, BRUME_OK, "{}", message());
    let (mut w, mut h) = (0, 0);
    assert_eq!(unsafe { brume_size(r, &mut w, &mut h) }, BRUME_OK);
    let n = (w * h) as usize;
    let host = brume_vk::Context::new(&brume_vk::ContextOptions::validated()).expect("the host's Vulkan instance");
    let usage = vk::BufferUsageFlags::TRANSFER_SRC | vk::BufferUsageFlags::TRANSFER_DST;
    let export = |bytes: usize| ExternalBuffer::export_host_visible(&host, "host memory", bytes as u64, usage).unwrap();
    let surface: Vec<f32> = (0..n * 4).map(|k| if k % 4 == 3 { 1.0 } else { (k % 29) as f32 * 0.03 }).collect();
    let distance: Vec<f32> = (0..n).map(|p| if p % 23 == 0 { f32::INFINITY } else { 3.0 + (p % 71) as f32 }).collect();
    let (s, s_fd) = export(n * 16);
    let (d, d_fd) = export(n * 4);
    let (o, o_fd) = export(n * 16);
    s.with_mapped(|b| b.copy_from_slice(bytemuck::cast_slice(&surface))).unwrap();
    d.with_mapped(|b| b.copy_from_slice(bytemuck::cast_slice(&distance))).unwrap();
    let info = host.info();
    let memory = BrumeHostMemory {
        struct_size: std::mem::size_of::<BrumeHostMemory>() as u32,
        device_uuid: info.device_uuid,
        driver_uuid: info.driver_uuid,
        surface: shared(&s_fd),
        distance: shared(&d_fd),
        output: shared(&o_fd),
    };
    let mut id = u32::MAX;
    assert_eq!(unsafe { brume_import_host_memory(r, &memory, &mut id) }, BRUME_OK, "{}", message());
    let mut ticket = 0;
    assert_eq!(unsafe { brume_submit_composite_shared(r, id, &mut ticket) }, BRUME_OK, "{}", message());
    assert_eq!(unsafe { brume_wait(r, ticket) }, BRUME_OK, "{}", message());
    let out: Vec<f32> = o.with_mapped(|b| bytemuck::cast_slice::<u8, f32>(b).to_vec()).unwrap();
    let mut copied = vec![0.0f32; n * 4];
    assert_eq!(unsafe { brume_composite(r, surface.as_ptr(), distance.as_ptr(), copied.as_mut_ptr(), n * 4) }, BRUME_OK);
    for p in 0..n {
        assert_eq!(out[p * 4..p * 4 + 3], copied[p * 4..p * 4 + 3], "pixel {p}: shared memory and copies differ");
        assert_eq!(out[p * 4 + 3], distance[p]);
    }

    // Refused, each with a message; the descriptors handed over are closed.
    let fresh = || {
        let (a, b, c) = (export(n * 16), export(n * 4), export(n * 16));
        let m = BrumeHostMemory { surface: shared(&a.1), distance: shared(&b.1), output: shared(&c.1), ..memory };
        (m, [a.1.fd, b.1.fd, c.1.fd], (a.0, b.0, c.0))
    };
    let (m, fds, _keep) = fresh();
    assert!(fds.iter().all(|&f| is_open(f)));
    assert_eq!(unsafe { brume_import_host_memory(r, &m, std::ptr::null_mut()) }, BRUME_INVALID_ARGUMENT);
    assert!(message().contains("id is NULL"), "{}", message());
    assert!(fds.iter().all(|&f| !is_open(f)), "a refused import closes the descriptors it was given");
    let (mut m, fds, _keep) = fresh();
    m.device_uuid[0] ^= 0xff;
    assert_eq!(unsafe { brume_import_host_memory(r, &m, &mut id) }, BRUME_FAILED);
    assert!(message().contains("another device or driver"), "{}", message());
    assert!(fds.iter().all(|&f| !is_open(f)));
    let (mut m, _, _keep) = fresh();
    m.struct_size = 8;
    assert_eq!(unsafe { brume_import_host_memory(r, &m, &mut id) }, BRUME_INVALID_ARGUMENT);
    assert!(message().contains("sizeof(BrumeHostMemory)"), "{}", message());
    assert_eq!(unsafe { brume_import_host_memory(r, std::ptr::null(), &mut id) }, BRUME_INVALID_ARGUMENT);
    assert_eq!(unsafe { brume_submit_composite_shared(r, 99, &mut ticket) }, BRUME_FAILED);
    assert!(message().contains("no host memory 99"), "{}", message());
    assert_eq!(unsafe { brume_wait(r, 12345) }, BRUME_FAILED);
    assert_eq!(unsafe { brume_wait(std::ptr::null_mut(), 1) }, BRUME_INVALID_ARGUMENT);
    // Still usable.
    assert_eq!(unsafe { brume_submit_composite_shared(r, id, &mut ticket) }, BRUME_OK, "{}", message());
    assert_eq!(unsafe { brume_wait(r, ticket) }, BRUME_OK, "{}", message());
    unsafe { brume_close(r) };
    assert_eq!(host.validation_errors(), 0, "{:#?}", host.validation_messages());
}
