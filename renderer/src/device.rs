//! Headless device creation, kept apart from the rendering so that tests can pass their own.

use std::sync::{Arc, Mutex};

use crate::error::{RenderError, Result};

/// Environment variable that picks an adapter by name substring, like `--adapter`.
pub const ADAPTER_ENV: &str = "SWARMCAM_ADAPTER";

/// GPU errors wgpu reports asynchronously, kept until a caller collects them (instead of
/// wgpu's default of panicking).
#[derive(Clone, Default)]
pub struct ErrorSink(Arc<Mutex<Vec<String>>>);

impl ErrorSink {
    /// The first error since the last call, if any.
    pub fn take(&self) -> Option<String> {
        let mut v = self.0.lock().unwrap_or_else(|p| p.into_inner());
        let first = v.first().cloned();
        v.clear();
        first
    }
}

/// An open GPU: the device and queue swarmcam renders with, and the adapter's description.
pub struct Gpu {
    /// Errors the device reported.
    pub errors: ErrorSink,
    /// The device.
    pub device: wgpu::Device,
    /// Its queue.
    pub queue: wgpu::Queue,
    /// The adapter's name and driver, as recorded in label files.
    pub adapter_name: String,
    /// What kind of adapter it is: [`wgpu::DeviceType::Cpu`] for lavapipe.
    pub device_type: wgpu::DeviceType,
}

fn preference(t: wgpu::DeviceType) -> u8 {
    match t {
        wgpu::DeviceType::DiscreteGpu => 0,
        wgpu::DeviceType::IntegratedGpu => 1,
        wgpu::DeviceType::VirtualGpu => 2,
        wgpu::DeviceType::Other => 3,
        wgpu::DeviceType::Cpu => 4,
    }
}

fn describe(info: &wgpu::AdapterInfo) -> String {
    if info.driver_info.is_empty() {
        info.name.clone()
    } else {
        format!("{} ({})", info.name, info.driver_info)
    }
}

/// The environment variable Vulkan's window-system code reads as it loads, saying "error:
/// XDG_RUNTIME_DIR is invalid or not set in the environment." once per instance when it is
/// not an absolute path (root shells, containers, CI).
pub const RUNTIME_DIR_ENV: &str = "XDG_RUNTIME_DIR";

/// Points `XDG_RUNTIME_DIR` at a private folder (`swarmcam-xdg-UID` in the temporary folder,
/// mode 0700) when it is unset or names no directory, so that a clean run prints nothing that
/// says "error". Done once per process, before the first Vulkan instance; a program that
/// starts threads which read the environment calls it first ([`Gpu::new`] calls it too).
/// Returns the folder it set, if it set one.
pub fn ensure_runtime_dir() -> Option<std::path::PathBuf> {
    static DONE: std::sync::OnceLock<Option<std::path::PathBuf>> = std::sync::OnceLock::new();
    DONE.get_or_init(|| {
        let usable = std::env::var_os(RUNTIME_DIR_ENV)
            .map(std::path::PathBuf::from)
            .is_some_and(|p| p.is_absolute() && p.is_dir());
        if usable {
            return None;
        }
        let dir = private_runtime_dir()?;
        std::env::set_var(RUNTIME_DIR_ENV, &dir);
        Some(dir)
    })
    .clone()
}

/// A 0700 folder of this user's in the temporary folder: `swarmcam-xdg-UID`, or, where that
/// name is taken by a folder another user owns or others may enter, one named by the process.
#[cfg(unix)]
fn private_runtime_dir() -> Option<std::path::PathBuf> {
    use std::os::unix::fs::{DirBuilderExt, MetadataExt, PermissionsExt};
    let uid = std::fs::metadata("/proc/self").map(|m| m.uid()).ok();
    let tmp = std::env::temp_dir();
    let mine = |p: &std::path::Path| {
        std::fs::symlink_metadata(p).is_ok_and(|m| {
            m.is_dir() && Some(m.uid()) == uid && m.permissions().mode() & 0o077 == 0
        })
    };
    let names = [
        uid.map(|u| format!("swarmcam-xdg-{u}")),
        Some(format!(
            "swarmcam-xdg-{}-{}",
            uid.unwrap_or(0),
            std::process::id()
        )),
    ];
    for name in names.into_iter().flatten() {
        let dir = tmp.join(name);
        let _ = std::fs::DirBuilder::new().mode(0o700).create(&dir);
        if mine(&dir) {
            return Some(dir);
        }
    }
    None
}

#[cfg(not(unix))]
fn private_runtime_dir() -> Option<std::path::PathBuf> {
    None
}

impl Gpu {
    /// Opens a Vulkan adapter: the one whose name contains `wanted` (case-insensitive) when
    /// given, else the one in `SWARMCAM_ADAPTER`, else a hardware GPU, else lavapipe.
    pub fn new(wanted: Option<&str>) -> Result<Self> {
        pollster::block_on(Self::new_async(wanted))
    }

    async fn new_async(wanted: Option<&str>) -> Result<Self> {
        ensure_runtime_dir();
        let mut desc = wgpu::InstanceDescriptor::new_without_display_handle();
        desc.backends = wgpu::Backends::VULKAN;
        let instance = wgpu::Instance::new(desc);
        let mut adapters = instance.enumerate_adapters(wgpu::Backends::VULKAN).await;
        if adapters.is_empty() {
            return Err(RenderError::NoAdapter);
        }
        let env = std::env::var(ADAPTER_ENV).ok().filter(|s| !s.is_empty());
        let wanted = wanted.map(str::to_string).or(env);
        let adapter = match wanted {
            Some(w) => {
                let lw = w.to_lowercase();
                let pos = adapters
                    .iter()
                    .position(|a| a.get_info().name.to_lowercase().contains(&lw));
                match pos {
                    Some(i) => adapters.swap_remove(i),
                    None => {
                        return Err(RenderError::AdapterNotFound {
                            wanted: w,
                            available: adapters
                                .iter()
                                .map(|a| a.get_info().name)
                                .collect::<Vec<_>>()
                                .join(", "),
                        })
                    }
                }
            }
            None => {
                adapters.sort_by_key(|a| preference(a.get_info().device_type));
                adapters.swap_remove(0)
            }
        };
        let adapter_name = describe(&adapter.get_info());
        let device_type = adapter.get_info().device_type;
        let (device, queue) = adapter
            .request_device(&wgpu::DeviceDescriptor {
                label: Some("swarmcam device"),
                required_features: wgpu::Features::empty(),
                required_limits: required_limits(),
                ..Default::default()
            })
            .await
            .map_err(|reason| RenderError::Device {
                adapter: adapter_name.clone(),
                reason,
            })?;
        let errors = ErrorSink::default();
        let sink = errors.clone();
        device.on_uncaptured_error(Arc::new(move |e: wgpu::Error| {
            let mut v = sink.0.lock().unwrap_or_else(|p| p.into_inner());
            v.push(crate::error::one_line(&e.to_string()));
        }));
        Ok(Gpu {
            errors,
            device,
            queue,
            adapter_name,
            device_type,
        })
    }
}

/// The limits the renderer needs: WebGPU's defaults, and more bytes a sample of colour
/// attachments (the default 32 cannot hold the lens pass's radiance, world position, instance
/// id and a colour sensor's photosites at once; Vulkan adapters offer 8 attachments of 16).
fn required_limits() -> wgpu::Limits {
    wgpu::Limits {
        max_color_attachment_bytes_per_sample: 64,
        ..wgpu::Limits::default()
    }
}
