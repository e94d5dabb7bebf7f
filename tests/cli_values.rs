//! Command-line values that cannot work are usage errors (exit status 2, like a malformed command line) whose
//! message names the option; a missing output folder is named once, before any rendering; `photons` writes PNGs
//! only when asked; `--version` names the git revision.

use std::path::Path;
use std::process::{Command, Output};

fn photongi_in(dir: &Path, args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_photongi"))
        .current_dir(dir)
        .args(args)
        .output()
        .expect("run photongi")
}

fn photongi(args: &[&str]) -> Output {
    photongi_in(Path::new(env!("CARGO_MANIFEST_DIR")), args)
}

#[test]
fn values_that_cannot_work_are_usage_errors_naming_the_option() {
    let cases: &[(&[&str], &str)] = &[
        (
            &["render", "--eye", "0,1,2", "--target", "0,1,2"],
            "--eye and --target",
        ),
        (
            &["reference", "--eye=1,1,1", "--target=1,1,1"],
            "--eye and --target",
        ),
        (&["render", "--eye=0,1e30,0"], "--eye"),
        (&["render", "--target=nan,0,0"], "--target"),
        (&["render", "--probe=0,0,inf"], "--probe"),
        (&["render", "--exposure", "nan"], "--exposure"),
        (&["render", "--exposure=-inf"], "--exposure"),
        (
            &["preview", "a.exr", "-o", "a.png", "--exposure", "1e39"],
            "--exposure",
        ),
        (&["render", "--fov", "0"], "--fov"),
        (&["render", "--fov", "180"], "--fov"),
        (&["render", "--fov", "NaN"], "--fov"),
        (&["render", "--aa", "3"], "--aa"),
        (&["render", "--aa", "0"], "--aa"),
        (&["bench", "--aa", "512"], "--aa"),
        (&["render", "--penumbra-batches", "0"], "--penumbra-batches"),
        (
            &["render", "--penumbra-batches", "257"],
            "--penumbra-batches",
        ),
        (&["render", "--sslgv-radius=-1"], "--sslgv-radius"),
        (&["render", "--splat-radius", "0"], "--splat-radius"),
        (&["render", "--splat-radius", "inf"], "--splat-radius"),
        (&["render", "--coverage", "1.5"], "--coverage"),
        (&["render", "--fan-tolerance=-0.1"], "--fan-tolerance"),
        (&["render", "--fan-intervals", "1"], "--fan-intervals"),
        (&["render", "--search-steps", "0"], "--search-steps"),
        (
            &["render", "--lgv-iterations", "4000000000"],
            "--lgv-iterations",
        ),
        (&["render", "--light", "point:0,1e30,0:1"], "--light"),
        (&["render", "--light", "point:0,1,0:nan"], "--light"),
        (&["render", "--sun", "0,-1,0:inf"], "--sun"),
        (&["photons", "--tolerance", "0"], "--tolerance"),
        (&["bench", "--sslgv-radius", "0.02,-1"], "--sslgv-radius"),
        (&["bench", "--lgv-res", "0"], "--lgv-res"),
        (
            &["bench", "--lgv-iterations", "auto,5000"],
            "--lgv-iterations",
        ),
        (&["bench", "--probes", "100"], "--probes"),
        (&["info", "--probes", "100"], "--probes"),
        (&["animate", "-o", "frames", "--time", "1"], "--time"),
    ];
    for (args, option) in cases {
        let out = photongi(args);
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{args:?}: {stderr}");
        assert!(
            stderr.starts_with("error: ")
                && stderr.contains(option)
                && !stderr.contains("panicked"),
            "{args:?} does not name {option}: {stderr}"
        );
    }
}

#[test]
fn a_missing_output_folder_is_named_once_before_rendering() {
    let dir = tempfile::tempdir().unwrap();
    let exr = dir.path().join("no/such/folder/x.exr");
    let out = photongi(&[
        "render",
        "-o",
        exr.to_str().unwrap(),
        "--width",
        "8",
        "--height",
        "8",
    ]);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{stderr}");
    let message = stderr.lines().last().unwrap();
    assert_eq!(
        message,
        format!(
            "error: {}: the folder {} does not exist",
            exr.display(),
            exr.parent().unwrap().display()
        )
    );
    assert!(
        !stderr.contains("device:"),
        "fails before opening a device: {stderr}"
    );
}

#[test]
fn photons_writes_pngs_only_when_asked() {
    let cwd = tempfile::tempdir().unwrap();
    let tiny = [
        "photons",
        "--tracer",
        "exact",
        "--photons",
        "64",
        "--probes",
        "0",
        "--impostor-res",
        "16",
        "--png-size",
        "8",
        "--validate",
    ];
    let out = photongi_in(cwd.path(), &tiny);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let written: Vec<_> = std::fs::read_dir(cwd.path()).unwrap().collect();
    assert!(written.is_empty(), "photons wrote {written:?} unasked");

    let prefix = cwd.path().join("hits");
    let out = photongi_in(
        cwd.path(),
        &[&tiny[..], &["--png-prefix", prefix.to_str().unwrap()]].concat(),
    );
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let png = cwd.path().join("hits-exact.png");
    assert_eq!(image::open(&png).unwrap().to_rgb8().dimensions(), (8, 8));
}

