//! The headless GPU: one wgpu adapter, device and queue, chosen without a surface.

use std::sync::OnceLock;

use super::RenderError;

/// Environment variable that forces a backend: `vulkan` or `gl`. Unset (or `auto`): Vulkan
/// first (lavapipe on a machine without a GPU), then GL (llvmpipe through EGL).
pub const BACKEND_ENV: &str = "RELIEF_BACKEND";

/// A headless wgpu device and its queue.
pub struct Gpu {
    /// The wgpu device.
    pub device: wgpu::Device,
    /// Its queue.
    pub queue: wgpu::Queue,
    /// What was picked; `adapter_info.name` is e.g. `llvmpipe (LLVM 19.1.7, 256 bits)`.
    pub adapter_info: wgpu::AdapterInfo,
    /// Whether `Features::TIMESTAMP_QUERY` was granted (render-pass timestamp writes).
    pub timestamps: bool,
    /// Whether `Rgba32Float` can be rendered to. False on wgpu's GL backend over Mesa's desktop
    /// core profile, which does not advertise `GL_EXT_color_buffer_float`; draws into
    /// [`TargetFormat::Rgba32Float`](super::TargetFormat) then fail with
    /// [`RenderError::UnsupportedTarget`].
    pub float32_target: bool,
    /// Whether samplers may filter anisotropically (`DownlevelFlags::ANISOTROPIC_FILTERING`);
    /// without it a draw's `max_anisotropy` is ignored (wgpu would ignore it too).
    pub anisotropic: bool,
}

impl Gpu {
    /// Opens a device on the first backend that has an adapter (see [`BACKEND_ENV`]).
    ///
    /// Blocks (pollster). No surface is involved, `force_fallback_adapter` is false, the limits
    /// are WebGPU's downlevel defaults raised to the adapter's texture sizes, and
    /// `TIMESTAMP_QUERY` is requested only where the adapter offers it.
    pub fn new() -> Result<Gpu, RenderError> {
        let order = backend_order()?;
        let mut tried = Vec::new();
        for (name, backends) in order {
            let instance = wgpu::Instance::new(wgpu::InstanceDescriptor {
                backends,
                ..wgpu::InstanceDescriptor::new_without_display_handle()
            });
            let request = instance.request_adapter(&wgpu::RequestAdapterOptions {
                power_preference: wgpu::PowerPreference::HighPerformance,
                force_fallback_adapter: false,
                compatible_surface: None,
                apply_limit_buckets: false,
            });
            match pollster::block_on(request) {
                Ok(adapter) => return open_device(adapter),
                Err(err) => tried.push(format!("{name}: {err}")),
            }
        }
        Err(RenderError::NoAdapter(tried.join("; ")))
    }

    /// Opens a device on `adapter` with the same features and limits as [`Gpu::new`]: for a
    /// window (`relief view`), whose adapter must be one that can present to its surface.
    pub fn from_adapter(adapter: wgpu::Adapter) -> Result<Gpu, RenderError> {
        open_device(adapter)
    }

    /// Runs `work` with validation, internal and out-of-memory error scopes pushed on this
    /// thread, and turns whatever wgpu reported into [`RenderError::Wgpu`].
    ///
    /// wgpu reports most API mistakes on the device rather than as return values; outside a
    /// scope they reach the uncaptured-error handler, which panics.
    pub(crate) fn capture<T>(&self, work: impl FnOnce() -> Result<T, RenderError>) -> Result<T, RenderError> {
        let out_of_memory = self.device.push_error_scope(wgpu::ErrorFilter::OutOfMemory);
        let internal = self.device.push_error_scope(wgpu::ErrorFilter::Internal);
        let validation = self.device.push_error_scope(wgpu::ErrorFilter::Validation);
        let result = work();
        // Innermost first: scopes are a stack.
        let popped = [validation.pop(), internal.pop(), out_of_memory.pop()];
        let messages: Vec<String> = popped
            .into_iter()
            .filter_map(pollster::block_on)
            .map(|error| error.to_string())
            .collect();
        if messages.is_empty() {
            result
        } else {
            Err(RenderError::Wgpu(messages.join("\n")))
        }
    }
}

/// The process-wide device the tests share: device creation is slow on software rasterizers.
///
/// The first call opens it with [`Gpu::new`]; later calls return the same device, or the same
/// error.
pub fn shared() -> Result<&'static Gpu, RenderError> {
    static SHARED: OnceLock<Result<Gpu, RenderError>> = OnceLock::new();
    SHARED.get_or_init(Gpu::new).as_ref().map_err(Clone::clone)
}

fn backend_order() -> Result<Vec<(&'static str, wgpu::Backends)>, RenderError> {
    let vulkan = ("Vulkan", wgpu::Backends::VULKAN);
    let gl = ("GL", wgpu::Backends::GL);
    let choice = std::env::var(BACKEND_ENV).unwrap_or_default();
    match choice.trim().to_ascii_lowercase().as_str() {
        "" | "auto" => Ok(vec![vulkan, gl]),
        "vulkan" | "vk" => Ok(vec![vulkan]),
        "gl" | "gles" | "opengl" => Ok(vec![gl]),
        _ => Err(RenderError::UnknownBackend(choice)),
    }
}

fn open_device(adapter: wgpu::Adapter) -> Result<Gpu, RenderError> {
    let adapter_info = adapter.get_info();
    let timestamps = adapter.features().contains(wgpu::Features::TIMESTAMP_QUERY);
    let float32_target = adapter
        .get_texture_format_features(wgpu::TextureFormat::Rgba32Float)
        .allowed_usages
        .contains(wgpu::TextureUsages::RENDER_ATTACHMENT);
    let anisotropic = adapter
        .get_downlevel_capabilities()
        .flags
        .contains(wgpu::DownlevelFlags::ANISOTROPIC_FILTERING);
    let required_features = if timestamps {
        wgpu::Features::TIMESTAMP_QUERY
    } else {
        wgpu::Features::empty()
    };
    let required_limits = wgpu::Limits::downlevel_defaults().using_resolution(adapter.limits());
    let request = adapter.request_device(&wgpu::DeviceDescriptor {
        label: Some("relief headless device"),
        required_features,
        required_limits,
        ..Default::default()
    });
    let (device, queue) = pollster::block_on(request)
        .map_err(|err| RenderError::RequestDevice(format!("{}: {err}", adapter_info.name)))?;
    Ok(Gpu {
        device,
        queue,
        adapter_info,
        timestamps,
        float32_target,
        anisotropic,
    })
}
