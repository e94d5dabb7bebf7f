//! Whole frames of real scenes on a validated device: finite, lit, shadowed where the geometry says, and
//! bit-identical when rendered again.

mod common;
use common::gltf_builder::{
    grid, plane, sphere, Geometry, GltfBuilder, Light, Material, Node, Texture, TextureRef,
};
use common::gpu::{self, at, luminance};
use glam::Vec3;
use photongi::frame::{FrameSettings, ShadowTest};
use photongi::passes::pathtrace::PathTraceSettings;
use photongi::scene::{self, choose_camera, CameraOverride};

#[test]
fn default_scene_is_lit_shadowed_where_the_tall_box_blocks_the_light_and_deterministic() {
    let scene = scene::load_default().unwrap();
    let camera = choose_camera(&scene.cameras, &CameraOverride::default(), &scene.bounds).unwrap();
    let (w, h) = (128, 128);
    let frame = gpu::render(&scene, &camera, w, h);
    gpu::assert_finite(&frame.image);
    let light = scene.lights[0].position;
    assert_eq!(light, Vec3::new(0.0, 1.8, 0.0));
    // The ray from the light through the middle of the tall box (centre (-0.45, 0.6, -0.45), 1.2 high) meets the
    // floor at (-0.9, 0, -0.9), outside the box's footprint: in its shadow. A floor point in the open is lit.
    let shadowed = Vec3::new(-0.9, 0.0, -0.9);
    assert!((light + (Vec3::new(-0.45, 0.9, -0.45) - light) * 2.0 - shadowed).length() < 1e-6);
    let lit = Vec3::new(0.1, 0.0, 0.6);
    let sample = |p: Vec3| {
        let (x, y, depth) = gpu::project(&camera, w, h, p).expect("on screen");
        let seen_depth = at(&frame.image, "depth", x, y)[0];
        assert!(
            (seen_depth - depth).abs() < 0.05 * depth,
            "the floor is what the pixel sees: {seen_depth} vs {depth}"
        );
        luminance(&at(&frame.image, "direct", x, y))
    };
    let (dark, bright) = (sample(shadowed), sample(lit));
    assert!(bright > 0.1, "lit floor radiance {bright}");
    assert!(
        dark < 1e-4,
        "floor in the tall box's shadow has radiance {dark}"
    );

    let again = gpu::render(&scene, &camera, w, h);
    assert_eq!(frame.image, again.image, "a second render differs");
}

#[test]
fn bevy_cornell_box_with_a_point_light_has_lit_floor_and_box_shadows() {
    let mut scene = scene::load(&gpu::shared("scenes/CornellBox-Bevy/CornellBox.glb")).unwrap();
    scene
        .lights
        .push(scene::parse_light("point:-278,500,-280:100000").unwrap());
    let over = CameraOverride {
        eye: Some(Vec3::new(-278.0, 273.0, 800.0)),
        target: Some(Vec3::new(-278.0, 273.0, -280.0)),
        fov_deg: Some(39.3),
        select: None,
    };
    let camera = choose_camera(&scene.cameras, &over, &scene.bounds).unwrap();
    let (w, h) = (96, 96);
    let frame = gpu::render(&scene, &camera, w, h);
    gpu::assert_finite(&frame.image);
    // The emissive ceiling quad is seen with its radiance (emission 100 on the front face).
    let peak = frame
        .image
        .rgb("")
        .unwrap()
        .iter()
        .map(|p| luminance(p))
        .fold(0.0, f32::max);
    assert!(
        peak > 50.0,
        "brightest pixel {peak}: the emitter is not visible"
    );
    // Floor pixels (normal up): most lit, and a real fraction in the boxes' shadows.
    let floor: Vec<f32> = (0..h)
        .flat_map(|y| (0..w).map(move |x| (x, y)))
        .filter(|&(x, y)| {
            at(&frame.image, "normal", x, y)[1] > 0.95 && at(&frame.image, "depth", x, y)[0] > 0.0
        })
        .map(|(x, y)| luminance(&at(&frame.image, "direct", x, y)))
        .collect();
    let mut sorted = floor.clone();
    sorted.sort_by(f32::total_cmp);
    let median = sorted[sorted.len() / 2];
    let dark = floor.iter().filter(|&&v| v < 0.02 * median).count() as f32 / floor.len() as f32;
    assert!(
        floor.len() > 500 && median > 0.01,
        "{} floor pixels, median {median}",
        floor.len()
    );
    assert!(
        (0.02..0.5).contains(&dark),
        "fraction of the floor in shadow {dark}"
    );
    let again = gpu::render(&scene, &camera, w, h);
    assert_eq!(frame.image, again.image, "a second render differs");
}