#[test]
fn version_names_the_git_revision() {
    let out = photongi(&["--version"]);
    assert!(out.status.success());
    let version = String::from_utf8_lossy(&out.stdout);
    let revision = version
        .trim()
        .strip_prefix(concat!("photongi ", env!("CARGO_PKG_VERSION"), " (git "))
        .and_then(|rest| rest.strip_suffix(')'))
        .unwrap_or_else(|| panic!("'{version}' is not 'photongi VERSION (git REVISION)'"));
    let manifest = Path::new(env!("CARGO_MANIFEST_DIR"));
    let head = Command::new("git")
        .current_dir(manifest)
        .args(["rev-parse", "--short=12", "HEAD"])
        .output()
        .ok()
        .filter(|o| o.status.success() && manifest.join(".git").exists());
    match head {
        // Built from this checkout: its commit, "-dirty" when tracked files have changes.
        Some(head) => {
            let commit = String::from_utf8_lossy(&head.stdout).trim().to_string();
            assert!(
                revision == commit || revision == format!("{commit}-dirty"),
                "{revision} is not HEAD {commit}"
            );
        }
        None => assert_eq!(revision, "unknown"),
    }
}

/// `--png` takes an optional file: a scene named after a bare `--png` would be taken for it, and the preview
/// written over the scene. A value that does not end in .png is a usage error, and the file is left as it was.
#[test]
fn a_scene_after_a_bare_png_is_not_overwritten() {
    let dir = tempfile::tempdir().unwrap();
    let scene = dir.path().join("scene.gltf");
    std::fs::write(&scene, b"{\"asset\": {\"version\": \"2.0\"}}").unwrap();
    let out = photongi_in(
        dir.path(),
        &["render", "-o", "out.exr", "--png", scene.to_str().unwrap()],
    );
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{stderr}");
    assert!(
        stderr.contains("--png") && stderr.contains(".png"),
        "{stderr}"
    );
    assert_eq!(
        std::fs::read(&scene).unwrap(),
        b"{\"asset\": {\"version\": \"2.0\"}}"
    );
}

/// `--timings-json`'s folder is checked with the images' before rendering.
#[test]
fn a_missing_timings_folder_is_named_before_rendering() {
    let dir = tempfile::tempdir().unwrap();
    let json = dir.path().join("no/such/folder/t.json");
    let exr = dir.path().join("x.exr");
    let out = photongi(&[
        "render",
        "-o",
        exr.to_str().unwrap(),
        "--timings-json",
        json.to_str().unwrap(),
    ]);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{stderr}");
    assert!(
        stderr.contains(&format!("{}: the folder", json.display())) && !stderr.contains("device:"),
        "{stderr}"
    );
}

/// `compare` refuses an EXR with a NaN sample, naming the file and the pixel, where every metric would be NaN.
#[test]
fn compare_names_a_nan_sample_instead_of_printing_null_metrics() {
    let dir = tempfile::tempdir().unwrap();
    let write = |name: &str, nan: bool| {
        let path = dir.path().join(name);
        exr::prelude::write_rgb_file(&path, 2, 2, |x, y| {
            let v = if nan && (x, y) == (1, 0) {
                f32::NAN
            } else {
                0.5
            };
            (v, v, v)
        })
        .unwrap();
        path
    };
    let (good, bad) = (write("good.exr", false), write("bad.exr", true));
    let out = photongi(&["compare", bad.to_str().unwrap(), good.to_str().unwrap()]);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{stderr}");
    assert!(
        stderr.contains(&format!("{}: metrics need finite samples", bad.display()))
            && stderr.contains("pixel (1, 0) is NaN"),
        "{stderr}"
    );
    // `bench --reference` reads it as `compare` does (review: the sweep ran, every error came out null, and no
    // table was written).
    let out = photongi(&[
        "bench",
        "tests/data/scenes/CornellBox-Point/CornellBox-Point.gltf",
        "--reference",
        bad.to_str().unwrap(),
        "--sizes",
        "2x2",
        "--out",
        dir.path().join("bench").to_str().unwrap(),
    ]);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{stderr}");
    assert!(
        stderr.contains(&format!("{}: metrics need finite samples", bad.display())),
        "{stderr}"
    );
}

