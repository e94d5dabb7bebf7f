//! The command line as users and batch pipelines drive it: outputs written, and bad input answered with a clear
//! error that names the file and the problem, exit status 1, never a panic.

mod common;
use common::gltf_builder::{plane, Geometry, GltfBuilder, Light, Material, Node};
use common::gpu::shared;
use std::path::Path;
use std::process::{Command, Output};

fn photongi(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_photongi"))
        .args(args)
        .output()
        .expect("run photongi")
}

/// Runs `render` on `scene` (16x16 unless `extra` sets a size) and asserts a clean failure whose message
/// contains every one of `expect`: exit status 1 (an error) or 2 (a usage error, from clap).
fn assert_render_fails(scene: &str, extra: &[&str], expect: &[&str]) {
    let out = tempfile::tempdir().unwrap();
    let exr = out.path().join("x.exr");
    let mut args = vec!["render", scene, "-o", exr.to_str().unwrap()];
    if !extra.contains(&"--width") {
        args.extend_from_slice(&["--width", "16", "--height", "16"]);
    }
    args.extend_from_slice(extra);
    let result = photongi(&args);
    let stderr = String::from_utf8_lossy(&result.stderr);
    assert!(
        matches!(result.status.code(), Some(1 | 2)),
        "exit status {:?} for {scene} {extra:?}; stderr:\n{stderr}",
        result.status.code()
    );
    assert!(!stderr.contains("panicked"), "panic for {scene}:\n{stderr}");
    for e in expect {
        assert!(
            stderr.contains(e),
            "stderr for {scene} {extra:?} lacks '{e}':\n{stderr}"
        );
    }
    assert!(!exr.exists(), "no output is written on failure");
}

fn lit_plane(geometry: Geometry) -> GltfBuilder {
    GltfBuilder::new()
        .material(Material::diffuse([0.5; 3]))
        .mesh(geometry, Some(0))
        .node(Node::new().mesh(0))
        .node(
            Node::new()
                .light(Light::point(1.0))
                .translation([0.0, 1.0, 0.0]),
        )
}

/// The pass names of a `--timings-json` file, in order.
fn pass_names(timings: &serde_json::Value) -> Vec<String> {
    timings["passes"]
        .as_array()
        .unwrap()
        .iter()
        .map(|p| p["pass"].as_str().unwrap().to_string())
        .collect()
}

