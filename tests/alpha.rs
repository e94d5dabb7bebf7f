//! glTF alpha modes in every pass: MASK cuts the surface away below its cutoff, BLEND covers the fraction alpha of
//! what reaches it (stochastic transparency), for the camera, shadow rays, shadow maps, impostors and the path
//! tracer alike (src/scene/mod.rs `AlphaMode`).

mod common;

use common::gltf_builder::{
    grid, plane, Geometry, GltfBuilder, Light, Material, Node, Texture, TextureRef,
};
use common::gpu::{self, at};
use glam::Vec3;
use photongi::frame::{FrameSettings, GiSettings, ShadowTest};
use photongi::passes::pathtrace::PathTraceSettings;
use photongi::scene::gpu::SceneGpu;
use photongi::scene::{self, choose_camera, AlphaMode, CameraOverride};
use photongi::vk::Access;
use std::collections::BTreeSet;
use std::f32::consts::{FRAC_1_SQRT_2, PI};

/// BLEND's alpha: the floor below sees 1 - alpha of the sun, the camera 1 - alpha of the floor.
const BLEND_ALPHA: f32 = 0.25;

/// A white floor (rho 0.8) under a sun straight down (1 W/m2), and 0.5 above it two black squares of 0.8: at
/// x < 0 a MASK square whose -x half is cut away (a texture of an alpha-0 and an alpha-1 texel, nearest), at x > 0
/// a BLEND square of alpha 0.25; the camera looks straight down. The camera sees the floor through the cut half,
/// lit (rho / pi), and black where the square is there; through the BLEND square it sees 0.75 of the floor, which
/// is itself 0.75 lit: 0.5625 rho / pi.
fn squares_over_a_floor(dir: &std::path::Path) -> scene::Scene {
    let black = || Material::diffuse([0.0; 3]).specular(0.0).double_sided();
    let builder = GltfBuilder::new()
        .texture(Texture::rgba(2, 1, &[255, 255, 255, 0, 255, 255, 255, 255]).nearest())
        .material(Material::diffuse([0.8; 3]).specular(0.0))
        .material(black().base_color_texture(TextureRef::new(0)))
        .material(black())
        .mesh(plane(2.0), Some(0))
        .mesh(plane(0.8), Some(1))
        .mesh(plane(0.8), Some(2))
        .node(Node::new().mesh(0))
        .node(Node::new().mesh(1).translation([-0.5, 0.5, 0.0]))
        .node(Node::new().mesh(2).translation([0.5, 0.5, 0.0]))
        .node(Node::new().light(Light::directional(1.0)).rotation([
            -FRAC_1_SQRT_2,
            0.0,
            0.0,
            FRAC_1_SQRT_2,
        ]))
        .edit_json(|j| {
            j["materials"][1]["alphaMode"] = "MASK".into();
            j["materials"][1]["alphaCutoff"] = 0.5.into();
            j["materials"][2]["alphaMode"] = "BLEND".into();
            j["materials"][2]["pbrMetallicRoughness"]["baseColorFactor"] =
                serde_json::json!([0.0, 0.0, 0.0, BLEND_ALPHA]);
        });
    scene::load(&builder.write(dir, "alpha-squares")).unwrap()
}

/// The mean of `layer`'s red channel over the pixels that see points of the floor's rectangle [x0, x1] x [z0, z1]
/// (y = 0), and how many pixels that is.
fn floor_mean(
    image: &photongi::output::Image,
    layer: &str,
    camera: &scene::Camera,
    (x0, x1, z0, z1): (f32, f32, f32, f32),
) -> (f32, usize) {
    let steps = |a: f32, b: f32| (0..=100).map(move |i| a + (b - a) * i as f32 / 100.0);
    let pixels: BTreeSet<(u32, u32)> = steps(x0, x1)
        .flat_map(|x| steps(z0, z1).map(move |z| Vec3::new(x, 0.0, z)))
        .filter_map(|p| gpu::project(camera, image.width, image.height, p))
        .map(|(x, y, _)| (x, y))
        .collect();
    let sum: f32 = pixels.iter().map(|&(x, y)| at(image, layer, x, y)[0]).sum();
    (sum / pixels.len().max(1) as f32, pixels.len())
}