/// `bench --reference` is one image of one size: with several `--sizes` it is refused before any run (it ran
/// every run of the first size and then stopped with nothing written).
#[test]
fn bench_refuses_one_reference_for_several_sizes() {
    let dir = tempfile::tempdir().unwrap();
    let out = photongi(&[
        "bench",
        "tests/data/scenes/CornellBox-Point/CornellBox-Point.gltf",
        "--reference",
        "tests/data/reference/CornellBox-Point/full.exr",
        "--sizes",
        "16x16,8x8",
        "--out",
        dir.path().to_str().unwrap(),
    ]);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{stderr}");
    assert!(
        stderr.contains("full.exr: --reference is one image of one size")
            && !stderr.contains("device:"),
        "{stderr}"
    );
}

/// A bench's outputs are named by each scene's file stem: two scenes of one name are refused before any
/// rendering, not written over each other.
#[test]
fn bench_refuses_two_scenes_of_one_file_name() {
    let dir = tempfile::tempdir().unwrap();
    let out = photongi(&[
        "bench",
        "tests/data/scenes/CornellBox-Point/CornellBox-Point.gltf",
        "tests/data/scenes/CornellBox-Point/../CornellBox-Point/CornellBox-Point.gltf",
        "--out",
        dir.path().to_str().unwrap(),
    ]);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{stderr}");
    assert!(
        stderr.contains("another scene of that file name") && !stderr.contains("device:"),
        "{stderr}"
    );
}

/// `render` says what runs and warns of what it will not read: the glass sphere box with `--gather none` gets no
/// caustic passes (the analysis promised the SSLGV and the specular pass) and `--photons` is named as unused;
/// with `--gather splat` there is no LGV grid (nor the pilot photons that size it), and options of other
/// gatherers are named as unused (they were parsed and silently ignored).
#[test]
fn render_says_what_runs_and_names_options_it_does_not_read() {
    let dir = tempfile::tempdir().unwrap();
    let exr = dir.path().join("out.exr");
    let run = |extra: &[&str]| {
        let mut args = vec![
            "render",
            "tests/data/scenes/CornellBox-GlassSphere/point.gltf",
            "--width",
            "8",
            "--height",
            "8",
            "-o",
            exr.to_str().unwrap(),
        ];
        args.extend_from_slice(extra);
        let out = photongi(&args);
        let stderr = String::from_utf8_lossy(&out.stderr).to_string();
        assert_eq!(out.status.code(), Some(0), "{stderr}");
        stderr
    };
    let none = run(&["--gather", "none", "--photons", "100"]);
    assert!(none.contains("caustics: none"), "{none}");
    assert!(!none.contains("\n  specular"), "{none}");
    assert!(
        none.contains("warning: --photons has no effect with --gather none"),
        "{none}"
    );
    let splat = run(&[
        "--gather",
        "splat",
        "--photons",
        "1024",
        "--lgv-iterations",
        "3",
    ]);
    assert!(!splat.contains("LGV:"), "{splat}");
    assert!(splat.contains("caustics: the specular pass"), "{splat}");
    assert!(
        splat.contains("warning: --lgv-iterations has no effect with --gather splat"),
        "{splat}"
    );
}

/// Two outputs of one render that are one file are refused before any rendering: `-o a.png --png` wrote the PNG
/// over the EXR, `--timings-json` named as `-o` wrote JSON over it.
#[test]
fn render_refuses_two_outputs_of_one_file() {
    let dir = tempfile::tempdir().unwrap();
    let same = dir.path().join("same.png");
    let exr = dir.path().join("x.exr");
    for args in [
        vec!["render", "-o", same.to_str().unwrap(), "--png"],
        vec![
            "render",
            "-o",
            exr.to_str().unwrap(),
            "--timings-json",
            exr.to_str().unwrap(),
        ],
    ] {
        let out = photongi(&args);
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(1), "{args:?}: {stderr}");
        assert!(
            stderr.contains("two outputs would be this one file") && !stderr.contains("device:"),
            "{args:?}: {stderr}"
        );
    }
}

/// `compare` checks the layers it compares for finite samples, not the others: another renderer's depth layer
/// may hold infinities for the background (a whole file was refused for them).
#[test]
fn compare_reads_past_infinities_in_a_layer_it_does_not_compare() {
    use exr::prelude::{AnyChannel, AnyChannels, FlatSamples, WritableImage};
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("depth-inf.exr");
    let channel = |name: &str, v: f32| AnyChannel::new(name, FlatSamples::F32(vec![v; 4]));
    let channels = AnyChannels::sort(
        vec![
            channel("R", 0.5),
            channel("G", 0.5),
            channel("B", 0.5),
            channel("depth.Z", f32::INFINITY),
        ]
        .into(),
    );
    exr::prelude::Image::from_channels((2, 2), channels)
        .write()
        .to_file(&path)
        .unwrap();
    let p = path.to_str().unwrap();
    let out = photongi(&["compare", p, p]);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(0), "{stderr}");
    let out = photongi(&["compare", p, p, "--layer", "depth"]);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{stderr}");
    assert!(stderr.contains("metrics need finite samples"), "{stderr}");
}
