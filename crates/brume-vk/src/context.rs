//! What every pass needs from the device: one queue that does graphics, compute and transfer,
//! a command pool, and one-shot submits. The device itself (and the allocator) is shared with
//! every object made from it (`device.rs`); nothing here is public but through methods.

use crate::command::CommandPool;
use crate::device::Device;
use crate::error::{Error, Result};
use crate::instance::{self, InstanceBundle, ValidationLog};
use crate::physical_device::{self, DeviceInfo, DeviceLimits};
use ash::vk;
use gpu_allocator::vulkan::{Allocator, AllocatorCreateDesc};
use std::sync::Arc;

/// Whether to load the Khronos validation layer.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Validation {
    Off,
    /// On if the layer is installed (debug builds by default).
    IfAvailable,
    /// On, and an error if the layer is missing (tests).
    Required,
}

#[derive(Clone, Debug)]
pub struct ContextOptions {
    pub validation: Validation,
    /// Case-insensitive substring of the device name.
    pub device: Option<String>,
    /// Fault injection for tests: every Vulkan object after this many fails to be created, so
    /// that a test can check that a build failing at any point leaks nothing.
    pub fail_after_objects: Option<usize>,
    /// Where validation messages go; by default a log of the context's own. A test passes its
    /// own to read it after the device is gone (the layer reports objects never destroyed when
    /// the device is), also when building failed half-way.
    pub validation_log: Option<Arc<ValidationLog>>,
}

impl ContextOptions {
    /// The validation layer required (an error if missing), the default device: what tests use.
    pub fn validated() -> ContextOptions {
        ContextOptions { validation: Validation::Required, device: None, fail_after_objects: None, validation_log: None }
    }

    /// Validation from `BRUME_VALIDATION` (`1`, `yes`, `true`, `on`: required; `0`, `no`, `false`,
    /// `off`: off), else on in debug builds when
    /// installed; device from `BRUME_DEVICE`. Any other value of `BRUME_VALIDATION` is an error.
    pub fn from_env() -> Result<ContextOptions> {
        let value = std::env::var("BRUME_VALIDATION").map(|v| v.to_ascii_lowercase());
        let validation = match value.as_deref() {
            Ok("1" | "yes" | "true" | "on") => Validation::Required,
            Ok("0" | "no" | "false" | "off") => Validation::Off,
            Ok("") | Err(std::env::VarError::NotPresent) => {
                if cfg!(debug_assertions) {
                    Validation::IfAvailable
                } else {
                    Validation::Off
                }
            }
            Ok(other) => {
                return Err(Error::Other(format!(
                    "BRUME_VALIDATION={other:?} is not understood; use 1 (validation layer required) or 0 (off); yes/no, true/false and on/off also work"
                )))
            }
            Err(std::env::VarError::NotUnicode(v)) => {
                return Err(Error::Other(format!("BRUME_VALIDATION={v:?} is not understood; use 1 or 0")))
            }
        };
        let device = std::env::var("BRUME_DEVICE").ok().filter(|s| !s.is_empty());
        Ok(ContextOptions { validation, device, fail_after_objects: None, validation_log: None })
    }
}

impl Default for ContextOptions {
    /// As [`ContextOptions::from_env`], with an unreadable `BRUME_VALIDATION` taken as unset
    /// (the command line calls `from_env` itself and reports it).
    fn default() -> Self {
        ContextOptions::from_env().unwrap_or(ContextOptions {
            validation: if cfg!(debug_assertions) { Validation::IfAvailable } else { Validation::Off },
            device: std::env::var("BRUME_DEVICE").ok().filter(|s| !s.is_empty()),
            fail_after_objects: None,
            validation_log: None,
        })
    }
}

pub struct Context {
    device: Arc<Device>,
    queue: vk::Queue,
    queue_family: u32,
    pool: CommandPool,
    /// `VK_KHR_external_memory_fd` is enabled.
    external_memory_fd: bool,
}

