//! Every embedded SPIR-V module is accepted by a real device with validation on.

mod common;
use photongi::passes::photons::Tracer;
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

#[test]
fn every_tracer_has_a_module_of_each_shader_that_traces() {
    let names: Vec<&str> = shaders::MODULES.iter().map(|(path, _)| *path).collect();
    for shader in ["photons.comp", "specular.comp", "tracer_rays.comp"] {
        assert!(
            !names.contains(&shader),
            "{shader} is compiled once per tracer, not alone"
        );
        for tracer in Tracer::ALL {
            let module = tracer.module(shader);
            assert!(names.contains(&module.as_str()), "no module {module}");
        }
    }
}
