//! Compositor frames in memory shared with the host's own Vulkan device (zero-copy,
//! `docs/compositor.md`): the host's surface radiance, its distances and the output, each a
//! buffer the host exported as a file descriptor (`VK_KHR_external_memory_fd`) and brume
//! imported. A frame slot copies from and to them on the device; nothing passes through host
//! memory.

use crate::error::{Error, Result};
use brume_vk::external::{ExternalBuffer, MemoryFd};
use brume_vk::{vk, Context};
use std::os::fd::{FromRawFd, OwnedFd};

/// What the host hands over: its device's identity and three shared allocations.
#[derive(Clone, Copy, Debug)]
pub struct HostMemory {
    /// `VkPhysicalDeviceIDProperties` of the host's device: memory is shared only within one
    /// physical device and driver.
    pub device_uuid: [u8; 16],
    pub driver_uuid: [u8; 16],
    /// RGBA32F surface radiance before attenuation, top row first (width × height × 16 bytes).
    pub surface: MemoryFd,
    /// f32 distance along each ray, metres, +inf for sky (width × height × 4 bytes).
    pub distance: MemoryFd,
    /// RGBA32F result (width × height × 16 bytes): R, G, B as `read` gives them; A = distance.
    pub output: MemoryFd,
}

impl HostMemory {
    /// Closes the three descriptors (brume owns them once handed over; see `SharedFrame::import`).
    pub fn close(&self) {
        close_descriptors([self.surface, self.distance, self.output]);
    }
}

/// Closes each valid descriptor of `fds`.
fn close_descriptors(fds: impl IntoIterator<Item = MemoryFd>) {
    for f in fds.into_iter().filter(|f| f.fd >= 0) {
        drop(unsafe { OwnedFd::from_raw_fd(f.fd) });
    }
}

/// The host's memory, imported.
pub struct SharedFrame {
    pub surface: ExternalBuffer,
    pub distance: ExternalBuffer,
    pub output: ExternalBuffer,
}

impl SharedFrame {
    /// Imports the host's memory for frames of `width` × `height`. Every descriptor belongs to
    /// brume from this call on, whatever its result: those not imported are closed.
    pub fn import(ctx: &Context, width: u32, height: u32, m: &HostMemory) -> Result<SharedFrame> {
        let mut fds = [m.surface, m.distance, m.output].map(|f| Some(f));
        let result = Self::import_each(ctx, width, height, m, &mut fds);
        close_descriptors(fds.into_iter().flatten());
        result
    }

    fn import_each(ctx: &Context, width: u32, height: u32, m: &HostMemory, fds: &mut [Option<MemoryFd>; 3]) -> Result<SharedFrame> {
        let own = ctx.info();
        if m.device_uuid != own.device_uuid || m.driver_uuid != own.driver_uuid {
            return Err(Error::Other(format!(
                "the host's memory comes from another device or driver than brume's ({}): share memory only within one physical \
                 device (compare VkPhysicalDeviceIDProperties::deviceUUID and driverUUID)",
                own.name
            )));
        }
        let pixels = width as u64 * height as u64;
        let usage_in = vk::BufferUsageFlags::TRANSFER_SRC;
        let usage_out = vk::BufferUsageFlags::TRANSFER_DST;
        let mut take = |k: usize, name: &str, bytes: u64, usage| -> Result<ExternalBuffer> {
            let memory = fds[k].expect("each descriptor is taken once");
            let b = ExternalBuffer::import(ctx, name, memory, bytes, usage).map_err(|e| Error::Other(e.to_string()))?;
            fds[k] = None;
            Ok(b)
        };
        Ok(SharedFrame {
            surface: take(0, "the host's shared surface", pixels * 16, usage_in)?,
            distance: take(1, "the host's shared distances", pixels * 4, usage_in)?,
            output: take(2, "the shared output", pixels * 16, usage_out)?,
        })
    }
}