/// The direct AOV of a test scene (tests/data/scenes/`scene_file`) against Mitsuba's direct render (max depth 2,
/// tests/data/reference/`name`/direct.exr) at its size, with `samples` sub-pixel samples, `batches` of shadow rays
/// in penumbrae and `shadows`: mean-luminance ratio within `ratio` of 1 and relMSE below `max_rel_mse`; returns
/// the relMSE.
fn direct_against_mitsuba(
    name: &str,
    scene_file: &str,
    camera: CameraOverride,
    (samples, batches, shadows): (u32, u32, ShadowTest),
    ratio: f64,
    max_rel_mse: f64,
) -> f64 {
    let scene = scene::load(&gpu::shared(&format!("scenes/{scene_file}"))).unwrap();
    let camera = choose_camera(&scene.cameras, &camera, &scene.bounds).unwrap();
    let reference =
        photongi::output::read_exr(gpu::shared(&format!("reference/{name}/direct.exr"))).unwrap();
    let settings = FrameSettings {
        width: reference.width,
        height: reference.height,
        samples_per_pixel: samples,
        penumbra_batches: batches,
        shadows,
        // Direct light alone: its error is the pixel filter's and the shadows'.
        gi: None,
        ..FrameSettings::default()
    };
    let frame = gpu::render_with(&scene, &camera, &settings);
    let ours = frame.image.rgb("direct").unwrap();
    let mut rel_mse = f64::NAN;
    gpu::assert_image_metrics(
        &format!("{name}-direct-{samples}spp-{batches}batches-{shadows:?}"),
        &ours,
        &reference.rgb("").unwrap(),
        reference.width,
        |m| {
            rel_mse = m.rel_mse;
            if (m.luminance_ratio - 1.0).abs() >= ratio {
                Err(format!("mean luminance ratio {}", m.luminance_ratio))
            } else if m.rel_mse >= max_rel_mse {
                Err(format!("relMSE {} (at most {max_rel_mse})", m.rel_mse))
            } else {
                Ok(())
            }
        },
    );
    rel_mse
}

/// [`direct_against_mitsuba`] with shadow rays at 1 and at 4 sub-pixel samples, as many batches of shadow rays in
/// penumbrae as the presets take (relMSE below `bounds.0` and `bounds.1`), the 4 samples' relMSE less than `gain`
/// times the 1 sample's; returns the 1 sample's and the 4 samples'.
fn samples_filter_the_edges(
    name: &str,
    scene_file: &str,
    camera: impl Fn() -> CameraOverride,
    ratio: f64,
    bounds: (f64, f64),
    gain: f64,
) -> (f64, f64) {
    let direct = |samples, bound| {
        let how = (samples, samples, ShadowTest::Rays);
        direct_against_mitsuba(name, scene_file, camera(), how, ratio, bound)
    };
    let (one, four) = (direct(1, bounds.0), direct(4, bounds.1));
    assert!(
        four < gain * one,
        "{name}: 4 samples {four} vs 1 sample {one}"
    );
    (one, four)
}

/// Each pixel shaded at its centre misses the box filter's coverage on every edge; 4 multi-jittered samples
/// (the interactive preset) measured 0.00114 against 0.0076 with one, the goal of issue "pixels filtered like the
/// reference" being 0.002. With shadow maps (512^2, 2x2 PCF) instead of shadow rays the shadows' boundaries are
/// off by up to a texel: 0.0018.
#[test]
fn direct_light_matches_mitsuba_and_sub_pixel_samples_filter_its_edges() {
    let (name, file) = ("CornellBox-Point", "CornellBox-Point/CornellBox-Point.gltf");
    let (_, four) = samples_filter_the_edges(
        name,
        file,
        CameraOverride::default,
        0.03,
        (0.01, 0.0013),
        0.2,
    );
    let how = (4, 4, ShadowTest::Maps);
    let maps = direct_against_mitsuba(name, file, CameraOverride::default(), how, 0.03, 0.0022);
    assert!(
        four < 0.7 * maps,
        "shadow rays {four} vs shadow maps {maps}"
    );
}

/// A spot light's beam edge and a sun's shadows through a window, against Mitsuba: 4 samples with shadow rays
/// measured 0.00107 (the spot-lit box) and 0.00063 (the window room), one sample 0.0053 and 0.0015; the sun's
/// shadow map (1024^2 over the scene) 0.0045 at 4 samples.
#[test]
fn spot_and_sun_direct_light_match_mitsuba() {
    for (name, file, bounds) in [
        (
            "CornellBox-Spot",
            "CornellBox-Point/CornellBox-Spot.gltf",
            (0.008, 0.0012),
        ),
        ("WindowRoom", "WindowRoom/WindowRoom.gltf", (0.0025, 0.0008)),
    ] {
        samples_filter_the_edges(name, file, CameraOverride::default, 0.02, bounds, 0.6);
    }
}

