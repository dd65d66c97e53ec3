//! The logical device and everything that must outlive every object made from it: the loader,
//! the instance, the validation messenger and its log, and the memory allocator.
//!
//! Every resource of this crate (buffer, image, pipeline, …) holds an `Arc<Device>` and
//! destroys itself on `Drop`, so teardown order is automatic: the device goes when the last
//! object made from it has gone, and an error half-way through building something leaks
//! nothing (the objects built so far are dropped on the `?`).

use crate::error::{Error, Result};
use crate::instance::ValidationLog;
use crate::physical_device::{DeviceInfo, DeviceLimits};
use ash::vk;
use gpu_allocator::vulkan::Allocator;
use std::mem::ManuallyDrop;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::{Arc, Mutex, MutexGuard};

pub struct Device {
    pub(crate) entry: ash::Entry,
    pub(crate) instance: ash::Instance,
    pub(crate) physical_device: vk::PhysicalDevice,
    pub(crate) info: DeviceInfo,
    pub(crate) limits: DeviceLimits,
    pub(crate) device: ash::Device,
    allocator: ManuallyDrop<Mutex<Allocator>>,
    debug: Option<(ash::ext::debug_utils::Instance, vk::DebugUtilsMessengerEXT)>,
    /// Shared with whoever asks (tests read it after the device is gone: the layer's leak
    /// report comes at `vkDestroyDevice`).
    validation_log: Arc<ValidationLog>,
    pub(crate) validation_enabled: bool,
    /// Fault injection for the leak test: objects that may still be created before creation
    /// fails (`usize::MAX`: never).
    objects_left: AtomicUsize,
}

impl Device {
    #[allow(clippy::too_many_arguments)]
    pub(crate) fn new(
        entry: ash::Entry,
        instance: ash::Instance,
        debug: Option<(ash::ext::debug_utils::Instance, vk::DebugUtilsMessengerEXT)>,
        validation_log: Arc<ValidationLog>,
        validation_enabled: bool,
        physical_device: vk::PhysicalDevice,
        info: DeviceInfo,
        limits: DeviceLimits,
        device: ash::Device,
        allocator: Allocator,
        fail_after_objects: Option<usize>,
    ) -> Device {
        Device {
            entry,
            instance,
            physical_device,
            info,
            limits,
            device,
            allocator: ManuallyDrop::new(Mutex::new(allocator)),
            debug,
            validation_log,
            validation_enabled,
            objects_left: AtomicUsize::new(fail_after_objects.unwrap_or(usize::MAX)),
        }
    }

    pub fn raw(&self) -> &ash::Device {
        &self.device
    }

    pub(crate) fn allocator(&self) -> MutexGuard<'_, Allocator> {
        // A panic while holding the lock cannot leave the allocator half-updated in a way that
        // matters for freeing, so a poisoned lock is taken over.
        self.allocator.lock().unwrap_or_else(|p| p.into_inner())
    }

    /// Called before creating any object: fails once the injected fault budget is spent.
    pub(crate) fn may_create(&self, what: &str) -> Result<()> {
        let left = self.objects_left.load(Ordering::SeqCst);
        if left == usize::MAX {
            return Ok(());
        }
        if left == 0 {
            return Err(Error::InjectedFault(what.to_string()));
        }
        self.objects_left.store(left - 1, Ordering::SeqCst);
        Ok(())
    }

    pub(crate) fn validation_log(&self) -> &Arc<ValidationLog> {
        &self.validation_log
    }
}

impl Drop for Device {
    fn drop(&mut self) {
        unsafe {
            let _ = self.device.device_wait_idle();
            // The allocator frees its memory blocks: it must go before the device.
            ManuallyDrop::drop(&mut self.allocator);
            self.device.destroy_device(None);
            self.validation_log.mark_device_destroyed();
            if let Some((loader, messenger)) = &self.debug {
                loader.destroy_debug_utils_messenger(*messenger, None);
            }
            self.instance.destroy_instance(None);
        }
    }
}

/// Creates a `vk` handle after the fault check, or fails with what it is.
pub(crate) fn create<T>(device: &Device, what: &str, make: impl FnOnce(&ash::Device) -> ash::prelude::VkResult<T>) -> Result<T> {
    device.may_create(what)?;
    make(&device.device).map_err(|e| Error::Create { what: what.to_string(), result: e })
}
