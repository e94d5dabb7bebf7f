//! Every embedded SPIR-V module is accepted by a real device with validation on.

mod common;
use photongi::vk::shaders;

#[test]
fn every_embedded_module_is_valid_on_the_device() {
    let ctx = common::gpu::context();
    assert!(
        shaders::MODULES.len() >= 6,
        "{} modules",
        shaders::MODULES.len()
    );
    for (path, _) in shaders::MODULES {
        let module = shaders::create_module(&ctx, path).unwrap_or_else(|e| panic!("{path}: {e}"));
        unsafe { ctx.device.destroy_shader_module(module, None) };
    }
    common::gpu::assert_no_validation_messages(&ctx);
}