/// The emissive quad's direct light: exact where the quad is wholly seen or hidden, its penumbrae from 6 shadow
/// rays a batch to a lattice of points over the quad; with 4 sub-pixel samples the first traces 4 batches there
/// (measured relMSE 0.00142, against 0.0081 with one sample and one batch; random points, each sample its own
/// batch: 0.0015 and 0.0096; the virtual point lights alone: 0.0026 and 0.0164). The 4 batches without the
/// samples: 0.0067, their penumbrae's noise gone and the edges' coverage not.
#[test]
fn emissive_direct_light_matches_mitsuba() {
    let camera = || CameraOverride {
        eye: Some(glam::Vec3::new(-278.0, 273.0, 800.0)),
        target: Some(glam::Vec3::new(-278.0, 273.0, -280.0)),
        fov_deg: Some(39.3),
        select: None,
    };
    let (name, file) = ("CornellBox-Bevy", "CornellBox-Bevy/CornellBox.glb");
    let (one, _) = samples_filter_the_edges(name, file, camera, 0.02, (0.013, 0.0021), 0.25);
    let batches =
        direct_against_mitsuba(name, file, camera(), (1, 4, ShadowTest::Rays), 0.02, 0.013);
    assert!(
        batches < 0.9 * one,
        "4 batches of shadow rays {batches} vs 1 {one}"
    );
}

/// A diffuse sphere under a square emitter, nothing else: every point sees the emitter unblocked, its points on
/// the sides only the part above their horizon. The direct pass's Lambert formula (the emitter clipped to each
/// point's horizon) against the path tracer at 2048 spp, 16 samples a pixel for the silhouette, in 4x4 blocks:
/// measured relMSE 0.00007 and mean 0.9976 (the emitter's 16 virtual point lights alone: 0.0029 and 0.90).
#[test]
fn an_unblocked_emitter_lights_a_sphere_as_the_path_tracer_does() {
    let dir = tempfile::tempdir().unwrap();
    let builder = GltfBuilder::new()
        .material(Material::diffuse([0.8, 0.8, 0.8]).specular(0.0))
        .material(Material::diffuse([0.0; 3]).emissive([1.0; 3], 4.0))
        .mesh(sphere(48), Some(0))
        .mesh(plane(2.5), Some(1))
        .node(Node::new().mesh(0))
        // Facing down, over the sphere and out of the camera's view.
        .node(
            Node::new()
                .mesh(1)
                .translation([0.0, 1.2, 0.0])
                .rotation([1.0, 0.0, 0.0, 0.0]),
        );
    let scene = scene::load(&builder.write(dir.path(), "sphere-under-emitter")).unwrap();
    let over = CameraOverride {
        eye: Some(Vec3::new(0.0, 0.0, 2.5)),
        target: Some(Vec3::ZERO),
        fov_deg: Some(30.0),
        select: None,
    };
    let camera = choose_camera(&scene.cameras, &over, &scene.bounds).unwrap();
    let size = (64, 64);
    let settings = PathTraceSettings {
        spp: 2048,
        max_depth: 2,
        seed: 5,
    };
    let reference = gpu::path_trace(&scene, &camera, size, settings);
    let frame = gpu::render_with(
        &scene,
        &camera,
        &FrameSettings {
            width: size.0,
            height: size.1,
            gi: None,
            samples_per_pixel: 16,
            ..FrameSettings::default()
        },
    );
    gpu::assert_finite(&frame.image);
    // Means over 4x4 blocks: the path tracer's noise (relMSE 0.0012 per pixel) down to where the formula's errors
    // would show.
    let blocks = |rgb: Vec<[f32; 3]>| {
        let (w, b) = (size.0 as usize, 4);
        let mut out = vec![[0.0f32; 3]; rgb.len() / (b * b)];
        for (i, p) in rgb.iter().enumerate() {
            let (x, y) = (i % w, i / w);
            let o = &mut out[(y / b) * (w / b) + x / b];
            for c in 0..3 {
                o[c] += p[c] / (b * b) as f32;
            }
        }
        out
    };
    gpu::assert_image_metrics(
        "sphere-under-emitter-direct",
        &blocks(frame.image.rgb("direct").unwrap()),
        &blocks(reference.rgb("").unwrap()),
        size.0 / 4,
        |m| {
            if m.rel_mse > 3e-4 || (m.luminance_ratio - 1.0).abs() > 0.01 {
                Err(format!(
                    "relMSE {}, mean ratio {}",
                    m.rel_mse, m.luminance_ratio
                ))
            } else {
                Ok(())
            }
        },
    );
}