/// Lists the devices the loader sees (for `brume devices`).
pub fn list_devices() -> Result<Vec<DeviceInfo>> {
    let entry = instance::load_entry()?;
    let log = ValidationLog::default();
    let bundle = instance::create_instance(&entry, false, &log)?;
    let list = physical_device::list(&bundle.instance);
    unsafe { bundle.instance.destroy_instance(None) };
    Ok(list?.into_iter().map(|(_, d)| d).collect())
}

impl Context {
    pub fn new(options: &ContextOptions) -> Result<Context> {
        let entry = instance::load_entry()?;
        let validate = match options.validation {
            Validation::Off => false,
            Validation::IfAvailable => instance::validation_layer_available(&entry),
            Validation::Required => {
                if !instance::validation_layer_available(&entry) {
                    return Err(Error::NoValidationLayer);
                }
                true
            }
        };
        let validation_log = options.validation_log.clone().unwrap_or_default();
        let InstanceBundle { instance, debug } = instance::create_instance(&entry, validate, Arc::as_ptr(&validation_log))?;
        // Until the Device owns them, the instance and messenger are destroyed here on failure.
        let fail = |e: Error| {
            unsafe {
                if let Some((loader, messenger)) = &debug {
                    loader.destroy_debug_utils_messenger(*messenger, None);
                }
                instance.destroy_instance(None);
            }
            e
        };
        let (physical_device, info) =
            match physical_device::list(&instance).and_then(|list| physical_device::choose(&list, options.device.as_deref())) {
                Ok(c) => c,
                Err(e) => return Err(fail(e)),
            };
        let families = unsafe { instance.get_physical_device_queue_family_properties(physical_device) };
        let wanted = vk::QueueFlags::GRAPHICS | vk::QueueFlags::COMPUTE;
        let Some(queue_family) = families.iter().position(|f| f.queue_flags.contains(wanted) && f.timestamp_valid_bits > 0) else {
            return Err(fail(Error::Other(format!("device {:?} has no queue for graphics and compute with timestamps", info.name))));
        };
        let queue_family = queue_family as u32;
        let mut v12 = vk::PhysicalDeviceVulkan12Features::default();
        let mut features = vk::PhysicalDeviceFeatures2::default().push_next(&mut v12);
        unsafe { instance.get_physical_device_features2(physical_device, &mut features) };
        if v12.timeline_semaphore == vk::FALSE {
            return Err(fail(Error::Other(format!(
                "device {:?} has no timeline semaphores (a Vulkan 1.2 feature brume's frame ring needs)",
                info.name
            ))));
        }
        let limits = physical_device::limits(&instance, physical_device);
        let priorities = [1.0f32];
        let queue_info = [vk::DeviceQueueCreateInfo::default().queue_family_index(queue_family).queue_priorities(&priorities)];
        let mut enable12 = vk::PhysicalDeviceVulkan12Features::default().timeline_semaphore(true);
        // Memory shared with a host's own Vulkan device (compositor mode's zero-copy import), where
        // the device can.
        let available = unsafe { instance.enumerate_device_extension_properties(physical_device) }.unwrap_or_default();
        let external_memory_fd =
            available.iter().any(|e| e.extension_name_as_c_str().is_ok_and(|n| n == ash::khr::external_memory_fd::NAME));
        let extensions: Vec<*const std::ffi::c_char> =
            if external_memory_fd { vec![ash::khr::external_memory_fd::NAME.as_ptr()] } else { vec![] };
        let device_info =
            vk::DeviceCreateInfo::default().queue_create_infos(&queue_info).enabled_extension_names(&extensions).push_next(&mut enable12);
        let device = match unsafe { instance.create_device(physical_device, &device_info, None) } {
            Ok(d) => d,
            Err(e) => return Err(fail(e.into())),
        };
        let allocator = match Allocator::new(&AllocatorCreateDesc {
            instance: instance.clone(),
            device: device.clone(),
            physical_device,
            debug_settings: Default::default(),
            buffer_device_address: false,
            allocation_sizes: Default::default(),
        }) {
            Ok(a) => a,
            Err(e) => {
                unsafe { device.destroy_device(None) };
                return Err(fail(e.into()));
            }
        };
        tracing::info!(
            "Vulkan device: {} ({}, Vulkan {}), validation {}",
            info.name,
            info.kind_name(),
            info.api_string(),
            if validate { "on" } else { "off" }
        );
        let queue = unsafe { device.get_device_queue(queue_family, 0) };
        let device = Arc::new(Device::new(
            entry,
            instance,
            debug,
            validation_log,
            validate,
            physical_device,
            info,
            limits,
            device,
            allocator,
            options.fail_after_objects,
        ));
        let pool = CommandPool::new(&device, queue_family)?;
        Ok(Context { device, queue, queue_family, pool, external_memory_fd })
    }

