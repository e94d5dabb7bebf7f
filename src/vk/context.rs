//! Instance, physical-device choice, logical device, allocator, the universal queue and its timeline semaphore.

use super::debug::{on_message, MessageCounts};
use super::pipeline_cache::PipelineCache;
use anyhow::{anyhow, bail, Context as _, Result};
use ash::vk;
use gpu_allocator::vulkan::{Allocator, AllocatorCreateDesc};
use std::ffi::{c_char, CStr};
use std::mem::ManuallyDrop;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::Mutex;

const VALIDATION_LAYER: &CStr = c"VK_LAYER_KHRONOS_validation";
/// Environment variable that picks a device by index when `--device` is not given.
pub const DEVICE_ENV: &str = "PHOTONGI_DEVICE";

#[derive(Clone, Debug, Default)]
pub struct ContextOptions {
    /// Enable the Khronos validation layer with synchronization validation; messages are counted.
    pub validate: bool,
    /// Index into the list of Vulkan 1.3 devices (see `photongi info --devices`); else `PHOTONGI_DEVICE`, else
    /// the first discrete GPU, then integrated, virtual, CPU.
    pub device_index: Option<usize>,
}

/// What was chosen, for logs and reports.
#[derive(Clone, Debug, serde::Serialize)]
pub struct DeviceInfo {
    pub name: String,
    pub kind: String,
    pub api_version: String,
    pub driver: String,
    pub timestamps: bool,
}

pub struct Context {
    _entry: ash::Entry,
    pub instance: ash::Instance,
    debug_instance: Option<(ash::ext::debug_utils::Instance, vk::DebugUtilsMessengerEXT)>,
    /// Boxed so that the messenger's user-data pointer stays valid.
    messages: Box<MessageCounts>,
    pub physical: vk::PhysicalDevice,
    pub device: ash::Device,
    pub debug_utils: Option<ash::ext::debug_utils::Device>,
    pub push_descriptor: ash::khr::push_descriptor::Device,
    pub queue: vk::Queue,
    pub queue_family: u32,
    pub limits: vk::PhysicalDeviceLimits,
    pub info: DeviceInfo,
    /// Mask of the meaningful bits of a timestamp (timestampValidBits), 0 when the queue has no timestamps.
    pub timestamp_mask: u64,
    allocator: ManuallyDrop<Mutex<Allocator>>,
    /// Every pipeline is created through it; saved for the next run when the context is dropped.
    pipeline_cache: ManuallyDrop<PipelineCache>,
    command_pool: Mutex<vk::CommandPool>,
    timeline: vk::Semaphore,
    timeline_value: AtomicU64,
}

/// Required features, checked up front so that the error names what is missing.
struct Required {
    v11: vk::PhysicalDeviceVulkan11Features<'static>,
    v12: vk::PhysicalDeviceVulkan12Features<'static>,
    v13: vk::PhysicalDeviceVulkan13Features<'static>,
    core: vk::PhysicalDeviceFeatures,
}

fn required_features() -> Required {
    Required {
        v11: vk::PhysicalDeviceVulkan11Features::default(),
        v12: vk::PhysicalDeviceVulkan12Features::default()
            .timeline_semaphore(true)
            .host_query_reset(true)
            .shader_buffer_int64_atomics(true),
        v13: vk::PhysicalDeviceVulkan13Features::default()
            .synchronization2(true)
            .dynamic_rendering(true)
            // `discard` in SPIR-V 1.6 (the splat kernel's fragment shader).
            .shader_demote_to_helper_invocation(true),
        core: vk::PhysicalDeviceFeatures::default()
            .shader_int64(true)
            .fragment_stores_and_atomics(true)
            // gl_PrimitiveID in fragment shaders: impostor texels keep the triangle they see.
            .geometry_shader(true),
    }
}