#[test]
fn render_writes_exr_png_and_timings() {
    let out = tempfile::tempdir().unwrap();
    let (exr, png, json) = (
        out.path().join("d.exr"),
        out.path().join("d.png"),
        out.path().join("t.json"),
    );
    let result = photongi(&[
        "render",
        "-o",
        exr.to_str().unwrap(),
        "--png",
        "--width",
        "48",
        "--height",
        "32",
        "--validate",
        "--timings-json",
        json.to_str().unwrap(),
    ]);
    assert!(
        result.status.success(),
        "{}",
        String::from_utf8_lossy(&result.stderr)
    );
    let image = photongi::output::read_exr(&exr).unwrap();
    assert_eq!((image.width, image.height), (48, 32));
    let names: Vec<_> = image.layers.iter().map(|l| l.name.as_str()).collect();
    assert_eq!(
        names,
        ["", "albedo", "caustics", "depth", "direct", "indirect", "normal"]
    );
    assert_eq!(image::open(&png).unwrap().to_rgb8().dimensions(), (48, 32));
    let timings: serde_json::Value =
        serde_json::from_slice(&std::fs::read(&json).unwrap()).unwrap();
    assert_eq!(
        pass_names(&timings),
        [
            // Shadow rays (the default) need no shadow maps.
            "gbuffer",
            "impostors",
            "photons",
            "lgv inject",
            "lgv resolve",
            "direct",
            "composite",
            "readback"
        ]
    );
    assert!(timings["total_ms"].as_f64().unwrap() > 0.0);
    // Placing the probes is GPU work before the frame, reported apart from it.
    let setup = &timings["setup_passes"][0];
    assert_eq!(setup["pass"], "probe placement rays");
    assert!(setup["ms"].as_f64().unwrap() > 0.0, "{setup}");

    // Direct light only: no impostors, photons or LGV passes, and no indirect light; shadow maps asked for.
    let result = photongi(&[
        "render",
        "-o",
        exr.to_str().unwrap(),
        "--width",
        "48",
        "--height",
        "32",
        "--gather",
        "none",
        "--shadows",
        "maps",
        "--validate",
        "--timings-json",
        json.to_str().unwrap(),
    ]);
    assert!(result.status.success());
    let timings: serde_json::Value =
        serde_json::from_slice(&std::fs::read(&json).unwrap()).unwrap();
    assert_eq!(
        pass_names(&timings),
        ["shadow maps", "gbuffer", "direct", "composite", "readback"]
    );
    let image = photongi::output::read_exr(&exr).unwrap();
    assert!(image
        .layer("indirect")
        .unwrap()
        .data
        .iter()
        .all(|&v| v == 0.0));

    // Previews of two layers side by side; a missing layer is named in the error.
    let side = out.path().join("side.png");
    let exr = exr.to_str().unwrap();
    let direct = format!("{exr}:direct");
    let result = photongi(&["preview", exr, &direct, "-o", side.to_str().unwrap()]);
    assert!(result.status.success());
    assert_eq!(image::open(&side).unwrap().to_rgb8().dimensions(), (96, 32));
    let missing = format!("{exr}:nosuchlayer");
    let result = photongi(&["preview", &missing, "-o", side.to_str().unwrap()]);
    assert!(!result.status.success());
    assert!(String::from_utf8_lossy(&result.stderr).contains("nosuchlayer"));
}

#[test]
fn info_describes_the_default_scene() {
    let result = photongi(&["info"]);
    let text = String::from_utf8_lossy(&result.stdout);
    assert!(result.status.success());
    for line in ["triangles: 34", "lights: 1", "cameras: 1", "materials: 3"] {
        assert!(text.contains(line), "info lacks '{line}':\n{text}");
    }
}

#[test]
fn missing_file() {
    assert_render_fails("/nonexistent/scene.gltf", &[], &["/nonexistent/scene.gltf"]);
}

#[test]
fn truncated_bin() {
    let dir = tempfile::tempdir().unwrap();
    let path = lit_plane(plane(1.0)).write(dir.path(), "t");
    let bin = dir.path().join("t.bin");
    let len = std::fs::metadata(&bin).unwrap().len();
    std::fs::OpenOptions::new()
        .write(true)
        .open(&bin)
        .unwrap()
        .set_len(len / 2)
        .unwrap();
    assert_render_fails(path.to_str().unwrap(), &[], &["t.gltf", "t.bin"]);
}

#[test]
fn index_out_of_range() {
    let dir = tempfile::tempdir().unwrap();
    let geometry = Geometry::indexed(
        vec![[0.0; 3], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]],
        vec![0, 1, 7],
    );
    let path = lit_plane(geometry).write(dir.path(), "idx");
    assert_render_fails(path.to_str().unwrap(), &[], &["idx.gltf", "7"]);
}

#[test]
fn nan_position() {
    let dir = tempfile::tempdir().unwrap();
    let geometry = Geometry::indexed(
        vec![[0.0; 3], [f32::NAN, 0.0, 0.0], [0.0, 0.0, 1.0]],
        vec![0, 1, 2],
    );
    let path = lit_plane(geometry).write(dir.path(), "nan");
    assert_render_fails(path.to_str().unwrap(), &[], &["nan.gltf", "NaN"]);
}

