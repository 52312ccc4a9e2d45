//! Finding an adapter and opening a device on it: what is logged of it, where its errors
//! go, and how the host waits for it without hanging.

use super::err;
use crate::sampling::SamplingError;
use std::sync::{Arc, Mutex};
use std::time::Duration;

/// The adapter as logged and recorded in summary.json.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct AdapterSummary {
    pub name: String,
    pub backend: String,
    pub device_type: String,
    pub driver: String,
    pub driver_info: String,
    /// A CPU implementation (lavapipe, WARP, SwiftShader).
    pub software: bool,
}

impl AdapterSummary {
    pub fn of(info: &wgpu::AdapterInfo) -> Self {
        Self {
            name: info.name.clone(),
            backend: info.backend.to_str().to_string(),
            device_type: format!("{:?}", info.device_type),
            driver: info.driver.clone(),
            driver_info: info.driver_info.clone(),
            software: info.device_type == wgpu::DeviceType::Cpu,
        }
    }
}

impl std::fmt::Display for AdapterSummary {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{} ({}, {}", self.name, self.backend, self.device_type)?;
        if !self.driver.is_empty() {
            write!(f, ", {}", self.driver)?;
            if !self.driver_info.is_empty() {
                write!(f, " {}", self.driver_info)?;
            }
        }
        if self.software {
            write!(f, ", software")?;
        }
        write!(f, ")")
    }
}

/// The wgpu instance: primary backends (Vulkan, Metal, DX12; GL only prints noise here),
/// overridable with `WGPU_BACKEND`.
pub fn instance() -> wgpu::Instance {
    let desc = wgpu::InstanceDescriptor {
        backends: wgpu::Backends::PRIMARY,
        ..wgpu::InstanceDescriptor::new_without_display_handle()
    };
    wgpu::Instance::new(desc.with_env())
}

/// Picks an adapter: the one `WGPU_ADAPTER_NAME` names (a substring, any case), else the
/// most capable (discrete, integrated, virtual, other, software). With `hardware_only`, a
/// software adapter is refused. Never wgpu's `noop` backend, which runs no compute. The
/// error says what was found.
pub fn find_adapter(hardware_only: bool) -> Result<wgpu::Adapter, String> {
    if let Ok(v) = std::env::var("WGPU_BACKEND")
        && wgpu::Backends::from_comma_list(&v).is_empty()
    {
        return Err(format!(
            "WGPU_BACKEND={v:?} names no backend wgpu knows: give a comma-separated list of vulkan, metal, dx12, gl, or unset it"
        ));
    }
    let instance = instance();
    let adapters: Vec<wgpu::Adapter> =
        pollster::block_on(instance.enumerate_adapters(wgpu::Backends::all()))
            .into_iter()
            .filter(|a| a.get_info().backend != wgpu::Backend::Noop)
            .collect();
    let names = || {
        adapters
            .iter()
            .map(|a| AdapterSummary::of(&a.get_info()).to_string())
            .collect::<Vec<_>>()
            .join("; ")
    };
    if adapters.is_empty() {
        return Err(format!(
            "no wgpu adapter on backends {:?} (on Linux, a Vulkan driver: a GPU's, or \
             mesa-vulkan-drivers for lavapipe)",
            wgpu::Backends::PRIMARY.with_env()
        ));
    }
    let wanted = std::env::var("WGPU_ADAPTER_NAME")
        .ok()
        .map(|s| s.to_lowercase());
    let rank = |a: &wgpu::Adapter| match a.get_info().device_type {
        wgpu::DeviceType::DiscreteGpu => 0,
        wgpu::DeviceType::IntegratedGpu => 1,
        wgpu::DeviceType::VirtualGpu => 2,
        wgpu::DeviceType::Other => 3,
        wgpu::DeviceType::Cpu => 4,
    };
    let best = adapters
        .iter()
        .filter(|a| {
            wanted
                .as_ref()
                .is_none_or(|w| a.get_info().name.to_lowercase().contains(w))
        })
        .min_by_key(|a| rank(a));
    let Some(best) = best else {
        return Err(format!(
            "WGPU_ADAPTER_NAME={} matches none of: {}",
            wanted.unwrap_or_default(),
            names()
        ));
    };
    if hardware_only && best.get_info().device_type == wgpu::DeviceType::Cpu {
        return Err(format!("only a software adapter: {}", names()));
    }
    Ok(best.clone())
}

