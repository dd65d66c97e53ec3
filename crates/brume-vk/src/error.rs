use thiserror::Error;

/// Errors of the device layer, each with what to do about it.
#[derive(Debug, Error)]
pub enum Error {
    #[error("cannot load the Vulkan loader ({0}): install it with `apt-get install libvulkan1 mesa-vulkan-drivers`")]
    NoLoader(String),
    #[error("no Vulkan device found: install a driver, e.g. `apt-get install mesa-vulkan-drivers` for lavapipe (software Vulkan)")]
    NoDevice,
    #[error("no Vulkan device matches {wanted:?} (from --device or BRUME_DEVICE); available: {available}")]
    DeviceNotFound { wanted: String, available: String },
    #[error("device {name:?} supports Vulkan {major}.{minor}; brume needs 1.2 or newer")]
    TooOld { name: String, major: u32, minor: u32 },
    #[error(
        "validation was required but the layer VK_LAYER_KHRONOS_validation is not installed: `apt-get install vulkan-validationlayers`"
    )]
    NoValidationLayer,
    #[error("shader {name}: {message}")]
    Shader { name: String, message: String },
    #[error("cannot create the {what}: {result} (the device is out of resources, or the driver failed)")]
    Create { what: String, result: ash::vk::Result },
    /// A failure injected by a test (`ContextOptions::fail_after_objects`).
    #[error("injected fault: creating the {0} failed on purpose")]
    InjectedFault(String),
    #[error("Vulkan call failed: {0}")]
    Vk(#[from] ash::vk::Result),
    #[error("GPU memory: {0}")]
    Alloc(#[from] gpu_allocator::AllocationError),
    #[error("{0}")]
    Other(String),
}

pub type Result<T> = std::result::Result<T, Error>;