/// Names of the required features the device lacks.
fn missing_features(instance: &ash::Instance, physical: vk::PhysicalDevice) -> Vec<&'static str> {
    let mut v11 = vk::PhysicalDeviceVulkan11Features::default();
    let mut v12 = vk::PhysicalDeviceVulkan12Features::default();
    let mut v13 = vk::PhysicalDeviceVulkan13Features::default();
    let mut all = vk::PhysicalDeviceFeatures2::default()
        .push_next(&mut v11)
        .push_next(&mut v12)
        .push_next(&mut v13);
    unsafe { instance.get_physical_device_features2(physical, &mut all) };
    let core = all.features;
    let checks = [
        (v12.timeline_semaphore, "timelineSemaphore"),
        (v12.host_query_reset, "hostQueryReset"),
        (v12.shader_buffer_int64_atomics, "shaderBufferInt64Atomics"),
        (v13.synchronization2, "synchronization2"),
        (v13.dynamic_rendering, "dynamicRendering"),
        (
            v13.shader_demote_to_helper_invocation,
            "shaderDemoteToHelperInvocation",
        ),
        (core.shader_int64, "shaderInt64"),
        (core.fragment_stores_and_atomics, "fragmentStoresAndAtomics"),
        (core.geometry_shader, "geometryShader"),
    ];
    checks
        .iter()
        .filter(|(have, _)| *have == vk::FALSE)
        .map(|(_, name)| *name)
        .collect()
}

fn device_kind(t: vk::PhysicalDeviceType) -> (&'static str, u32) {
    match t {
        vk::PhysicalDeviceType::DISCRETE_GPU => ("discrete GPU", 0),
        vk::PhysicalDeviceType::INTEGRATED_GPU => ("integrated GPU", 1),
        vk::PhysicalDeviceType::VIRTUAL_GPU => ("virtual GPU", 2),
        vk::PhysicalDeviceType::CPU => ("CPU", 3),
        _ => ("other", 4),
    }
}

fn version_string(v: u32) -> String {
    format!(
        "{}.{}.{}",
        vk::api_version_major(v),
        vk::api_version_minor(v),
        vk::api_version_patch(v)
    )
}