/// An open device and its queue. Errors that wgpu reports out of band (validation, a lost
/// device) are collected and turned into a [`SamplingError`] at the next check, so that a
/// failing GPU ends or hands over the run rather than panicking in a callback.
pub struct Device {
    pub device: wgpu::Device,
    pub queue: wgpu::Queue,
    pub info: AdapterSummary,
    errors: Arc<Mutex<Vec<String>>>,
}

impl Device {
    /// Opens a device with the adapter's own limits on what the sampler sizes by (storage
    /// binding, buffer, workgroups per dimension), the defaults on the rest.
    pub fn open(adapter: &wgpu::Adapter) -> Result<Self, SamplingError> {
        let info = AdapterSummary::of(&adapter.get_info());
        let al = adapter.limits();
        let limits = wgpu::Limits {
            max_storage_buffer_binding_size: al.max_storage_buffer_binding_size,
            max_buffer_size: al.max_buffer_size,
            max_compute_workgroups_per_dimension: al.max_compute_workgroups_per_dimension,
            ..Default::default()
        };
        let (device, queue) = pollster::block_on(adapter.request_device(&wgpu::DeviceDescriptor {
            label: Some("preselect"),
            required_limits: limits,
            ..Default::default()
        }))
        .map_err(|e| err(format!("cannot open a device on {info}: {e}")))?;
        let errors = Arc::new(Mutex::new(Vec::new()));
        let e = errors.clone();
        device.on_uncaptured_error(Arc::new(move |error: wgpu::Error| {
            e.lock().expect("error list").push(error.to_string());
        }));
        let e = errors.clone();
        device.set_device_lost_callback(move |reason, msg| {
            e.lock()
                .expect("error list")
                .push(format!("device lost ({reason:?}): {msg}"));
        });
        Ok(Self {
            device,
            queue,
            info,
            errors,
        })
    }

    /// Runs `f` with validation and out-of-memory errors captured: `doing` names the step
    /// in the error.
    pub fn guarded<R>(&self, doing: &str, f: impl FnOnce() -> R) -> Result<R, SamplingError> {
        let invalid = self.device.push_error_scope(wgpu::ErrorFilter::Validation);
        let oom = self.device.push_error_scope(wgpu::ErrorFilter::OutOfMemory);
        let r = f();
        let oom = pollster::block_on(oom.pop());
        let invalid = pollster::block_on(invalid.pop());
        match oom.or(invalid) {
            Some(e) => Err(err(format!("{doing} on {}: {e}", self.info.name))),
            None => Ok(r),
        }
    }

    /// The errors reported since the last check, as one.
    pub fn check_errors(&self) -> Result<(), SamplingError> {
        let mut e = self.errors.lock().expect("error list");
        if e.is_empty() {
            return Ok(());
        }
        let msg = e.join("; ");
        e.clear();
        Err(err(format!("{}: {msg}", self.info.name)))
    }

    /// Waits for a submit expected to take `expected` seconds, failing instead of hanging.
    pub fn wait(
        &self,
        submission: wgpu::SubmissionIndex,
        expected: f64,
    ) -> Result<(), SamplingError> {
        let timeout = Duration::from_secs_f64((expected * 50.0).max(60.0));
        match self.device.poll(wgpu::PollType::Wait {
            submission_index: Some(submission),
            timeout: Some(timeout),
        }) {
            Ok(_) => self.check_errors(),
            Err(wgpu::PollError::Timeout) => {
                self.check_errors()?;
                Err(err(format!(
                    "{} did not finish a submit within {:.0} s (hung, or far slower than \
                     measured)",
                    self.info.name,
                    timeout.as_secs_f64()
                )))
            }
            Err(e) => Err(err(e)),
        }
    }

    pub fn encoder(&self) -> wgpu::CommandEncoder {
        self.device
            .create_command_encoder(&wgpu::CommandEncoderDescriptor { label: None })
    }
}