/// A polished metal sphere (roughness 0.15) 12 pixels across under a point light: its highlight is narrower
/// than a pixel, so pixel samples either miss it or show the lobe's peak where the path tracer averages it over
/// the pixel. The interactive preset (4 samples, geometric specular antialiasing) against the path tracer at 2048
/// spp: no pixel above 10x the path tracer's and the image's total (all of it the highlight) within 5%; measured
/// 8.6x and 1.044 (0.984 before the first sample moved to the pixel's centre), and without the antialiasing a
/// total of 0.44 (the highlight mostly missed).
#[test]
fn a_highlight_narrower_than_a_pixel_keeps_its_energy_without_hot_pixels() {
    let dir = tempfile::tempdir().unwrap();
    let builder = GltfBuilder::new()
        .material(
            Material::diffuse([0.95, 0.9, 0.8])
                .metallic(1.0)
                .roughness(0.15),
        )
        .mesh(sphere(64), Some(0))
        .node(Node::new().mesh(0))
        .node(
            Node::new()
                .light(Light::point(50.0))
                .translation([2.0, 3.0, 4.0]),
        );
    let scene = scene::load(&builder.write(dir.path(), "metal-sphere")).unwrap();
    let over = CameraOverride {
        eye: Some(Vec3::new(0.0, 0.0, 8.0)),
        target: Some(Vec3::ZERO),
        fov_deg: Some(40.0),
        select: None,
    };
    let camera = choose_camera(&scene.cameras, &over, &scene.bounds).unwrap();
    let size = (64, 64);
    let reference = gpu::path_trace(
        &scene,
        &camera,
        size,
        // The highlight is small: 2048 spp keep the path tracer's own noise in its total near 1%.
        PathTraceSettings {
            spp: 2048,
            max_depth: 2,
            seed: 3,
        },
    );
    let reference: Vec<f32> = reference
        .rgb("")
        .unwrap()
        .iter()
        .map(|p| luminance(p))
        .collect();
    let peak = reference.iter().copied().fold(0.0, f32::max);
    let render = |specular_aa| {
        let settings = FrameSettings {
            width: size.0,
            height: size.1,
            gi: None,
            samples_per_pixel: 4,
            specular_aa,
            ..FrameSettings::default()
        };
        let frame = gpu::render_with(&scene, &camera, &settings);
        gpu::assert_finite(&frame.image);
        let ours: Vec<f32> = frame
            .image
            .rgb("")
            .unwrap()
            .iter()
            .map(|p| luminance(p))
            .collect();
        // The brightest pixel relative to the path tracer's there (pixels the reference leaves dark count
        // against a thousandth of its peak), and the totals' ratio.
        let hottest = ours
            .iter()
            .zip(&reference)
            .map(|(&o, &r)| o / r.max(1e-3 * peak))
            .fold(0.0, f32::max);
        let total = ours.iter().sum::<f32>() / reference.iter().sum::<f32>();
        eprintln!(
            "specular AA {specular_aa}: hottest pixel {hottest}x the path tracer's, total {total}"
        );
        (hottest, total)
    };
    let (hottest, total) = render(true);
    assert!(hottest <= 10.0, "a pixel {hottest}x the path tracer's");
    assert!(
        (total - 1.0).abs() <= 0.05,
        "highlight total {total}x the path tracer's"
    );
    // Without the widening, 4 samples a pixel catch the highlight only where one falls on it.
    let (_, unfiltered) = render(false);
    assert!(
        (unfiltered - 1.0).abs() > 4.0 * (total - 1.0).abs(),
        "highlight total without specular antialiasing {unfiltered}x, with it {total}x"
    );
}

/// COLOR_0 multiplies the base colour wherever a surface is shaded: a floor whose vertices are orange
/// (1, 0.25, 0) beside a white wall, under a point light. The G-buffer's albedo and the path tracer's are the base
/// colour times it; the floor's direct light keeps its channels' ratios; the light the floor throws on the wall
/// (photons, gathered by the LGV) has no blue, as in the path tracer.
#[test]
fn vertex_colours_multiply_the_base_colour_in_every_pass() {
    let dir = tempfile::tempdir().unwrap();
    let orange = [1.0, 0.25, 0.0];
    let builder = GltfBuilder::new()
        .material(Material::diffuse([0.8; 3]).specular(0.0))
        .mesh(plane(2.0).colors(vec![orange; 4]), Some(0))
        .mesh(plane(2.0), Some(0))
        .node(Node::new().mesh(0))
        // The wall at x = -1, facing +X.
        .node(Node::new().mesh(1).translation([-1.0, 1.0, 0.0]).rotation([
            0.0,
            0.0,
            -std::f32::consts::FRAC_1_SQRT_2,
            std::f32::consts::FRAC_1_SQRT_2,
        ]))
        .node(
            Node::new()
                .light(Light::point(2.0))
                .translation([0.0, 1.5, 0.0]),
        );
    let scene = scene::load(&builder.write(dir.path(), "vertex-colours")).unwrap();
    assert!(scene.vertices.iter().any(|v| v.color[..3] == orange));
    let over = CameraOverride {
        eye: Some(Vec3::new(1.8, 1.2, 0.0)),
        target: Some(Vec3::new(-0.5, 0.5, 0.0)),
        fov_deg: Some(60.0),
        select: None,
    };
    let camera = choose_camera(&scene.cameras, &over, &scene.bounds).unwrap();
    let (w, h) = (48, 48);
    let frame = gpu::render(&scene, &camera, w, h);
    gpu::assert_finite(&frame.image);
    let traced = gpu::path_trace(
        &scene,
        &camera,
        (w, h),
        PathTraceSettings {
            spp: 256,
            max_depth: 3,
            seed: 4,
        },
    );
    let floor = gpu::project(&camera, w, h, Vec3::new(0.2, 0.0, 0.3)).expect("floor on screen");
    let wall = gpu::project(&camera, w, h, Vec3::new(-1.0, 0.8, 0.2)).expect("wall on screen");
    for (what, image) in [("render", &frame.image), ("path tracer", &traced)] {
        let albedo = at(image, "albedo", floor.0, floor.1);
        assert!(
            (albedo[0] - 0.8).abs() < 1e-3 && (albedo[1] - 0.2).abs() < 1e-3 && albedo[2] == 0.0,
            "{what}: floor albedo {albedo:?}"
        );
        let lit = at(image, "direct", floor.0, floor.1);
        assert!(
            lit[0] > 0.0 && (lit[1] / lit[0] - 0.25).abs() < 1e-3 && lit[2] == 0.0,
            "{what}: floor direct {lit:?}"
        );
    }
    // The wall is white: its indirect light is the floor's colour (and the wall's own bounces of it).
    let ours = at(&frame.image, "indirect", wall.0, wall.1);
    let theirs = at(&traced, "indirect", wall.0, wall.1);
    eprintln!("wall indirect: render {ours:?}, path tracer {theirs:?}");
    for (what, rgb) in [("render", &ours), ("path tracer", &theirs)] {
        assert!(
            rgb[0] > 0.0 && rgb[2] == 0.0 && (rgb[1] / rgb[0] - 0.25).abs() < 0.05,
            "{what}: wall indirect {rgb:?}"
        );
    }
}

