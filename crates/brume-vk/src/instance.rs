//! Loader, instance and validation messages.

use crate::error::{Error, Result};
use ash::vk;
use std::ffi::{c_void, CStr};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Mutex;

const VALIDATION_LAYER: &CStr = c"VK_LAYER_KHRONOS_validation";

/// Loads `libvulkan.so.1` (or the file named by `BRUME_VULKAN_LOADER`, for loaders outside the
/// default search path).
pub fn load_entry() -> Result<ash::Entry> {
    let result = match std::env::var_os("BRUME_VULKAN_LOADER") {
        Some(path) => unsafe { ash::Entry::load_from(&path) },
        None => unsafe { ash::Entry::load() },
    };
    result.map_err(|e| Error::NoLoader(e.to_string()))
}

pub fn validation_layer_available(entry: &ash::Entry) -> bool {
    let layers = unsafe { entry.enumerate_instance_layer_properties() }.unwrap_or_default();
    layers.iter().any(|l| l.layer_name_as_c_str().map(|n| n == VALIDATION_LAYER).unwrap_or(false))
}

/// Every validation message goes to the log; errors are also counted and kept, so that a test
/// can fail on them.
#[derive(Default)]
pub struct ValidationLog {
    errors: AtomicUsize,
    messages: Mutex<Vec<String>>,
    /// Set when the device logging here was destroyed (after which the layer has reported
    /// every object left behind).
    device_destroyed: std::sync::atomic::AtomicBool,
}

impl std::fmt::Debug for ValidationLog {
    fn fmt(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
        write!(f, "ValidationLog({} errors)", self.error_count())
    }
}

impl ValidationLog {
    pub fn error_count(&self) -> usize {
        self.errors.load(Ordering::SeqCst)
    }

    pub fn device_destroyed(&self) -> bool {
        self.device_destroyed.load(Ordering::SeqCst)
    }

    pub(crate) fn mark_device_destroyed(&self) {
        self.device_destroyed.store(true, Ordering::SeqCst)
    }

    /// The text of every error reported so far.
    pub fn messages(&self) -> Vec<String> {
        self.messages.lock().map(|m| m.clone()).unwrap_or_default()
    }
}

unsafe extern "system" fn on_validation_message(
    severity: vk::DebugUtilsMessageSeverityFlagsEXT,
    _types: vk::DebugUtilsMessageTypeFlagsEXT,
    data: *const vk::DebugUtilsMessengerCallbackDataEXT<'_>,
    user: *mut c_void,
) -> vk::Bool32 {
    let text = unsafe { (*data).message_as_c_str() }.map(|m| m.to_string_lossy().into_owned()).unwrap_or_default();
    let log = unsafe { &*(user as *const ValidationLog) };
    if severity.contains(vk::DebugUtilsMessageSeverityFlagsEXT::ERROR) {
        log.errors.fetch_add(1, Ordering::SeqCst);
        if let Ok(mut m) = log.messages.lock() {
            m.push(text.clone());
        }
        tracing::error!(target: "vulkan", "{text}");
    } else if severity.contains(vk::DebugUtilsMessageSeverityFlagsEXT::WARNING) {
        tracing::warn!(target: "vulkan", "{text}");
    } else {
        tracing::debug!(target: "vulkan", "{text}");
    }
    vk::FALSE
}

pub struct InstanceBundle {
    pub instance: ash::Instance,
    pub debug: Option<(ash::ext::debug_utils::Instance, vk::DebugUtilsMessengerEXT)>,
}

/// Creates a Vulkan 1.2 instance, with the validation layer and a messenger writing into `log`
/// when `validate` is set. `log` must outlive the instance.
pub fn create_instance(entry: &ash::Entry, validate: bool, log: *const ValidationLog) -> Result<InstanceBundle> {
    let app = vk::ApplicationInfo::default().application_name(c"brume").engine_name(c"brume").api_version(vk::API_VERSION_1_2);
    let layers = if validate { vec![VALIDATION_LAYER.as_ptr()] } else { vec![] };
    let extensions = if validate { vec![ash::ext::debug_utils::NAME.as_ptr()] } else { vec![] };
    let info = vk::InstanceCreateInfo::default().application_info(&app).enabled_layer_names(&layers).enabled_extension_names(&extensions);
    // With no driver installed the loader fails instance creation itself.
    let instance = unsafe { entry.create_instance(&info, None) }.map_err(|e| match e {
        vk::Result::ERROR_INCOMPATIBLE_DRIVER => Error::NoDevice,
        vk::Result::ERROR_LAYER_NOT_PRESENT => Error::NoValidationLayer,
        other => other.into(),
    })?;
    let debug = if validate {
        let loader = ash::ext::debug_utils::Instance::new(entry, &instance);
        let info = vk::DebugUtilsMessengerCreateInfoEXT::default()
            .message_severity(
                vk::DebugUtilsMessageSeverityFlagsEXT::ERROR
                    | vk::DebugUtilsMessageSeverityFlagsEXT::WARNING
                    | vk::DebugUtilsMessageSeverityFlagsEXT::INFO,
            )
            .message_type(
                vk::DebugUtilsMessageTypeFlagsEXT::GENERAL
                    | vk::DebugUtilsMessageTypeFlagsEXT::VALIDATION
                    | vk::DebugUtilsMessageTypeFlagsEXT::PERFORMANCE,
            )
            .pfn_user_callback(Some(on_validation_message))
            .user_data(log as *mut c_void);
        let messenger = unsafe { loader.create_debug_utils_messenger(&info, None) }?;
        Some((loader, messenger))
    } else {
        None
    };
    Ok(InstanceBundle { instance, debug })
}