#[test]
fn unsupported_required_extension() {
    let dir = tempfile::tempdir().unwrap();
    let path = lit_plane(plane(1.0))
        .require_extension("KHR_draco_mesh_compression")
        .write(dir.path(), "draco");
    assert_render_fails(
        path.to_str().unwrap(),
        &[],
        &["draco.gltf", "KHR_draco_mesh_compression"],
    );
}

#[test]
fn dangling_texture_source_of_the_original_nvpro_cornell_box() {
    let path = shared("scenes/CornellBox-GlassMirror-nvpro/cornellBox.gltf");
    assert_render_fails(
        path.to_str().unwrap(),
        &[],
        &["cornellBox.gltf", "textures[0].source"],
    );
}

#[test]
fn empty_scene() {
    let dir = tempfile::tempdir().unwrap();
    let path = GltfBuilder::new()
        .node(Node::new().light(Light::point(1.0)))
        .write(dir.path(), "empty");
    assert_render_fails(path.to_str().unwrap(), &[], &["empty.gltf", "no triangles"]);
}

#[test]
fn scene_without_lights() {
    let dir = tempfile::tempdir().unwrap();
    let path = GltfBuilder::new()
        .material(Material::diffuse([0.5; 3]))
        .mesh(plane(1.0), Some(0))
        .node(Node::new().mesh(0))
        .write(dir.path(), "dark");
    assert_render_fails(
        path.to_str().unwrap(),
        &[],
        &["dark.gltf", "no lights", "--light"],
    );
}

#[test]
fn bad_sizes() {
    let default = shared("scenes/CornellBox-Point/CornellBox-Point.gltf");
    let scene = default.to_str().unwrap();
    assert_render_fails(scene, &["--width", "0"], &["--width", "0"]);
    assert_render_fails(scene, &["--width", "1000000"], &["--width", "1000000"]);
    assert_render_fails(
        scene,
        &["--width", "16384", "--height", "16384"],
        &["GiB of GPU memory"],
    );
    assert_render_fails(scene, &["--light", "point:1,2:3"], &["point:1,2:3"]);
    assert!(Path::new(scene).exists());
}

#[test]
fn reference_then_compare_prints_metrics_json() {
    let out = tempfile::tempdir().unwrap();
    let (a, b, err) = (
        out.path().join("a.exr"),
        out.path().join("b.exr"),
        out.path().join("e.png"),
    );
    for (path, seed) in [(&a, "1"), (&b, "2")] {
        let r = photongi(&[
            "reference",
            "-o",
            path.to_str().unwrap(),
            "--width",
            "16",
            "--height",
            "12",
            "--spp",
            "4",
            "--seed",
            seed,
            "--validate",
        ]);
        assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    }
    let layers: Vec<_> = photongi::output::read_exr(&a)
        .unwrap()
        .layers
        .into_iter()
        .map(|l| l.name)
        .collect();
    assert_eq!(
        layers,
        ["", "albedo", "caustics", "depth", "direct", "indirect", "normal"]
    );
    let r = photongi(&[
        "compare",
        a.to_str().unwrap(),
        b.to_str().unwrap(),
        "--error-png",
        err.to_str().unwrap(),
    ]);
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    let json: serde_json::Value = serde_json::from_slice(&r.stdout).unwrap();
    let m = &json["metrics"];
    for key in [
        "rel_mse",
        "smape",
        "rmse",
        "mean_luminance_image",
        "mean_luminance_reference",
        "luminance_ratio",
    ] {
        assert!(m[key].as_f64().unwrap().is_finite(), "{key} in {json}");
    }
    assert!(m["rel_mse"].as_f64().unwrap() > 0.0, "two seeds differ");
    assert!(json["flip_mean"].as_f64().unwrap() > 0.0);
    assert_eq!(image::open(&err).unwrap().to_rgb8().dimensions(), (16, 12));
    // Comparing with an image of another size is an error naming both files.
    let mitsuba = shared("reference/CornellBox-Point/direct.exr");
    let r = photongi(&["compare", a.to_str().unwrap(), mitsuba.to_str().unwrap()]);
    let stderr = String::from_utf8_lossy(&r.stderr);
    assert_eq!(r.status.code(), Some(1), "{stderr}");
    assert!(
        stderr.contains("a.exr") && stderr.contains("direct.exr") && stderr.contains("16x12"),
        "{stderr}"
    );
}