#[test]
fn mask_and_blend_cover_the_camera_shadows_and_the_path_tracer_alike() {
    let dir = tempfile::tempdir().unwrap();
    let scene = squares_over_a_floor(dir.path());
    assert_eq!(
        scene.materials[1].alpha_mode,
        AlphaMode::Mask { cutoff: 0.5 }
    );
    assert_eq!(scene.materials[2].alpha_mode, AlphaMode::Blend);
    let over = CameraOverride {
        eye: Some(Vec3::new(0.0, 3.0, 0.001)),
        target: Some(Vec3::ZERO),
        fov_deg: Some(40.0),
        select: None,
    };
    let camera = choose_camera(&scene.cameras, &over, &scene.bounds).unwrap();
    let (w, h) = (48, 48);
    let lit = 0.8 / PI;
    let blended = (1.0 - BLEND_ALPHA) * (1.0 - BLEND_ALPHA) * lit;
    // Floor rectangles seen through the cut-away half, the kept half and the BLEND square, and beside them, away
    // from the edges of what the camera sees (the squares at 0.5 hide 3 / 2.5 of their size of the floor) and of
    // the shadows (straight below the squares).
    let cut = (-0.95, -0.65, -0.35, 0.35);
    let kept = (-0.55, -0.2, -0.35, 0.35);
    let blend = (0.2, 0.85, -0.35, 0.35);
    let open = (-0.9, 0.9, 0.6, 0.9);
    let traced = gpu::path_trace(
        &scene,
        &camera,
        (w, h),
        PathTraceSettings {
            spp: 64,
            max_depth: 2,
            seed: 3,
        },
    );
    let mut images = vec![("path tracer".to_owned(), traced)];
    // With shadow rays the whole frame (photons, grids, the specular pass: all trace with alpha), with shadow maps
    // the direct light alone.
    for shadows in [ShadowTest::Rays, ShadowTest::Maps] {
        let settings = FrameSettings {
            width: w,
            height: h,
            gi: (shadows == ShadowTest::Rays).then(GiSettings::default),
            shadows,
            samples_per_pixel: 4,
            ..FrameSettings::default()
        };
        let frame = gpu::render_with(&scene, &camera, &settings);
        gpu::assert_finite(&frame.image);
        images.push((format!("render, shadows from {shadows:?}"), frame.image));
    }
    for (what, image) in &images {
        let (cut_mean, n_cut) = floor_mean(image, "direct", &camera, cut);
        let (kept_mean, n_kept) = floor_mean(image, "direct", &camera, kept);
        let (blend_mean, n_blend) = floor_mean(image, "direct", &camera, blend);
        let (open_mean, _) = floor_mean(image, "direct", &camera, open);
        eprintln!(
            "{what}: cut away {cut_mean} ({n_cut} px), kept {kept_mean} ({n_kept}), blend {blend_mean} \
             ({n_blend}; expected {blended}), open {open_mean} (expected {lit})"
        );
        assert!(n_cut > 20 && n_kept > 20 && n_blend > 50);
        assert!(
            (cut_mean / lit - 1.0).abs() < 0.01,
            "{what}: the floor through MASK's cut-away half: {cut_mean} vs {lit}"
        );
        assert!(
            kept_mean < 1e-3 * lit,
            "{what}: MASK's kept half is black: {kept_mean}"
        );
        assert!(
            (open_mean / lit - 1.0).abs() < 0.01,
            "{what}: the open floor: {open_mean} vs {lit}"
        );
        // Stochastic: the camera's coverage is stratified (exact at 4 samples for alpha 1/4), the shadow's is
        // random per ray or texel: 0.75 of about 4 x 300 binary shadow tests, a standard deviation of 1.3%.
        assert!(
            (blend_mean / blended - 1.0).abs() < 0.05,
            "{what}: the floor through the BLEND square: {blend_mean} vs {blended}"
        );
    }
}