    /// The logical device, for recording commands.
    pub fn device(&self) -> &ash::Device {
        self.device.raw()
    }

    /// The shared device handle that resources keep alive.
    pub fn shared(&self) -> &Arc<Device> {
        &self.device
    }

    pub fn info(&self) -> &DeviceInfo {
        &self.device.info
    }

    pub fn limits(&self) -> &DeviceLimits {
        &self.device.limits
    }

    pub fn queue(&self) -> vk::Queue {
        self.queue
    }

    /// Whether memory can be imported from (and exported to) another Vulkan device or instance
    /// as a file descriptor (`VK_KHR_external_memory_fd`).
    pub fn external_memory_fd(&self) -> bool {
        self.external_memory_fd
    }

    pub fn queue_family(&self) -> u32 {
        self.queue_family
    }

    pub fn instance(&self) -> &ash::Instance {
        &self.device.instance
    }

    pub fn entry(&self) -> &ash::Entry {
        &self.device.entry
    }

    pub fn physical_device(&self) -> vk::PhysicalDevice {
        self.device.physical_device
    }

    pub fn validation_enabled(&self) -> bool {
        self.device.validation_enabled
    }

    /// Number of validation errors reported so far.
    pub fn validation_errors(&self) -> usize {
        self.device.validation_log().error_count()
    }

    /// The text of the validation errors reported so far.
    pub fn validation_messages(&self) -> Vec<String> {
        self.device.validation_log().messages()
    }

    /// The validation log, which outlives the device: the layer's report of objects that were
    /// never destroyed comes when the device is.
    pub fn validation_log(&self) -> Arc<ValidationLog> {
        self.device.validation_log().clone()
    }

    pub fn command_pool(&self) -> &CommandPool {
        &self.pool
    }

    pub fn allocate_command_buffer(&self) -> Result<crate::command::CommandBuffer> {
        self.pool.allocate()
    }

    /// Records `record` into a fresh command buffer, submits it and waits for it to finish.
    pub fn one_shot<F: FnOnce(&ash::Device, vk::CommandBuffer)>(&self, record: F) -> Result<()> {
        let cb = self.allocate_command_buffer()?;
        let begin = vk::CommandBufferBeginInfo::default().flags(vk::CommandBufferUsageFlags::ONE_TIME_SUBMIT);
        unsafe { self.device().begin_command_buffer(cb.raw(), &begin) }?;
        record(self.device(), cb.raw());
        unsafe { self.device().end_command_buffer(cb.raw()) }?;
        self.submit_and_wait(cb.raw())
    }

    /// Submits a recorded command buffer and blocks until the GPU is done with it.
    pub fn submit_and_wait(&self, cb: vk::CommandBuffer) -> Result<()> {
        let fence = crate::device::create(&self.device, "fence", |d| unsafe { d.create_fence(&vk::FenceCreateInfo::default(), None) })?;
        let cbs = [cb];
        let submit = [vk::SubmitInfo::default().command_buffers(&cbs)];
        let result = unsafe { self.device().queue_submit(self.queue, &submit, fence) }
            .and_then(|_| unsafe { self.device().wait_for_fences(&[fence], true, u64::MAX) });
        unsafe { self.device().destroy_fence(fence, None) };
        Ok(result?)
    }
}

impl Drop for Context {
    fn drop(&mut self) {
        // Nothing recorded on this queue may still run when the objects it uses go.
        unsafe {
            let _ = self.device().queue_wait_idle(self.queue);
        }
    }
}
