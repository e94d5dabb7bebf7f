//! The debug-utils messenger: prints validation messages and counts warnings and errors, so that tests can
//! require a clean run, and names objects for tools like RenderDoc and for readable validation text.

use ash::vk;
use std::ffi::CStr;
use std::sync::atomic::{AtomicU32, Ordering};

/// Validation warnings and errors seen since the device was created.
#[derive(Default, Debug)]
pub struct MessageCounts {
    warnings: AtomicU32,
    errors: AtomicU32,
}

impl MessageCounts {
    pub fn warnings(&self) -> u32 {
        self.warnings.load(Ordering::Relaxed)
    }
    pub fn errors(&self) -> u32 {
        self.errors.load(Ordering::Relaxed)
    }
}

/// The messenger callback; `user_data` points at the context's [`MessageCounts`], which outlives the messenger.
pub(super) unsafe extern "system" fn on_message(
    severity: vk::DebugUtilsMessageSeverityFlagsEXT,
    kind: vk::DebugUtilsMessageTypeFlagsEXT,
    data: *const vk::DebugUtilsMessengerCallbackDataEXT<'_>,
    user_data: *mut std::ffi::c_void,
) -> vk::Bool32 {
    let counts = &*(user_data as *const MessageCounts);
    let message = if data.is_null() || (*data).p_message.is_null() {
        "(no message)".into()
    } else {
        CStr::from_ptr((*data).p_message).to_string_lossy()
    };
    let label = if severity.contains(vk::DebugUtilsMessageSeverityFlagsEXT::ERROR) {
        counts.errors.fetch_add(1, Ordering::Relaxed);
        "error"
    } else if severity.contains(vk::DebugUtilsMessageSeverityFlagsEXT::WARNING) {
        counts.warnings.fetch_add(1, Ordering::Relaxed);
        "warning"
    } else {
        return vk::FALSE;
    };
    eprintln!("vulkan {label} ({kind:?}): {message}");
    vk::FALSE
}