/// A normal map turns the shading normal wherever a surface is shaded: a floor (uvs along +x and +z) whose normal
/// map tilts every normal by 30 degrees toward +u, with tangents from MikkTSpace (no TANGENT in the file), lit by a
/// sun straight above. The G-buffer's normal is the tilted one, and `render`'s direct light and the path tracer's
/// are rho / pi x E cos 30.
#[test]
fn a_normal_map_tilts_the_shading_normal_in_the_raster_and_ray_passes() {
    let dir = tempfile::tempdir().unwrap();
    let tilt = 30f32.to_radians();
    let (normal_map, texel) = Texture::tilted_normals(tilt);
    let builder = GltfBuilder::new()
        .texture(normal_map)
        .material(Material::diffuse([0.8; 3]).specular(0.0))
        .mesh(plane(2.0), Some(0))
        .node(Node::new().mesh(0))
        .node(Node::new().light(Light::directional(1.0)).rotation([
            -std::f32::consts::FRAC_1_SQRT_2,
            0.0,
            0.0,
            std::f32::consts::FRAC_1_SQRT_2,
        ]))
        .edit_json(|j| {
            j["materials"][0]["normalTexture"] = serde_json::json!({"index": 0, "scale": 1.0})
        });
    let scene = scene::load(&builder.write(dir.path(), "normal-map")).unwrap();
    assert!(
        (scene.lights[0].direction - Vec3::NEG_Y).length() < 1e-5,
        "the sun shines straight down"
    );
    let over = CameraOverride {
        eye: Some(Vec3::new(0.0, 2.0, 0.5)),
        target: Some(Vec3::ZERO),
        fov_deg: Some(40.0),
        select: None,
    };
    let camera = choose_camera(&scene.cameras, &over, &scene.bounds).unwrap();
    let (w, h) = (16, 16);
    let settings = FrameSettings {
        width: w,
        height: h,
        gi: None,
        ..FrameSettings::default()
    };
    let frame = gpu::render_with(&scene, &camera, &settings);
    let traced = gpu::path_trace(
        &scene,
        &camera,
        (w, h),
        PathTraceSettings {
            spp: 16,
            max_depth: 2,
            seed: 1,
        },
    );
    // The quantised texel's normal in the frame tangent = +x (along +u), bitangent = -z (up the image: toward
    // decreasing v, as glTF's tangents have it), normal = +y.
    let m = Vec3::from(texel.map(|c| c as f32 / 255.0 * 2.0 - 1.0));
    let tilted = Vec3::new(m.x, m.z, -m.y).normalize();
    let expected = 0.8 / std::f32::consts::PI * tilted.y;
    let normal = Vec3::from_slice(&at(&frame.image, "normal", 8, 8));
    assert!(
        normal.distance(tilted) < 1e-3,
        "G-buffer normal {normal} vs {tilted}"
    );
    for (what, image) in [("render", &frame.image), ("path tracer", &traced)] {
        let lit = at(image, "direct", 8, 8)[0];
        assert!(
            (lit / expected - 1.0).abs() < 0.01,
            "{what}: {lit} vs {expected}"
        );
    }
}

/// The scene `builder` writes (as `name`), seen from 2 m straight above the origin with a vertical field of view
/// of `fov_deg` at `w` x `h`: its camera, `render`'s frame without indirect light, and the path tracer's image
/// (`spp` samples, `max_depth` hits).
fn seen_from_above(
    builder: &GltfBuilder,
    name: &str,
    fov_deg: f32,
    (w, h): (u32, u32),
    (spp, max_depth): (u32, u32),
) -> (
    scene::Camera,
    photongi::output::Image,
    photongi::output::Image,
) {
    let dir = tempfile::tempdir().unwrap();
    let scene = scene::load(&builder.write(dir.path(), name)).unwrap();
    assert!(scene.warnings.is_empty(), "{:?}", scene.warnings);
    let over = CameraOverride {
        eye: Some(Vec3::new(0.0, 2.0, 0.01)),
        target: Some(Vec3::ZERO),
        fov_deg: Some(fov_deg),
        select: None,
    };
    let camera = choose_camera(&scene.cameras, &over, &scene.bounds).unwrap();
    let settings = FrameSettings {
        width: w,
        height: h,
        gi: None,
        ..FrameSettings::default()
    };
    let frame = gpu::render_with(&scene, &camera, &settings);
    let settings = PathTraceSettings {
        spp,
        max_depth,
        seed: 1,
    };
    let traced = gpu::path_trace(&scene, &camera, (w, h), settings);
    (camera, frame.image, traced)
}

