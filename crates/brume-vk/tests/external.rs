//! Memory shared between two Vulkan instances in one process (`VK_KHR_external_memory_fd`): what
//! one writes, the other reads, and what the other writes back, the first sees.

use brume_vk::external::{acquire_from_external, release_to_external, ExternalBuffer, MemoryFd};
use brume_vk::{vk, Buffer, Context, ContextOptions, MemoryLocation};

#[test]
fn memory_exported_by_one_instance_is_read_and_written_by_another() {
    let host = Context::new(&ContextOptions::validated()).expect("host context");
    let brume = Context::new(&ContextOptions::validated()).expect("second context");
    assert!(host.external_memory_fd() && brume.external_memory_fd(), "lavapipe exposes VK_KHR_external_memory_fd");
    assert_eq!(host.info().device_uuid, brume.info().device_uuid);
    let n = 4096usize;
    let usage = vk::BufferUsageFlags::TRANSFER_SRC | vk::BufferUsageFlags::TRANSFER_DST;
    let (shared, fd) = ExternalBuffer::export_host_visible(&host, "shared", (n * 4) as u64, usage).unwrap();
    let pattern: Vec<u32> = (0..n as u32).map(|i| i.wrapping_mul(2654435761)).collect();
    shared.with_mapped(|bytes| bytes.copy_from_slice(bytemuck::cast_slice(&pattern))).unwrap();
    let imported = ExternalBuffer::import(&brume, "imported", fd, (n * 4) as u64, usage).unwrap();
    let readback = Buffer::new(&brume, "readback", (n * 4) as u64, vk::BufferUsageFlags::TRANSFER_DST, MemoryLocation::GpuToCpu).unwrap();
    let family = brume.queue_family();
    brume
        .one_shot(|d, cb| unsafe {
            acquire_from_external(d, cb, imported.raw(), family, vk::PipelineStageFlags::TRANSFER);
            d.cmd_copy_buffer(cb, imported.raw(), readback.raw(), &[vk::BufferCopy { src_offset: 0, dst_offset: 0, size: (n * 4) as u64 }]);
            // And write back into the shared memory: the host must see it.
            d.cmd_fill_buffer(cb, imported.raw(), 0, 16, 0xdead_beef);
            release_to_external(d, cb, imported.raw(), family, vk::PipelineStageFlags::TRANSFER);
            brume_vk::buffer::barrier_to_host(d, cb, vk::PipelineStageFlags::TRANSFER, vk::AccessFlags::TRANSFER_WRITE);
        })
        .unwrap();
    assert_eq!(readback.read::<u32>(n).unwrap(), pattern);
    let seen: Vec<u32> = shared.with_mapped(|bytes| bytemuck::cast_slice::<u8, u32>(&bytes[..16]).to_vec()).unwrap();
    assert_eq!(seen, vec![0xdead_beef; 4]);
    for ctx in [&host, &brume] {
        assert_eq!(ctx.validation_errors(), 0, "{:#?}", ctx.validation_messages());
    }
}

#[test]
fn bad_imports_are_refused_and_leave_the_descriptor_to_the_caller() {
    let ctx = Context::new(&ContextOptions::validated()).unwrap();
    let usage = vk::BufferUsageFlags::TRANSFER_SRC;
    let (_shared, fd) = ExternalBuffer::export_host_visible(&ctx, "shared", 1024, usage).unwrap();
    let small = ExternalBuffer::import(&ctx, "too big", fd, 4096, usage).err().expect("refused").to_string();
    assert!(small.contains("4096 are needed"), "{small}");
    let wrong_type = MemoryFd { memory_type_index: 31, ..fd };
    assert!(ExternalBuffer::import(&ctx, "type", wrong_type, 1024, usage).is_err());
    assert!(ExternalBuffer::import(&ctx, "fd", MemoryFd { fd: -1, ..fd }, 1024, usage).is_err());
    // The descriptor is still the caller's: a good import takes it.
    let ok = ExternalBuffer::import(&ctx, "ok", fd, 1024, usage);
    assert!(ok.is_ok(), "{:?}", ok.err());
    assert_eq!(ctx.validation_errors(), 0, "{:#?}", ctx.validation_messages());
}