impl Context {
    pub fn new(options: &ContextOptions) -> Result<Self> {
        let entry = unsafe { ash::Entry::load() }.map_err(|e| {
            anyhow!("cannot load the Vulkan loader ({e}); install it (Debian: apt-get install libvulkan1 mesa-vulkan-drivers), or run tools/test.sh as root to set up lavapipe")
        })?;
        let layers = unsafe { entry.enumerate_instance_layer_properties()? };
        let has_layer = |name: &CStr| layers.iter().any(|l| l.layer_name_as_c_str() == Ok(name));
        if options.validate && !has_layer(VALIDATION_LAYER) {
            bail!("validation was requested but VK_LAYER_KHRONOS_validation is not installed (Debian: apt-get install vulkan-validationlayers)");
        }
        let extensions = unsafe { entry.enumerate_instance_extension_properties(None)? };
        let has_debug_utils = extensions
            .iter()
            .any(|e| e.extension_name_as_c_str() == Ok(ash::ext::debug_utils::NAME));

        let app = vk::ApplicationInfo::default()
            .application_name(c"photongi")
            .engine_name(c"photongi")
            .api_version(vk::API_VERSION_1_3);
        let layer_names: Vec<*const c_char> = if options.validate {
            vec![VALIDATION_LAYER.as_ptr()]
        } else {
            vec![]
        };
        let ext_names: Vec<*const c_char> = if has_debug_utils {
            vec![ash::ext::debug_utils::NAME.as_ptr()]
        } else {
            vec![]
        };
        let enabled_validation = [vk::ValidationFeatureEnableEXT::SYNCHRONIZATION_VALIDATION];
        let mut validation_features =
            vk::ValidationFeaturesEXT::default().enabled_validation_features(&enabled_validation);
        let messages = Box::<MessageCounts>::default();
        let messenger_info = || {
            vk::DebugUtilsMessengerCreateInfoEXT::default()
                .message_severity(
                    vk::DebugUtilsMessageSeverityFlagsEXT::WARNING
                        | vk::DebugUtilsMessageSeverityFlagsEXT::ERROR,
                )
                .message_type(
                    vk::DebugUtilsMessageTypeFlagsEXT::GENERAL
                        | vk::DebugUtilsMessageTypeFlagsEXT::VALIDATION
                        | vk::DebugUtilsMessageTypeFlagsEXT::PERFORMANCE,
                )
                .pfn_user_callback(Some(on_message))
                .user_data(&*messages as *const MessageCounts as *mut _)
        };
        let mut instance_messenger_info = messenger_info();
        let mut create = vk::InstanceCreateInfo::default()
            .application_info(&app)
            .enabled_layer_names(&layer_names)
            .enabled_extension_names(&ext_names);
        if options.validate {
            create = create.push_next(&mut validation_features);
        }
        if has_debug_utils {
            // Also catches messages of instance creation itself.
            create = create.push_next(&mut instance_messenger_info);
        }
        let instance =
            unsafe { entry.create_instance(&create, None) }.context("vkCreateInstance failed")?;
        let debug_instance = if has_debug_utils {
            let loader = ash::ext::debug_utils::Instance::new(&entry, &instance);
            let messenger =
                unsafe { loader.create_debug_utils_messenger(&messenger_info(), None)? };
            Some((loader, messenger))
        } else {
            None
        };

        let physical = pick_device(&instance, options.device_index)?;
        let props = unsafe { instance.get_physical_device_properties(physical) };
        let name = props
            .device_name_as_c_str()
            .unwrap_or(c"?")
            .to_string_lossy()
            .into_owned();
        let missing = missing_features(&instance, physical);
        if !missing.is_empty() {
            bail!(
                "Vulkan device '{name}' lacks required features: {}",
                missing.join(", ")
            );
        }
        let device_exts = unsafe { instance.enumerate_device_extension_properties(physical)? };
        if !device_exts
            .iter()
            .any(|e| e.extension_name_as_c_str() == Ok(ash::khr::push_descriptor::NAME))
        {
            bail!("Vulkan device '{name}' lacks the required extension VK_KHR_push_descriptor");
        }
        let families = unsafe { instance.get_physical_device_queue_family_properties(physical) };
        let universal = vk::QueueFlags::GRAPHICS | vk::QueueFlags::COMPUTE;
        let queue_family = families
            .iter()
            .position(|f| f.queue_flags.contains(universal))
            .ok_or_else(|| anyhow!("Vulkan device '{name}' has no graphics+compute queue"))?
            as u32;
        let valid_bits = families[queue_family as usize].timestamp_valid_bits;

        let mut req = required_features();
        let priorities = [1.0];
        let queue_info = [vk::DeviceQueueCreateInfo::default()
            .queue_family_index(queue_family)
            .queue_priorities(&priorities)];
        let device_ext_names = [ash::khr::push_descriptor::NAME.as_ptr()];
        let mut features2 = vk::PhysicalDeviceFeatures2::default()
            .features(req.core)
            .push_next(&mut req.v11)
            .push_next(&mut req.v12)
            .push_next(&mut req.v13);
        let device_info = vk::DeviceCreateInfo::default()
            .queue_create_infos(&queue_info)
            .enabled_extension_names(&device_ext_names)
            .push_next(&mut features2);
        let device = unsafe { instance.create_device(physical, &device_info, None) }
            .with_context(|| format!("vkCreateDevice failed on '{name}'"))?;
        let queue = unsafe { device.get_device_queue(queue_family, 0) };
        let debug_utils =
            has_debug_utils.then(|| ash::ext::debug_utils::Device::new(&instance, &device));
        let push_descriptor = ash::khr::push_descriptor::Device::new(&instance, &device);

        let allocator = Allocator::new(&AllocatorCreateDesc {
            instance: instance.clone(),
            device: device.clone(),
            physical_device: physical,
            debug_settings: Default::default(),
            buffer_device_address: false,
            allocation_sizes: Default::default(),
        })?;
        let pipeline_cache = PipelineCache::open(&device, &props)?;
        let command_pool = unsafe {
            device.create_command_pool(
                &vk::CommandPoolCreateInfo::default()
                    .queue_family_index(queue_family)
                    .flags(vk::CommandPoolCreateFlags::RESET_COMMAND_BUFFER),
                None,
            )?
        };
        let mut timeline_type = vk::SemaphoreTypeCreateInfo::default()
            .semaphore_type(vk::SemaphoreType::TIMELINE)
            .initial_value(0);
        let timeline = unsafe {
            device.create_semaphore(
                &vk::SemaphoreCreateInfo::default().push_next(&mut timeline_type),
                None,
            )?
        };

        let timestamps = valid_bits > 0 && props.limits.timestamp_compute_and_graphics == vk::TRUE;
        let info = DeviceInfo {
            name,
            kind: device_kind(props.device_type).0.into(),
            api_version: version_string(props.api_version),
            driver: version_string(props.driver_version),
            timestamps,
        };
        let ctx = Self {
            _entry: entry,
            instance,
            debug_instance,
            messages,
            physical,
            device,
            debug_utils,
            push_descriptor,
            queue,
            queue_family,
            limits: props.limits,
            info,
            timestamp_mask: if !timestamps {
                0
            } else if valid_bits >= 64 {
                u64::MAX
            } else {
                (1u64 << valid_bits) - 1
            },
            allocator: ManuallyDrop::new(Mutex::new(allocator)),
            pipeline_cache: ManuallyDrop::new(pipeline_cache),
            command_pool: Mutex::new(command_pool),
            timeline,
            timeline_value: AtomicU64::new(0),
        };
        ctx.set_name(ctx.timeline, "frame timeline");
        ctx.set_name(command_pool, "command pool");
        Ok(ctx)
    }

