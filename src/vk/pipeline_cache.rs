//! A VkPipelineCache kept on disk between runs, so that a second run does not compile its pipelines again on
//! drivers that cache them: one file per device and driver under `$PHOTONGI_CACHE_DIR`, else
//! `$XDG_CACHE_HOME/photongi`, else `~/.cache/photongi` (`PHOTONGI_CACHE_DIR=off`: no file). A file whose
//! header names another device or driver is ignored (the driver would ignore it too), and a cache that cannot
//! be read or written costs only the compiles: never an error.

use ash::vk;
use std::path::{Path, PathBuf};

/// The header of pipeline cache data (Vulkan spec: VkPipelineCacheHeaderVersionOne): length, version, vendor and
/// device IDs, the driver's cache UUID.
const HEADER_BYTES: usize = 16 + vk::UUID_SIZE;

pub struct PipelineCache {
    pub raw: vk::PipelineCache,
    /// Where it is saved; `None` without a cache folder.
    path: Option<PathBuf>,
    /// The bytes it started from, so that an unchanged cache is not written again.
    loaded: Vec<u8>,
}

/// The cache folder: `PHOTONGI_CACHE_DIR`, `XDG_CACHE_HOME/photongi` or `HOME/.cache/photongi`; `None` when
/// `PHOTONGI_CACHE_DIR` is `off` or empty, or no home is known.
fn cache_dir() -> Option<PathBuf> {
    match std::env::var_os("PHOTONGI_CACHE_DIR") {
        Some(dir) if dir.is_empty() || dir == "off" => None,
        Some(dir) => Some(dir.into()),
        None => std::env::var_os("XDG_CACHE_HOME")
            .filter(|d| !d.is_empty())
            .map(PathBuf::from)
            .or_else(|| std::env::var_os("HOME").map(|h| Path::new(&h).join(".cache")))
            .map(|d| d.join("photongi")),
    }
}

/// Whether `data` starts with a version-one header for the device of `props`.
fn header_matches(data: &[u8], props: &vk::PhysicalDeviceProperties) -> bool {
    let word = |i: usize| u32::from_le_bytes(data[4 * i..4 * i + 4].try_into().expect("4 bytes"));
    data.len() >= HEADER_BYTES
        && word(0) as usize >= HEADER_BYTES
        && word(1) == vk::PipelineCacheHeaderVersion::ONE.as_raw() as u32
        && word(2) == props.vendor_id
        && word(3) == props.device_id
        && data[16..HEADER_BYTES] == props.pipeline_cache_uuid
}

impl PipelineCache {
    /// The cache for the device of `props`, with what an earlier run saved for it.
    pub fn open(
        device: &ash::Device,
        props: &vk::PhysicalDeviceProperties,
    ) -> ash::prelude::VkResult<Self> {
        let uuid: String = props
            .pipeline_cache_uuid
            .iter()
            .map(|b| format!("{b:02x}"))
            .collect();
        let path = cache_dir().map(|d| {
            d.join(format!(
                "pipelines-{:04x}-{:04x}-{:x}-{uuid}.bin",
                props.vendor_id, props.device_id, props.driver_version
            ))
        });
        let loaded = path
            .as_ref()
            .and_then(|p| std::fs::read(p).ok())
            .filter(|data| header_matches(data, props))
            .unwrap_or_default();
        let create = |data: &[u8]| unsafe {
            device.create_pipeline_cache(
                &vk::PipelineCacheCreateInfo::default().initial_data(data),
                None,
            )
        };
        // A driver that refuses the saved data (corrupt past its header) gets an empty cache instead.
        let (raw, loaded) = match create(&loaded) {
            Ok(raw) => (raw, loaded),
            Err(_) if !loaded.is_empty() => (create(&[])?, Vec::new()),
            Err(e) => return Err(e),
        };
        Ok(Self { raw, path, loaded })
    }

    /// Writes the cache's data if it grew (to a temporary file first, then renamed: runs side by side never
    /// read half a file), and destroys it.
    pub fn save_and_destroy(self, device: &ash::Device) {
        let data = unsafe { device.get_pipeline_cache_data(self.raw) }.unwrap_or_default();
        unsafe { device.destroy_pipeline_cache(self.raw, None) };
        let Some(path) = self.path else { return };
        if data.len() <= HEADER_BYTES || data == self.loaded {
            return;
        }
        // Unique to this process and cache: several contexts of one process may save at once.
        static SAVES: std::sync::atomic::AtomicU64 = std::sync::atomic::AtomicU64::new(0);
        let save = SAVES.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
        let temporary = path.with_extension(format!("{}-{save}.tmp", std::process::id()));
        let written = path
            .parent()
            .map_or(Ok(()), std::fs::create_dir_all)
            .and_then(|()| std::fs::write(&temporary, &data))
            .and_then(|()| std::fs::rename(&temporary, &path));
        if let Err(e) = written {
            let _ = std::fs::remove_file(&temporary);
            eprintln!(
                "warning: pipeline cache {}: {e} (pipelines are compiled again next time)",
                path.display()
            );
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_header_is_accepted_only_for_its_device_and_driver() {
        let mut props = vk::PhysicalDeviceProperties {
            vendor_id: 0x10de,
            device_id: 0x2330,
            ..Default::default()
        };
        props.pipeline_cache_uuid = [7; vk::UUID_SIZE];
        let mut data = Vec::new();
        for word in [HEADER_BYTES as u32, 1, 0x10de, 0x2330] {
            data.extend_from_slice(&word.to_le_bytes());
        }
        data.extend_from_slice(&[7; vk::UUID_SIZE]);
        assert!(header_matches(&data, &props));
        assert!(
            !header_matches(&data[..HEADER_BYTES - 1], &props),
            "truncated"
        );
        let mut other_driver = data.clone();
        other_driver[20] = 8;
        assert!(!header_matches(&other_driver, &props));
        let mut other_device = data.clone();
        other_device[12] = 0;
        assert!(!header_matches(&other_device, &props));
        let mut bad_length = data;
        bad_length[0] = 4;
        assert!(!header_matches(&bad_length, &props));
    }
}
