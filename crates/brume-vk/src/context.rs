//! The logical device and what every pass needs from it: one queue that does graphics, compute
//! and transfer, a command pool, the memory allocator, and the validation log.

use crate::error::{Error, Result};
use crate::instance::{self, InstanceBundle, ValidationLog};
use crate::physical_device::{self, DeviceInfo};
use ash::vk;
use gpu_allocator::vulkan::{Allocator, AllocatorCreateDesc};
use std::mem::ManuallyDrop;
use std::sync::Mutex;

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
}

impl Default for ContextOptions {
    /// Validation from `BRUME_VALIDATION` (`1`: required, `0`: off), else on in debug builds when
    /// installed; device from `BRUME_DEVICE`.
    fn default() -> Self {
        let validation = match std::env::var("BRUME_VALIDATION").as_deref() {
            Ok("1") => Validation::Required,
            Ok("0") => Validation::Off,
            _ if cfg!(debug_assertions) => Validation::IfAvailable,
            _ => Validation::Off,
        };
        let device = std::env::var("BRUME_DEVICE").ok().filter(|s| !s.is_empty());
        ContextOptions { validation, device }
    }
}

pub struct Context {
    pub entry: ash::Entry,
    pub instance: ash::Instance,
    pub physical_device: vk::PhysicalDevice,
    pub info: DeviceInfo,
    pub device: ash::Device,
    pub queue: vk::Queue,
    pub queue_family: u32,
    pub command_pool: vk::CommandPool,
    pub allocator: ManuallyDrop<Mutex<Allocator>>,
    debug: Option<(ash::ext::debug_utils::Instance, vk::DebugUtilsMessengerEXT)>,
    validation_log: Box<ValidationLog>,
    pub validation_enabled: bool,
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
        let validation_log = Box::new(ValidationLog::default());
        let InstanceBundle { instance, debug } = instance::create_instance(&entry, validate, &*validation_log as *const ValidationLog)?;
        let destroy_instance = |instance: &ash::Instance, debug: &Option<(ash::ext::debug_utils::Instance, vk::DebugUtilsMessengerEXT)>| unsafe {
            if let Some((loader, messenger)) = debug {
                loader.destroy_debug_utils_messenger(*messenger, None);
            }
            instance.destroy_instance(None);
        };
        let chosen = physical_device::list(&instance).and_then(|list| physical_device::choose(&list, options.device.as_deref()));
        let (physical_device, info) = match chosen {
            Ok(c) => c,
            Err(e) => {
                destroy_instance(&instance, &debug);
                return Err(e);
            }
        };
        let families = unsafe { instance.get_physical_device_queue_family_properties(physical_device) };
        let wanted = vk::QueueFlags::GRAPHICS | vk::QueueFlags::COMPUTE;
        let Some(queue_family) = families.iter().position(|f| f.queue_flags.contains(wanted) && f.timestamp_valid_bits > 0) else {
            destroy_instance(&instance, &debug);
            return Err(Error::Other(format!("device {:?} has no queue for graphics and compute with timestamps", info.name)));
        };
        let queue_family = queue_family as u32;
        let priorities = [1.0f32];
        let queue_info = [vk::DeviceQueueCreateInfo::default().queue_family_index(queue_family).queue_priorities(&priorities)];
        let device_info = vk::DeviceCreateInfo::default().queue_create_infos(&queue_info);
        let device = match unsafe { instance.create_device(physical_device, &device_info, None) } {
            Ok(d) => d,
            Err(e) => {
                destroy_instance(&instance, &debug);
                return Err(e.into());
            }
        };
        let queue = unsafe { device.get_device_queue(queue_family, 0) };
        let pool_info =
            vk::CommandPoolCreateInfo::default().queue_family_index(queue_family).flags(vk::CommandPoolCreateFlags::RESET_COMMAND_BUFFER);
        let command_pool = unsafe { device.create_command_pool(&pool_info, None) }?;
        let allocator = Allocator::new(&AllocatorCreateDesc {
            instance: instance.clone(),
            device: device.clone(),
            physical_device,
            debug_settings: Default::default(),
            buffer_device_address: false,
            allocation_sizes: Default::default(),
        })?;
        tracing::info!(
            "Vulkan device: {} ({}, Vulkan {}), validation {}",
            info.name,
            info.kind_name(),
            info.api_string(),
            if validate { "on" } else { "off" }
        );
        Ok(Context {
            entry,
            instance,
            physical_device,
            info,
            device,
            queue,
            queue_family,
            command_pool,
            allocator: ManuallyDrop::new(Mutex::new(allocator)),
            debug,
            validation_log,
            validation_enabled: validate,
        })
    }

    /// Number of validation errors reported so far.
    pub fn validation_errors(&self) -> usize {
        self.validation_log.error_count()
    }

    /// The text of the validation errors reported so far.
    pub fn validation_messages(&self) -> Vec<String> {
        self.validation_log.messages.lock().map(|m| m.clone()).unwrap_or_default()
    }

    pub fn allocate_command_buffer(&self) -> Result<vk::CommandBuffer> {
        let info = vk::CommandBufferAllocateInfo::default()
            .command_pool(self.command_pool)
            .level(vk::CommandBufferLevel::PRIMARY)
            .command_buffer_count(1);
        Ok(unsafe { self.device.allocate_command_buffers(&info) }?[0])
    }

    /// Records `record` into a fresh command buffer, submits it and waits for it to finish.
    pub fn one_shot<F: FnOnce(&ash::Device, vk::CommandBuffer)>(&self, record: F) -> Result<()> {
        let cb = self.allocate_command_buffer()?;
        let result = (|| {
            let begin = vk::CommandBufferBeginInfo::default().flags(vk::CommandBufferUsageFlags::ONE_TIME_SUBMIT);
            unsafe { self.device.begin_command_buffer(cb, &begin) }?;
            record(&self.device, cb);
            unsafe { self.device.end_command_buffer(cb) }?;
            self.submit_and_wait(cb)
        })();
        unsafe { self.device.free_command_buffers(self.command_pool, &[cb]) };
        result
    }

    /// Submits a recorded command buffer and blocks until the GPU is done with it.
    pub fn submit_and_wait(&self, cb: vk::CommandBuffer) -> Result<()> {
        let fence = unsafe { self.device.create_fence(&vk::FenceCreateInfo::default(), None) }?;
        let cbs = [cb];
        let submit = [vk::SubmitInfo::default().command_buffers(&cbs)];
        let result = unsafe { self.device.queue_submit(self.queue, &submit, fence) }
            .and_then(|_| unsafe { self.device.wait_for_fences(&[fence], true, u64::MAX) });
        unsafe { self.device.destroy_fence(fence, None) };
        Ok(result?)
    }
}

impl Drop for Context {
    fn drop(&mut self) {
        unsafe {
            let _ = self.device.device_wait_idle();
            // The allocator must go before the device it allocates from.
            ManuallyDrop::drop(&mut self.allocator);
            self.device.destroy_command_pool(self.command_pool, None);
            self.device.destroy_device(None);
            if let Some((loader, messenger)) = &self.debug {
                loader.destroy_debug_utils_messenger(*messenger, None);
            }
            self.instance.destroy_instance(None);
        }
    }
}
