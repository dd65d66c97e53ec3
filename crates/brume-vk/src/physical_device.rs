//! Listing physical devices and choosing one: a real GPU first, lavapipe as the fallback, or
//! the one whose name contains what `--device` / `BRUME_DEVICE` says.

use crate::error::{Error, Result};
use ash::vk;

#[derive(Clone, Debug)]
pub struct DeviceInfo {
    pub index: usize,
    pub name: String,
    pub kind: vk::PhysicalDeviceType,
    pub api_version: u32,
    pub timestamp_period_ns: f32,
    /// `VkPhysicalDeviceIDProperties`: memory shared between Vulkan instances must come from a
    /// device and driver with these UUIDs.
    pub device_uuid: [u8; 16],
    pub driver_uuid: [u8; 16],
}

/// The device limits a scene can run into (checked before building, so that a scene that
/// does not fit fails with the key and the limit instead of rendering garbage).
#[derive(Clone, Copy, Debug)]
pub struct DeviceLimits {
    pub max_storage_buffer_range: u64,
    pub max_uniform_buffer_range: u64,
    /// Texels in one texel buffer's view.
    pub max_texel_buffer_elements: u64,
    pub max_image_dimension_2d: u32,
    pub max_image_array_layers: u32,
    /// The largest single allocation (`maxMemoryAllocationSize`, Vulkan 1.1).
    pub max_allocation_bytes: u64,
    /// The largest device-local heap.
    pub max_heap_bytes: u64,
    pub max_compute_work_group_count: [u32; 3],
}

/// Reads the limits of a physical device.
pub fn limits(instance: &ash::Instance, pd: vk::PhysicalDevice) -> DeviceLimits {
    let mut v11 = vk::PhysicalDeviceVulkan11Properties::default();
    let mut props2 = vk::PhysicalDeviceProperties2::default().push_next(&mut v11);
    unsafe { instance.get_physical_device_properties2(pd, &mut props2) };
    let l = props2.properties.limits;
    let max_allocation_bytes = v11.max_memory_allocation_size;
    let memory = unsafe { instance.get_physical_device_memory_properties(pd) };
    let max_heap_bytes = memory.memory_heaps[..memory.memory_heap_count as usize]
        .iter()
        .filter(|h| h.flags.contains(vk::MemoryHeapFlags::DEVICE_LOCAL))
        .map(|h| h.size)
        .max()
        .unwrap_or(0);
    DeviceLimits {
        max_storage_buffer_range: l.max_storage_buffer_range as u64,
        max_uniform_buffer_range: l.max_uniform_buffer_range as u64,
        max_texel_buffer_elements: l.max_texel_buffer_elements as u64,
        max_image_dimension_2d: l.max_image_dimension2_d,
        max_image_array_layers: l.max_image_array_layers,
        max_allocation_bytes,
        max_heap_bytes,
        max_compute_work_group_count: l.max_compute_work_group_count,
    }
}

impl DeviceInfo {
    pub fn kind_name(&self) -> &'static str {
        match self.kind {
            vk::PhysicalDeviceType::DISCRETE_GPU => "discrete GPU",
            vk::PhysicalDeviceType::INTEGRATED_GPU => "integrated GPU",
            vk::PhysicalDeviceType::VIRTUAL_GPU => "virtual GPU",
            vk::PhysicalDeviceType::CPU => "CPU (software)",
            _ => "other",
        }
    }

    pub fn api_string(&self) -> String {
        format!(
            "{}.{}.{}",
            vk::api_version_major(self.api_version),
            vk::api_version_minor(self.api_version),
            vk::api_version_patch(self.api_version)
        )
    }

    fn preference(&self) -> u32 {
        match self.kind {
            vk::PhysicalDeviceType::DISCRETE_GPU => 0,
            vk::PhysicalDeviceType::INTEGRATED_GPU => 1,
            vk::PhysicalDeviceType::VIRTUAL_GPU => 2,
            vk::PhysicalDeviceType::CPU => 3,
            _ => 4,
        }
    }
}

pub fn list(instance: &ash::Instance) -> Result<Vec<(vk::PhysicalDevice, DeviceInfo)>> {
    let devices = unsafe { instance.enumerate_physical_devices() }?;
    Ok(devices
        .into_iter()
        .enumerate()
        .map(|(index, pd)| {
            let mut ids = vk::PhysicalDeviceIDProperties::default();
            let mut props2 = vk::PhysicalDeviceProperties2::default().push_next(&mut ids);
            unsafe { instance.get_physical_device_properties2(pd, &mut props2) };
            let props = props2.properties;
            let name = props.device_name_as_c_str().map(|c| c.to_string_lossy().into_owned()).unwrap_or_default();
            let info = DeviceInfo {
                index,
                name,
                kind: props.device_type,
                api_version: props.api_version,
                timestamp_period_ns: props.limits.timestamp_period,
                device_uuid: ids.device_uuid,
                driver_uuid: ids.driver_uuid,
            };
            (pd, info)
        })
        .collect())
}

/// Chooses a device: by case-insensitive name substring when `wanted` is given, else the most
/// GPU-like one. Devices older than Vulkan 1.2 are refused. Returns the position in `devices`.
pub fn choose_index(devices: &[DeviceInfo], wanted: Option<&str>) -> Result<usize> {
    if devices.is_empty() {
        return Err(Error::NoDevice);
    }
    let chosen = match wanted {
        Some(w) => {
            let w_low = w.to_lowercase();
            devices.iter().position(|d| d.name.to_lowercase().contains(&w_low)).ok_or_else(|| Error::DeviceNotFound {
                wanted: w.to_string(),
                available: devices.iter().map(|d| d.name.clone()).collect::<Vec<_>>().join(", "),
            })?
        }
        None => (0..devices.len()).min_by_key(|&i| devices[i].preference()).expect("non-empty"),
    };
    let d = &devices[chosen];
    let v = d.api_version;
    if vk::api_version_major(v) == 1 && vk::api_version_minor(v) < 2 {
        return Err(Error::TooOld { name: d.name.clone(), major: vk::api_version_major(v), minor: vk::api_version_minor(v) });
    }
    Ok(chosen)
}

pub fn choose(devices: &[(vk::PhysicalDevice, DeviceInfo)], wanted: Option<&str>) -> Result<(vk::PhysicalDevice, DeviceInfo)> {
    let infos: Vec<DeviceInfo> = devices.iter().map(|(_, d)| d.clone()).collect();
    let i = choose_index(&infos, wanted)?;
    Ok(devices[i].clone())
}