/// The impostors the fan tracer follows see what rays see: from a probe between the floor and the squares, the
/// texels toward MASK's cut-away half see past it (nothing above: empty), toward its kept half the
/// square, and toward the BLEND square the square in a fraction alpha of them.
#[test]
fn impostor_texels_leave_out_what_mask_cuts_away_and_cover_blend_by_its_alpha() {
    let dir = tempfile::tempdir().unwrap();
    let scene = squares_over_a_floor(dir.path());
    let ctx = gpu::context();
    let scene_gpu = SceneGpu::upload(&ctx, &scene).unwrap();
    let probe = Vec3::new(0.0, 0.25, 0.0);
    let res = 64;
    let impostors = gpu::rendered_impostors(&ctx, &scene_gpu, &[probe], res);
    let texels = impostors
        .read_cube(0, Access::ColorAttachmentWrite)
        .unwrap();
    gpu::assert_no_validation_messages(&ctx);
    let (mut cut, mut kept, mut blend) = ((0, 0), (0, 0), (0, 0));
    for (k, &(distance, _)) in texels.iter().enumerate() {
        let k = k as u32;
        let d = gpu::cube_texel_direction(k / (res * res), k % res, (k / res) % res, res);
        if d.y <= 0.0 {
            continue;
        }
        // Where the texel's centre ray meets the squares' plane y = 0.5, off their edges.
        let t = 0.25 / d.y;
        let p = probe + d * t;
        let there = (distance - t).abs() < 1e-3 * t;
        let counter = match p.x {
            x if p.z.abs() > 0.38 || x.abs() > 0.88 => continue,
            x if x < -0.52 => &mut cut,
            x if x > -0.48 && x < -0.12 => &mut kept,
            x if x > 0.12 => &mut blend,
            _ => continue,
        };
        counter.0 += usize::from(there);
        counter.1 += 1;
    }
    eprintln!("texels that see the square: cut away {cut:?}, kept {kept:?}, blend {blend:?}");
    assert!(cut.1 > 100 && kept.1 > 1000 && blend.1 > 2000);
    assert_eq!(cut.0, 0, "MASK's cut-away half is not there");
    assert_eq!(kept.0, kept.1, "MASK's kept half is there");
    // Binomial: about 2700 texels, p = 0.25: a standard deviation of 0.008 in the fraction.
    let fraction = blend.0 as f32 / blend.1 as f32;
    assert!(
        (fraction - BLEND_ALPHA).abs() < 0.03,
        "BLEND covers {fraction} of the texels, alpha {BLEND_ALPHA}"
    );
}

/// `image` (`width` wide) averaged over 2 x 2 blocks: a box-filtered reference at half its size.
fn half_size(image: &[[f32; 3]], width: usize) -> Vec<[f32; 3]> {
    let height = image.len() / width;
    let mut out = Vec::with_capacity(image.len() / 4);
    for y in (0..height).step_by(2) {
        for x in (0..width).step_by(2) {
            let quad =
                [(0, 0), (1, 0), (0, 1), (1, 1)].map(|(i, j)| image[(y + j) * width + x + i]);
            out.push([0, 1, 2].map(|c| quad.iter().map(|p| p[c]).sum::<f32>() / 4.0));
        }
    }
    out
}

/// The alpha test scene (tests/data/scenes/AlphaTest: a MASK checkerboard, a BLEND square of four alphas, their
/// shadows on a floor and a wall, under a sun) rendered by default (the interactive preset) against Mitsuba 3's
/// `mask` BSDF (tests/data/reference/AlphaTest, 128 x 128 averaged to 64 x 64): measured relMSE 0.0075 for
/// direct light and 0.0079 for the whole image here (0.0040 and 0.0049 at 128 x 128; the goal: 0.05).
#[test]
fn the_alpha_test_scene_matches_mitsuba() {
    let scene = scene::load(&gpu::shared("scenes/AlphaTest/AlphaTest.gltf")).unwrap();
    let camera = choose_camera(&scene.cameras, &CameraOverride::default(), &scene.bounds).unwrap();
    let settings = photongi::scene::analysis::Quality::Interactive.settings(64, 64);
    let frame = gpu::render_with(&scene, &camera, &settings);
    for (layer, file, bound) in [("direct", "direct", 0.02), ("", "full", 0.03)] {
        let reference =
            photongi::output::read_exr(gpu::shared(&format!("reference/AlphaTest/{file}.exr")))
                .unwrap();
        let expected = half_size(&reference.rgb("").unwrap(), reference.width as usize);
        gpu::assert_image_metrics(
            &format!("AlphaTest-{file}"),
            &frame.image.rgb(layer).unwrap(),
            &expected,
            reference.width / 2,
            |m| match ((m.luminance_ratio - 1.0).abs(), m.rel_mse) {
                (r, _) if r >= 0.03 => Err(format!("mean luminance ratio {}", m.luminance_ratio)),
                (_, e) if e >= bound => Err(format!("relMSE {e} (at most {bound})")),
                _ => Ok(()),
            },
        );
    }
}