    /// Names and kinds of the Vulkan 1.3 devices, in `--device` order (a short-lived instance of its own).
    pub fn list_devices() -> Result<Vec<(String, &'static str)>> {
        let entry = unsafe { ash::Entry::load() }
            .map_err(|e| anyhow!("cannot load the Vulkan loader: {e}"))?;
        let app = vk::ApplicationInfo::default().api_version(vk::API_VERSION_1_3);
        let instance = unsafe {
            entry.create_instance(
                &vk::InstanceCreateInfo::default().application_info(&app),
                None,
            )?
        };
        let devices = devices_of(&instance).map(|d| {
            d.into_iter()
                .map(|(_, name, kind, _)| (name, kind))
                .collect()
        });
        unsafe { instance.destroy_instance(None) };
        devices
    }

    /// The pipeline cache every pipeline is created with.
    pub fn pipeline_cache(&self) -> vk::PipelineCache {
        self.pipeline_cache.raw
    }

    /// Fails, naming `what`, where `bytes` are more than one storage buffer binding may hold.
    pub fn ensure_bindable(&self, what: &str, bytes: u64) -> Result<()> {
        let range = self.limits.max_storage_buffer_range as u64;
        if bytes > range {
            bail!(
                "{what} needs {} MiB in one buffer; '{}' binds at most {} MiB per storage buffer",
                bytes.div_ceil(1 << 20),
                self.info.name,
                range >> 20
            );
        }
        Ok(())
    }

    /// Size of the largest device-local memory heap, what a frame's resources must fit in.
    pub fn device_local_bytes(&self) -> u64 {
        let props = unsafe {
            self.instance
                .get_physical_device_memory_properties(self.physical)
        };
        props
            .memory_heaps_as_slice()
            .iter()
            .filter(|h| h.flags.contains(vk::MemoryHeapFlags::DEVICE_LOCAL))
            .map(|h| h.size)
            .max()
            .unwrap_or(0)
    }

    /// Bytes of GPU memory allocated now, over every live buffer and image.
    pub fn allocated_bytes(&self) -> u64 {
        self.allocator().generate_report().total_allocated_bytes
    }

    /// Validation warnings and errors so far (always 0 without `--validate`).
    pub fn messages(&self) -> &MessageCounts {
        &self.messages
    }

    pub(super) fn allocator(&self) -> std::sync::MutexGuard<'_, Allocator> {
        self.allocator.lock().expect("allocator lock")
    }

    /// Names a Vulkan object for validation messages and debuggers.
    pub fn set_name<H: vk::Handle>(&self, handle: H, name: &str) {
        if let Some(du) = &self.debug_utils {
            let name = std::ffi::CString::new(name.replace('\0', " ")).expect("no NUL left");
            let info = vk::DebugUtilsObjectNameInfoEXT::default()
                .object_handle(handle)
                .object_name(&name);
            // Naming is best effort: a failure must not stop rendering.
            let _ = unsafe { du.set_debug_utils_object_name(&info) };
        }
    }

    /// Opens a debug-utils label region in `cmd` (shown by validation messages and capture tools).
    pub fn begin_label(&self, cmd: vk::CommandBuffer, name: &str) {
        if let Some(du) = &self.debug_utils {
            let name = std::ffi::CString::new(name).unwrap_or_default();
            unsafe {
                du.cmd_begin_debug_utils_label(
                    cmd,
                    &vk::DebugUtilsLabelEXT::default().label_name(&name),
                )
            };
        }
    }

    pub fn end_label(&self, cmd: vk::CommandBuffer) {
        if let Some(du) = &self.debug_utils {
            unsafe { du.cmd_end_debug_utils_label(cmd) };
        }
    }

    /// Records `record` into a fresh command buffer, submits it on the queue signalling the next timeline value,
    /// and waits for that value on the CPU (vkWaitSemaphores; no device-wide idle).
    pub fn submit_and_wait<T>(
        &self,
        name: &str,
        record: impl FnOnce(vk::CommandBuffer) -> Result<T>,
    ) -> Result<T> {
        let pool = self.command_pool.lock().expect("command pool lock");
        let cmd = unsafe {
            self.device.allocate_command_buffers(
                &vk::CommandBufferAllocateInfo::default()
                    .command_pool(*pool)
                    .command_buffer_count(1),
            )?[0]
        };
        self.set_name(cmd, name);
        let result = (|| {
            unsafe {
                self.device.begin_command_buffer(
                    cmd,
                    &vk::CommandBufferBeginInfo::default()
                        .flags(vk::CommandBufferUsageFlags::ONE_TIME_SUBMIT),
                )?
            };
            let value = record(cmd)?;
            unsafe { self.device.end_command_buffer(cmd)? };
            let signal = self.timeline_value.fetch_add(1, Ordering::Relaxed) + 1;
            let cmd_info = [vk::CommandBufferSubmitInfo::default().command_buffer(cmd)];
            let signal_info = [vk::SemaphoreSubmitInfo::default()
                .semaphore(self.timeline)
                .value(signal)
                .stage_mask(vk::PipelineStageFlags2::ALL_COMMANDS)];
            let submit = [vk::SubmitInfo2::default()
                .command_buffer_infos(&cmd_info)
                .signal_semaphore_infos(&signal_info)];
            unsafe {
                self.device
                    .queue_submit2(self.queue, &submit, vk::Fence::null())
                    .context("vkQueueSubmit2")?;
                let semaphores = [self.timeline];
                let values = [signal];
                self.device
                    .wait_semaphores(
                        &vk::SemaphoreWaitInfo::default()
                            .semaphores(&semaphores)
                            .values(&values),
                        u64::MAX,
                    )
                    .with_context(|| format!("waiting for '{name}' on the GPU"))?;
            }
            Ok(value)
        })();
        unsafe { self.device.free_command_buffers(*pool, &[cmd]) };
        result
    }
}