#[test]
fn info_reports_light_power_and_probe_coverage() {
    let result = photongi(&["info", "--probes", "3", "--validate"]);
    let text = String::from_utf8_lossy(&result.stdout);
    assert!(
        result.status.success(),
        "{}",
        String::from_utf8_lossy(&result.stderr)
    );
    // 8 cd point light: 4 pi 8 = 100.53 W per channel.
    assert!(
        text.contains("power [100.53") && text.contains("total light power"),
        "{text}"
    );
    let coverage = |label: &str| -> f64 {
        let line = text
            .lines()
            .find(|l| l.contains(label))
            .unwrap_or_else(|| panic!("no '{label}' in {text}"));
        line.rsplit(' ').next().unwrap().parse().unwrap()
    };
    let (alone, placed) = (
        coverage("light probes alone"),
        coverage("scene probes placed"),
    );
    assert!(
        alone > 0.5 && placed > alone,
        "coverage {alone} -> {placed}"
    );
}

/// `--time` and `--animation` on what cannot be posed: a clear error naming the file and what it has.
#[test]
fn posing_what_has_no_such_animation_is_a_clear_error() {
    let boxes = shared("scenes/animated/BoxAnimated/BoxAnimated.glb");
    let boxes = boxes.to_str().unwrap();
    assert_render_fails(
        boxes,
        &["--sun", "0,-1,0:1", "--animation", "Wobble"],
        &[
            "BoxAnimated.glb",
            "no animation 'Wobble'",
            "0 'animation 0'",
        ],
    );
    assert_render_fails(
        boxes,
        &["--sun", "0,-1,0:1", "--time=-1"],
        &["--time", "-1", "expected"],
    );
    let out = tempfile::tempdir().unwrap();
    let exr = out.path().join("x.exr");
    let result = photongi(&["render", "-o", exr.to_str().unwrap(), "--time", "1"]);
    let stderr = String::from_utf8_lossy(&result.stderr);
    assert_eq!(result.status.code(), Some(1), "{stderr}");
    assert!(
        stderr.contains("the default scene has no animations"),
        "{stderr}"
    );
    let cube = shared("scenes/khronos/Box.glb");
    assert_render_fails(
        cube.to_str().unwrap(),
        &["--sun", "0,-1,0:1", "--time", "0.5"],
        &["Box.glb", "the file has no animations"],
    );
}

/// Runs `animate` into a fresh folder with `args` (after the scene); returns the folder and the output.
fn animate(scene: Option<&str>, args: &[&str]) -> (tempfile::TempDir, Output) {
    let out = tempfile::tempdir().unwrap();
    let dir = out.path().join("frames");
    let mut all = vec!["animate"];
    all.extend(scene);
    all.extend_from_slice(&[
        "-o",
        dir.to_str().unwrap(),
        "--validate",
        "--quality",
        "draft",
    ]);
    all.extend_from_slice(&["--width", "24", "--height", "24", "--photons", "2048"]);
    all.extend_from_slice(args);
    let result = photongi(&all);
    (out, result)
}

