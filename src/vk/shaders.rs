//! The SPIR-V modules build.rs compiled from `glsl/`, embedded in the binary.

use super::Context;
use anyhow::{anyhow, Result};
use ash::vk;

include!(concat!(env!("OUT_DIR"), "/shaders.rs"));

/// SPIR-V words of the shader at `path` under `glsl/` (e.g. "direct.comp").
pub fn spirv(path: &str) -> Result<Vec<u32>> {
    let (_, bytes) = MODULES
        .iter()
        .find(|(p, _)| *p == path)
        .ok_or_else(|| anyhow!("no embedded shader '{path}'"))?;
    // include_bytes! gives no alignment guarantee; read_spv copies into u32 words and checks the magic number.
    Ok(ash::util::read_spv(&mut std::io::Cursor::new(bytes))?)
}

/// A shader module of the embedded shader `path`; the caller destroys it after pipeline creation.
pub fn create_module(ctx: &Context, path: &str) -> Result<vk::ShaderModule> {
    let words = spirv(path)?;
    let module = unsafe {
        ctx.device
            .create_shader_module(&vk::ShaderModuleCreateInfo::default().code(&words), None)?
    };
    ctx.set_name(module, path);
    Ok(module)
}