/// The Vulkan 1.3 devices as (handle, name, kind, preference rank), in the order `--device` counts them.
fn devices_of(
    instance: &ash::Instance,
) -> Result<Vec<(vk::PhysicalDevice, String, &'static str, u32)>> {
    let devices = unsafe { instance.enumerate_physical_devices()? };
    Ok(devices
        .into_iter()
        .filter_map(|pd| {
            let props = unsafe { instance.get_physical_device_properties(pd) };
            (props.api_version >= vk::API_VERSION_1_3).then(|| {
                let (kind, rank) = device_kind(props.device_type);
                let name = props
                    .device_name_as_c_str()
                    .unwrap_or(c"?")
                    .to_string_lossy()
                    .into_owned();
                (pd, name, kind, rank)
            })
        })
        .collect())
}

fn pick_device(instance: &ash::Instance, index: Option<usize>) -> Result<vk::PhysicalDevice> {
    let devices = devices_of(instance)?;
    let describe = || {
        devices
            .iter()
            .enumerate()
            .map(|(i, d)| format!("{i}: {} ({})", d.1, d.2))
            .collect::<Vec<_>>()
            .join("; ")
    };
    if devices.is_empty() {
        bail!("no Vulkan 1.3 device found (for a CPU device install lavapipe: apt-get install mesa-vulkan-drivers)");
    }
    let from_env = match std::env::var(DEVICE_ENV) {
        Ok(v) => Some(
            v.parse::<usize>()
                .map_err(|_| anyhow!("{DEVICE_ENV}={v}: not a device index"))?,
        ),
        Err(_) => None,
    };
    match index.or(from_env) {
        Some(i) => devices.get(i).map(|d| d.0).ok_or_else(|| {
            anyhow!(
                "device {i} does not exist; Vulkan 1.3 devices: {}",
                describe()
            )
        }),
        None => Ok(devices.iter().min_by_key(|d| d.3).expect("non-empty").0),
    }
}

impl Drop for Context {
    fn drop(&mut self) {
        unsafe {
            // Teardown, not the frame path: every submission has already been waited for.
            let _ = self.device.device_wait_idle();
            self.device.destroy_semaphore(self.timeline, None);
            self.device
                .destroy_command_pool(*self.command_pool.get_mut().expect("pool lock"), None);
            ManuallyDrop::drop(&mut self.allocator);
            ManuallyDrop::take(&mut self.pipeline_cache).save_and_destroy(&self.device);
            self.device.destroy_device(None);
            if let Some((loader, messenger)) = self.debug_instance.take() {
                loader.destroy_debug_utils_messenger(messenger, None);
            }
            self.instance.destroy_instance(None);
        }
    }
}