#[test]
fn animate_writes_every_frame_and_its_timings() {
    let scene = shared("scenes/AnimatedCornell/AnimatedCornell.gltf");
    let (out, result) = animate(scene.to_str(), &["--fps", "1", "--png"]);
    let stdout = String::from_utf8_lossy(&result.stdout);
    assert!(
        result.status.success(),
        "{stdout}{}",
        String::from_utf8_lossy(&result.stderr)
    );
    // 0 to 2 s at 1 fps: both ends.
    let dir = out.path().join("frames");
    let frame = |k: usize| std::fs::read(dir.join(format!("frame_{k:04}.exr"))).unwrap();
    for k in 0..3 {
        assert!(dir.join(format!("frame_{k:04}.png")).is_file());
    }
    assert!(!dir.join("frame_0003.exr").exists());
    assert!(
        frame(0) != frame(1) && frame(1) != frame(2),
        "the light moves"
    );
    let timings: serde_json::Value =
        serde_json::from_slice(&std::fs::read(dir.join("timings.json")).unwrap()).unwrap();
    let frames = timings["frames"].as_array().unwrap();
    assert_eq!(frames.len(), 3);
    assert_eq!(frames[2]["time"], 2.0);
    assert!(frames.iter().all(
        |f| f["gpu_ms"].as_f64().unwrap() > 0.0 && !f["passes"].as_array().unwrap().is_empty()
    ));
    let summary = &timings["summary"];
    for key in [
        "median_frame_ms",
        "p95_frame_ms",
        "frames_per_second",
        "first_frame_overhead_ms",
    ] {
        assert!(summary[key].as_f64().unwrap() > 0.0, "{key}: {summary}");
    }
    assert!(stdout.contains("3 frames: median"), "{stdout}");

    // A scene without animations: N frames of its still pose, bit-identical, and no flicker.
    let (out, result) = animate(None, &["--frames", "2"]);
    assert!(
        result.status.success(),
        "{}",
        String::from_utf8_lossy(&result.stderr)
    );
    let dir = out.path().join("frames");
    let read = |k: usize| std::fs::read(dir.join(format!("frame_{k:04}.exr"))).unwrap();
    assert_eq!(read(0), read(1));
    let timings: serde_json::Value =
        serde_json::from_slice(&std::fs::read(dir.join("timings.json")).unwrap()).unwrap();
    assert_eq!(timings["summary"]["mean_flicker"], 0.0);
}

#[test]
fn animate_sizes_a_sun_and_a_sky_for_where_the_scene_goes() {
    // A sun's and a sky's power is what falls on the sequence's bounds: a box that moves out of its first pose's
    // bounds was refused ("a pose emits 76 W, more than the 14.8 W the renderer was made for").
    let scene = shared("scenes/animated/BoxAnimated/BoxAnimated.glb");
    let lights = [
        "--sun",
        "0.3,-1,-0.2:3",
        "--sky",
        "0.2,0.2,0.25",
        "--fps",
        "1",
    ];
    let (out, result) = animate(scene.to_str(), &lights);
    assert!(
        result.status.success(),
        "{}",
        String::from_utf8_lossy(&result.stderr)
    );
    let timings: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out.path().join("frames/timings.json")).unwrap())
            .unwrap();
    assert!(timings["frames"].as_array().unwrap().len() >= 3);
}

#[test]
fn animate_explains_what_it_cannot_render() {
    let scene = shared("scenes/AnimatedCornell/AnimatedCornell.gltf");
    for (scene, args, expect) in [
        (None, vec![], "give --frames N"),
        (
            scene.to_str(),
            vec!["--time", "1"],
            "--time poses a still frame",
        ),
        (
            scene.to_str(),
            vec!["--animation", "spin"],
            "no animation 'spin'",
        ),
        (
            None,
            vec!["--animation", "0", "--frames", "2"],
            "no animations",
        ),
        (scene.to_str(), vec!["--fps", "0"], "frames per second"),
    ] {
        let (out, result) = animate(scene, &args);
        let stderr = String::from_utf8_lossy(&result.stderr);
        assert!(
            matches!(result.status.code(), Some(1 | 2)),
            "{args:?}: {stderr}"
        );
        assert!(
            stderr.contains(expect) && !stderr.contains("panicked"),
            "{args:?}: {stderr}"
        );
        assert!(!out.path().join("frames").join("frame_0000.exr").exists());
    }
}