/// TEXCOORD_1 where a texture asks for it: a floor whose TEXCOORD_0 is all zeros and TEXCOORD_1 runs over the
/// texture, base colour from a texture of a red and a green texel read through TEXCOORD_1: the G-buffer's and the
/// path tracer's albedo are red on the floor's -x half and green on its +x half.
#[test]
fn a_texture_on_texcoord_1_is_read_through_it() {
    let builder = GltfBuilder::new()
        .texture(Texture::rgba(2, 1, &[255, 0, 0, 255, 0, 255, 0, 255]).nearest())
        .material(
            Material::diffuse([1.0; 3])
                .specular(0.0)
                .base_color_texture(TextureRef::new(0).tex_coord(1)),
        )
        .mesh(
            plane(2.0).uvs(vec![[0.0, 0.0]; 4]).uvs1(vec![
                [0.0, 1.0],
                [1.0, 1.0],
                [1.0, 0.0],
                [0.0, 0.0],
            ]),
            Some(0),
        )
        .node(Node::new().mesh(0))
        .node(
            Node::new()
                .light(Light::point(1.0))
                .translation([0.0, 1.0, 0.0]),
        );
    let (w, h) = (16, 16);
    let (camera, frame, traced) = seen_from_above(&builder, "texcoord-1", 40.0, (w, h), (4, 2));
    let left = gpu::project(&camera, w, h, Vec3::new(-0.4, 0.0, 0.0)).expect("on screen");
    let right = gpu::project(&camera, w, h, Vec3::new(0.4, 0.0, 0.0)).expect("on screen");
    for (what, image) in [("render", &frame), ("path tracer", &traced)] {
        assert_eq!(
            at(image, "albedo", left.0, left.1),
            vec![1.0, 0.0, 0.0],
            "{what}: -x half"
        );
        assert_eq!(
            at(image, "albedo", right.0, right.1),
            vec![0.0, 1.0, 0.0],
            "{what}: +x half"
        );
    }
}

/// Each texture is its own layer of the ray passes' texture arrays: two floors side by side, one with a red and one
/// with a green 1 x 1 base-colour texture, have those albedos in the path tracer as in the G-buffer.
#[test]
fn every_texture_of_a_scene_reaches_the_ray_passes() {
    let textured = |t| {
        Material::diffuse([1.0; 3])
            .specular(0.0)
            .base_color_texture(TextureRef::new(t))
    };
    let builder = GltfBuilder::new()
        .texture(Texture::rgba(1, 1, &[255, 0, 0, 255]))
        .texture(Texture::rgba(1, 1, &[0, 255, 0, 255]))
        .material(textured(0))
        .material(textured(1))
        .mesh(plane(1.0), Some(0))
        .mesh(plane(1.0), Some(1))
        .node(Node::new().mesh(0).translation([-0.5, 0.0, 0.0]))
        .node(Node::new().mesh(1).translation([0.5, 0.0, 0.0]))
        .node(
            Node::new()
                .light(Light::point(1.0))
                .translation([0.0, 1.0, 0.0]),
        );
    let (w, h) = (16, 16);
    let (camera, frame, traced) = seen_from_above(&builder, "two-textures", 40.0, (w, h), (4, 2));
    for (x, rgb) in [(-0.5, [1.0, 0.0, 0.0]), (0.5, [0.0, 1.0, 0.0])] {
        let (px, py, _) = gpu::project(&camera, w, h, Vec3::new(x, 0.0, 0.0)).expect("on screen");
        for (what, image) in [("render", &frame), ("path tracer", &traced)] {
            assert_eq!(
                at(image, "albedo", px, py),
                rgb.to_vec(),
                "{what}: floor at x = {x}"
            );
        }
    }
}

/// A white floor of `geometry` whose base colour is an n x n texture of `rgba`, under a point light 1 m above.
fn textured_floor(n: u32, rgba: &[u8], geometry: Geometry) -> GltfBuilder {
    GltfBuilder::new()
        .texture(Texture::rgba(n, n, rgba))
        .material(
            Material::diffuse([1.0; 3])
                .specular(0.0)
                .base_color_texture(TextureRef::new(0)),
        )
        .mesh(geometry, Some(0))
        .node(Node::new().mesh(0))
        .node(
            Node::new()
                .light(Light::point(1.0))
                .translation([0.0, 1.0, 0.0]),
        )
}

