//! Adapter and device selection. The engine never insists on owning the device: a caller can
//! hand in its own `Device` and `Queue` (the app shares one with its renderer); opening one
//! here is a convenience that honours `WGPU_BACKEND`, `WGPU_ADAPTER_NAME` and
//! `WGPU_POWER_PREF`.

use crate::error::Error;

/// A device and queue with what is known about the adapter behind them.
#[derive(Debug, Clone)]
pub struct GpuContext {
    /// The device the kernels are created on.
    pub device: wgpu::Device,
    /// The queue they are submitted to.
    pub queue: wgpu::Queue,
    /// Name, backend and type of the adapter.
    pub info: wgpu::AdapterInfo,
}

impl GpuContext {
    /// Wraps a caller's device.
    pub fn from_device(device: wgpu::Device, queue: wgpu::Queue, info: wgpu::AdapterInfo) -> Self {
        Self { device, queue, info }
    }

    /// Opens the preferred adapter (see [`best_adapter`]) and a device with its limits.
    pub fn new() -> Result<Self, Error> {
        let adapter = best_adapter()?;
        Self::open(&adapter)
    }

    /// Opens a device on `adapter`, asking for the adapter's own limits so that large
    /// lattices fit.
    pub fn open(adapter: &wgpu::Adapter) -> Result<Self, Error> {
        let info = adapter.get_info();
        let (device, queue) = pollster::block_on(adapter.request_device(&wgpu::DeviceDescriptor {
            label: Some("springcut"),
            required_limits: adapter.limits(),
            ..Default::default()
        }))
        .map_err(|e| Error::NoAdapter { reason: format!("{} refused a device", info.name), source: Some(e.into()) })?;
        Ok(Self { device, queue, info })
    }

    /// True when the adapter is a software rasteriser (lavapipe, WARP, SwiftShader).
    pub fn is_software(&self) -> bool {
        self.info.device_type == wgpu::DeviceType::Cpu
    }
}

fn instance() -> wgpu::Instance {
    wgpu::Instance::new(wgpu::InstanceDescriptor::new_without_display_handle_from_env())
}

/// Ranks adapters: discrete, integrated, virtual, software, other.
fn rank(t: wgpu::DeviceType) -> u8 {
    match t {
        wgpu::DeviceType::DiscreteGpu => 0,
        wgpu::DeviceType::IntegratedGpu => 1,
        wgpu::DeviceType::VirtualGpu => 2,
        wgpu::DeviceType::Cpu => 3,
        wgpu::DeviceType::Other => 4,
    }
}

/// The adapter to use: the one `WGPU_ADAPTER_NAME` names (case-insensitive substring) if
/// set, otherwise the best-ranked of those the backends in `WGPU_BACKEND` offer, hardware
/// before software.
pub fn best_adapter() -> Result<wgpu::Adapter, Error> {
    let instance = instance();
    let adapters = pollster::block_on(instance.enumerate_adapters(wgpu::Backends::all()));
    if let Ok(wanted) = std::env::var("WGPU_ADAPTER_NAME") {
        let wanted_lc = wanted.to_lowercase();
        let names: Vec<String> = adapters.iter().map(|a| a.get_info().name).collect();
        return adapters.into_iter().find(|a| a.get_info().name.to_lowercase().contains(&wanted_lc)).ok_or_else(|| {
            Error::no_adapter(format!("WGPU_ADAPTER_NAME={wanted} matches none of the adapters found: {names:?}"))
        });
    }
    adapters.into_iter().min_by_key(|a| rank(a.get_info().device_type)).ok_or_else(|| {
        Error::no_adapter(
            "no Vulkan/Metal/DX12/GL adapter found (on Linux without a GPU, install Mesa's \
                 software driver: apt-get install mesa-vulkan-drivers)",
        )
    })
}

/// What the facade reports of an adapter, without wgpu's types.
pub(crate) fn adapter_info(info: &wgpu::AdapterInfo) -> crate::report::AdapterInfo {
    crate::report::AdapterInfo {
        name: info.name.clone(),
        graphics_api: format!("{:?}", info.backend),
        device_type: format!("{:?}", info.device_type),
        software: info.device_type == wgpu::DeviceType::Cpu,
    }
}