/// A scene with BLEND takes every sub-pixel sample in every pixel: at 320x320 the refined pixels' list (102400)
/// needs 1600 workgroups, dispatched in rows of 1024 (a dispatch's x is limited to 65535 groups on some devices).
/// The camera sees only the floor below the BLEND square: every row of the image is its 0.5625 rho / pi, as it is
/// where a pixel takes all 4 samples (a pixel left with its first alone is 1/4 of one sample's light).
#[test]
fn every_pixel_of_a_large_blended_frame_takes_every_sample() {
    let dir = tempfile::tempdir().unwrap();
    let scene = squares_over_a_floor(dir.path());
    let over = CameraOverride {
        eye: Some(Vec3::new(0.5, 3.0, 0.001)),
        target: Some(Vec3::new(0.5, 0.0, 0.0)),
        fov_deg: Some(11.0),
        select: None,
    };
    let camera = choose_camera(&scene.cameras, &over, &scene.bounds).unwrap();
    let (w, h) = (320, 320);
    let settings = FrameSettings {
        width: w,
        height: h,
        gi: None,
        samples_per_pixel: 4,
        ..FrameSettings::default()
    };
    let frame = gpu::render_with(&scene, &camera, &settings);
    let blended = (1.0 - BLEND_ALPHA) * (1.0 - BLEND_ALPHA) * 0.8 / PI;
    for quarter in 0..4 {
        let rows = quarter * h / 4..(quarter + 1) * h / 4;
        let sum: f32 = rows
            .flat_map(|y| (0..w).map(move |x| (x, y)))
            .map(|(x, y)| at(&frame.image, "direct", x, y)[0])
            .sum();
        let mean = sum / (w * h / 4) as f32;
        assert!(
            (mean / blended - 1.0).abs() < 0.1,
            "rows of quarter {quarter}: direct light {mean}, the BLEND square's floor {blended}"
        );
    }
}

/// A white floor (rho 0.8) of 4 m and 1 m above it an emitter facing down (emissive 1, black): `geometry`, a 1 m
/// square in the plane y = 0 facing +y, turned over; BLEND with alpha `blend` where it has one, and with an
/// emissive texture white on its -x half and black on its +x half where `textured`.
fn emitter_over_a_floor(
    dir: &std::path::Path,
    name: &str,
    geometry: Geometry,
    blend: Option<f32>,
    textured: bool,
) -> scene::Scene {
    let mut light = Material::diffuse([0.0; 3])
        .specular(0.0)
        .emissive([1.0; 3], 1.0);
    if textured {
        light = light.emissive_texture(TextureRef::new(0));
    }
    let builder = GltfBuilder::new()
        .texture(Texture::rgba(2, 1, &[255, 255, 255, 255, 0, 0, 0, 255]).nearest())
        .material(Material::diffuse([0.8; 3]).specular(0.0))
        .material(light)
        .mesh(plane(4.0), Some(0))
        .mesh(geometry, Some(1))
        .node(Node::new().mesh(0))
        .node(
            Node::new()
                .mesh(1)
                .translation([0.0, 1.0, 0.0])
                .rotation([1.0, 0.0, 0.0, 0.0]),
        )
        .edit_json(move |j| {
            if let Some(alpha) = blend {
                j["materials"][1]["alphaMode"] = "BLEND".into();
                j["materials"][1]["pbrMetallicRoughness"]["baseColorFactor"] =
                    serde_json::json!([0.0, 0.0, 0.0, alpha]);
            }
        });
    scene::load(&builder.write(dir, name)).unwrap()
}