/// Textures are mipmapped for the camera: a floor with a checkerboard of 1-texel black and white squares (256 x 256
/// over 2 m), seen from far enough that a pixel covers about 8 x 8 texels. Every pixel's albedo in the G-buffer
/// is near the checkerboard's average (linear 0.5, for the path tracer too: its albedo averages the pixel's area);
/// sampled at full resolution they would be black or white.
#[test]
fn a_minified_texture_is_filtered_by_its_mip_levels() {
    let n = 256;
    let rgba: Vec<u8> = (0..n * n)
        .flat_map(|i| {
            let c = if (i % n + i / n) % 2 == 0 { 255 } else { 0 };
            [c, c, c, 255]
        })
        .collect();
    let builder = textured_floor(n, &rgba, plane(2.0));
    let (_, frame, traced) = seen_from_above(&builder, "checkerboard", 60.0, (24, 24), (64, 1));
    let mut worst = (0.0f32, 0.0f32);
    for y in 6..18 {
        for x in 6..18 {
            let ours = at(&frame, "albedo", x, y)[0];
            let theirs = at(&traced, "albedo", x, y)[0];
            worst = (
                worst.0.max((ours - 0.5).abs()),
                worst.1.max((theirs - 0.5).abs()),
            );
        }
    }
    eprintln!(
        "largest distance from 0.5 of a pixel's albedo: render {}, path tracer {}",
        worst.0, worst.1
    );
    assert!(worst.0 < 0.1, "render: {}", worst.0);
    assert!(worst.1 < 0.1, "path tracer: {}", worst.1);
}

/// A texture on triangles smaller than a pixel is filtered as on large ones: a floor of 2 triangles and the same
/// floor of 48 x 48 squares, base colour from stripes 8 texels wide (64 x 64 texels, about 2 a pixel), have the
/// same albedo in the G-buffer. A fragment's texture footprint comes from its 2x2 quad's coordinates, and the quad's
/// pixels off the triangle (helper invocations) read zeros from storage buffers on lavapipe: with the material's
/// uv transform applied there, every small triangle's footprint spanned the whole texture and its coarsest mip
/// level (the mean grey) shaded it (found on a Khronos helmet whose emission came out at 0.5x the path tracer's).
#[test]
fn a_texture_on_small_triangles_is_filtered_as_on_large_ones() {
    let n = 64;
    let rgba: Vec<u8> = (0..n * n)
        .flat_map(|i| {
            let c = if (i % n) / 8 % 2 == 0 { 255 } else { 0 };
            [c, c, c, 255]
        })
        .collect();
    let floor = |geometry| textured_floor(n, &rgba, geometry);
    let (w, h) = (40, 40);
    let (_, large, _) = seen_from_above(&floor(plane(2.0)), "large", 50.0, (w, h), (1, 1));
    let (_, small, _) = seen_from_above(&floor(grid(2.0, 48)), "small", 50.0, (w, h), (1, 1));
    let (mut worst, mut contrast) = (0.0f32, (1.0f32, 0.0f32));
    for y in 8..32 {
        for x in 8..32 {
            let (a, b) = (at(&large, "albedo", x, y)[0], at(&small, "albedo", x, y)[0]);
            worst = worst.max((a - b).abs());
            contrast = (contrast.0.min(b), contrast.1.max(b));
        }
    }
    eprintln!(
        "largest albedo difference {worst}; small triangles' albedo from {} to {}",
        contrast.0, contrast.1
    );
    assert!(
        worst < 0.05,
        "small triangles' albedo differs by up to {worst}"
    );
    assert!(
        contrast.1 - contrast.0 > 0.8,
        "the stripes are lost: {contrast:?}"
    );
}

/// The Khronos NormalTangentTest (normal maps with MikkTSpace tangents, a base-colour atlas, mirror-smooth and
/// rough texels) under a sun, against Mitsuba 3 with glTF's normal mapping (tests/data/reference/NormalTangentTest,
/// made by tools/mitsuba-render.py: its README has the commands). Direct light at the interactive preset's 4
/// samples, 128 x 128: measured relMSE 0.0063, ratio 1.000 (the goal: 0.02; 0.0177 before the G-buffer's
/// texture footprints were fixed, `a_texture_on_small_triangles_is_filtered_as_on_large_ones`). Part of what is
/// left is the base colour's mip levels at 16 texels a pixel: the atlas's charts bleed into each other along their
/// seams (without mipmaps 0.0036); roughness and normals are read at full resolution.
#[test]
fn the_normal_map_test_model_matches_mitsuba() {
    let camera = CameraOverride {
        eye: Some(Vec3::new(0.0, -0.125, 4.6)),
        target: Some(Vec3::new(0.0, -0.125, 0.0)),
        fov_deg: Some(30.0),
        select: None,
    };
    let path = gpu::shared("scenes/khronos/NormalTangentTest.glb");
    let mut scene = scene::load(&path).unwrap();
    scene.lights.push(scene::parse_sun("1,-1,-2:3").unwrap());
    let camera = choose_camera(&scene.cameras, &camera, &scene.bounds).unwrap();
    let reference =
        photongi::output::read_exr(gpu::shared("reference/NormalTangentTest/direct.exr")).unwrap();
    let settings = FrameSettings {
        width: reference.width,
        height: reference.height,
        samples_per_pixel: 4,
        gi: None,
        ..FrameSettings::default()
    };
    let frame = gpu::render_with(&scene, &camera, &settings);
    gpu::assert_image_metrics(
        "NormalTangentTest-direct",
        &frame.image.rgb("direct").unwrap(),
        &reference.rgb("").unwrap(),
        reference.width,
        |m| match ((m.luminance_ratio - 1.0).abs(), m.rel_mse) {
            (r, _) if r >= 0.05 => Err(format!("mean luminance ratio {}", m.luminance_ratio)),
            (_, e) if e >= 0.02 => Err(format!("relMSE {e} (at most 0.02)")),
            _ => Ok(()),
        },
    );
}

/// Mean luminance of `layer` over rows [y0, y1).
fn rows_luminance(image: &photongi::output::Image, layer: &str, y0: u32, y1: u32) -> f32 {
    let mut sum = 0.0;
    for y in y0..y1 {
        for x in 0..image.width {
            sum += luminance(&at(image, layer, x, y));
        }
    }
    sum / ((y1 - y0) * image.width) as f32
}

/// A frame whose AOVs (96 bytes a pixel) are more than one storage buffer binding holds on lavapipe (128 MiB:
/// 1.4 Mpx; a 1920x1080 frame is 199 MB) and whose reference sums (80 bytes) are too: every row is rendered (the
/// rows past 128 MiB were black), with no validation message. The bottom quarter's direct light (the floor) is
/// that of the same view at an eighth of the size, and the path tracer's there agrees with it. Direct light alone
/// keeps it cheap.
#[test]
fn a_frame_larger_than_a_storage_buffer_binding_renders_every_row() {
    let scene = scene::load_default().unwrap();
    let camera = choose_camera(&scene.cameras, &CameraOverride::default(), &scene.bounds).unwrap();
    let direct_only = |width, height| FrameSettings {
        width,
        height,
        gi: None,
        ..FrameSettings::default()
    };
    let (w, h) = (1376, 1248);
    let frame = gpu::render_with(&scene, &camera, &direct_only(w, h));
    gpu::assert_finite(&frame.image);
    let small = gpu::render_with(&scene, &camera, &direct_only(w / 8, h / 8));
    let reference = gpu::path_trace(
        &scene,
        &camera,
        (w, h),
        PathTraceSettings {
            spp: 1,
            max_depth: 2,
            ..Default::default()
        },
    );
    let bottom = |image: &photongi::output::Image| {
        rows_luminance(image, "direct", image.height * 3 / 4, image.height)
    };
    let (large, small, traced) = (
        bottom(&frame.image),
        bottom(&small.image),
        bottom(&reference),
    );
    eprintln!(
        "bottom quarter's direct light: {large} ({small} at 1/8 the size; path tracer {traced})"
    );
    assert!(
        small > 0.0 && (large / small - 1.0).abs() < 0.05,
        "the bottom quarter's direct light {large}, {small} at an eighth of the size"
    );
    assert!(
        (traced / large - 1.0).abs() < 0.05,
        "the bottom quarter's path-traced direct light {traced}, rendered {large}"
    );
}

/// A tinted solid glass sphere (tests/data/scenes/CornellBox-GlassSphere/point.gltf, its glass given a colour)
/// is followed through its back face whatever the tint: its red channel does not depend on how much green and
/// blue it passes. The specular pass took a surface whose delta lobes summed to less than half of white over
/// R, G and B as not delta and shaded it as opaque: a transmitting one came out black (review: the sphere's mean
/// red 0.126 for a tint of (0.8, 0.3, 0.3), 0.279 for (0.8, 0.35, 0.35)). It now follows the delta lobes where
/// they reflect more than the surface's other lobes.
#[test]
fn a_tinted_glass_sphere_passes_its_red_whatever_its_green() {
    let mut scene = scene::load(&gpu::shared("scenes/CornellBox-GlassSphere/point.gltf")).unwrap();
    let glass = scene
        .materials
        .iter()
        .position(|m| m.name == "glass")
        .unwrap();
    let camera = choose_camera(&scene.cameras, &CameraOverride::default(), &scene.bounds).unwrap();
    let mut settings = FrameSettings {
        width: 40,
        height: 30,
        ..FrameSettings::default()
    };
    settings.gi.as_mut().unwrap().photons.photons = 4096;
    let mut red = |tint: [f32; 3]| -> f64 {
        scene.materials[glass].base_color = [tint[0], tint[1], tint[2], 1.0];
        let image = gpu::render_with(&scene, &camera, &settings).image;
        let (w, h) = (image.width, image.height);
        (0..h)
            .flat_map(|y| (0..w).map(move |x| (x, y)))
            .map(|(x, y)| at(&image, "", x, y)[0] as f64)
            .sum::<f64>()
            / (w * h) as f64
    };
    let (a, b) = (red([0.8, 0.3, 0.3]), red([0.8, 0.35, 0.35]));
    assert!(
        (a / b - 1.0).abs() < 0.01,
        "mean red {a} with (0.8, 0.3, 0.3) against {b} with (0.8, 0.35, 0.35)"
    );
}