/// A BLEND emitter emits where it is there: a 1 m quad facing down 1 m above a white floor, emissive 1, black,
/// alpha 0.5, lights the floor half as much as the same quad opaque: in the path tracer's next-event estimation
/// (its points were taken as there at full strength: 0.99x the opaque quad's light, found by review) and in the
/// emitted photons' flux.
#[test]
fn a_blended_emitter_emits_by_its_alpha() {
    let dir = tempfile::tempdir().unwrap();
    let quad = |alpha: Option<f32>| {
        let name = if alpha.is_some() { "blend" } else { "opaque" };
        emitter_over_a_floor(dir.path(), name, plane(1.0), alpha, false)
    };
    let (opaque, blend) = (quad(None), quad(Some(0.5)));
    let camera = gpu::camera_looking(&opaque, Vec3::new(0.0, 0.3, 3.0), Vec3::ZERO);
    let floor = |s: &scene::Scene| {
        let settings = PathTraceSettings {
            spp: 64,
            max_depth: 2,
            seed: 1,
        };
        let image = gpu::path_trace(s, &camera, (32, 32), settings);
        floor_mean(&image, "", &camera, (-0.5, 0.5, -0.5, 0.5)).0
    };
    let ratio = floor(&blend) / floor(&opaque);
    assert!(
        (ratio - 0.5).abs() < 0.05,
        "path tracer: the BLEND quad's light / the opaque one's {ratio}"
    );

    let flux = |s: &scene::Scene| -> f64 {
        let ctx = gpu::context();
        let scene_gpu = SceneGpu::upload(&ctx, s).unwrap();
        let impostors =
            photongi::passes::impostors::Impostors::new(&ctx, &scene_gpu, &[], 32).unwrap();
        let settings = photongi::passes::photons::PhotonSettings {
            photons: 8192,
            max_bounces: 1,
            seed: 1,
            tracing: photongi::passes::photons::TracerSettings::with(
                photongi::passes::photons::Tracer::Exact,
            ),
            batch: None,
        };
        let photons =
            photongi::passes::photons::trace_photons(&ctx, &scene_gpu, s, &impostors, &settings)
                .unwrap()
                .photons;
        gpu::assert_no_validation_messages(&ctx);
        photons
            .records
            .iter()
            .filter(|r| r.is_used())
            .map(|r| r.flux[0] as f64)
            .sum()
    };
    let ratio = flux(&blend) / flux(&opaque);
    assert!(
        (ratio - 0.5).abs() < 0.05,
        "photons: the BLEND quad's arriving flux / the opaque one's {ratio}"
    );
}

/// `render`'s direct light from an emitter reads the emitter where each shadow ray ends, as the path tracer and
/// the photons do: a 1 m quad facing down 1 m above a white floor, emissive 1, lights the floor (direct layer) 0.5x
/// as much as the same quad plain when it is BLEND with alpha 0.5, and when its emissive texture is white on its -x
/// half and black on its +x half; also as 128 triangles, which the direct pass lights by virtual point lights
/// alone (over 64: `scene::emitters::MAX_EMITTER_TRIANGLES`). Without it the floor was lit as by the plain quad.
#[test]
fn direct_light_reads_an_emitter_where_its_shadow_rays_end() {
    let dir = tempfile::tempdir().unwrap();
    let emitter = |name: &str, geometry, blend: Option<f32>, textured| {
        emitter_over_a_floor(dir.path(), name, geometry, blend, textured)
    };
    let plain = emitter("plain", plane(1.0), None, false);
    let camera = gpu::camera_looking(&plain, Vec3::new(0.0, 0.3, 3.0), Vec3::ZERO);
    let floor = |s: &scene::Scene| {
        let settings = FrameSettings {
            width: 32,
            height: 32,
            gi: None,
            ..FrameSettings::default()
        };
        let frame = gpu::render_with(s, &camera, &settings);
        floor_mean(&frame.image, "direct", &camera, (-0.5, 0.5, -0.5, 0.5)).0
    };
    let lit = floor(&plain);
    for (name, scene, tolerance) in [
        (
            "BLEND",
            emitter("blend", plane(1.0), Some(0.5), false),
            0.05,
        ),
        (
            "textured",
            emitter("textured", plane(1.0), None, true),
            0.05,
        ),
        (
            "textured, 128 triangles",
            emitter("textured-grid", grid(1.0, 8), None, true),
            0.1,
        ),
    ] {
        let ratio = floor(&scene) / lit;
        eprintln!("{name}: the floor's direct light / the plain quad's {ratio}");
        assert!(
            (ratio - 0.5).abs() < tolerance,
            "{name}: the floor's direct light / the plain quad's {ratio}"
        );
    }
}
