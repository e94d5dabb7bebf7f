//! `photongi bench` on a tiny sweep (lavapipe, validation on): it completes, writes JSON whose every number is
//! finite with one run per combination of the settings each gatherer uses, a markdown table and an SVG plot, and caches its reference so that a
//! second bench reuses it.

use std::path::Path;
use std::process::Command;

fn bench(out: &Path) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_photongi"))
        .args([
            "bench",
            "--sizes",
            "24x16",
            "--shadow-res",
            "64",
            "--photons",
            "2048",
            "--tracer",
            "fan",
            "--gather",
            "lgv,lpv,splat",
            "--lgv-res",
            "16",
            "--lgv-iterations",
            "auto,4",
            "--impostor-res",
            "32",
            "--probes",
            "2",
            "--reference-spp",
            "8",
            "--validate",
            "--out",
        ])
        .arg(out)
        .output()
        .expect("photongi runs")
}

/// Every number in `v` is finite (JSON has no NaN or Inf: a non-finite float serialises as null).
fn assert_finite(v: &serde_json::Value, at: &str) {
    match v {
        serde_json::Value::Null => panic!("null (a non-finite number) at {at}"),
        serde_json::Value::Number(n) => {
            assert!(n.as_f64().is_some_and(f64::is_finite), "{at}: {n}")
        }
        serde_json::Value::Array(a) => a
            .iter()
            .enumerate()
            .for_each(|(i, x)| assert_finite(x, &format!("{at}[{i}]"))),
        serde_json::Value::Object(o) => o
            .iter()
            .for_each(|(k, x)| assert_finite(x, &format!("{at}.{k}"))),
        _ => {}
    }
}

#[test]
fn a_tiny_sweep_writes_finite_json_and_reuses_its_reference() {
    let out = tempfile::tempdir().unwrap();
    let result = bench(out.path());
    assert!(
        result.status.success(),
        "{}",
        String::from_utf8_lossy(&result.stderr)
    );
    let json: serde_json::Value = serde_json::from_slice(
        &std::fs::read(out.path().join("CornellBox-Point--embedded.json")).unwrap(),
    )
    .unwrap();
    assert_finite(&json["runs"], "runs");
    // What every run shares is recorded (runs at another --aa or --shadows could not be told apart).
    let shared = &json["settings"];
    assert_eq!(shared["shadows"], "rays");
    assert_eq!(shared["shadow_resolution"], 64);
    assert_eq!(shared["reference"]["path_traced_spp"], 8);
    assert!(shared["samples_per_pixel"].as_u64().unwrap() >= 1);
    let runs = json["runs"].as_array().unwrap();
    // The density LGV once (it takes no steps), the propagated one at two step counts (auto: the grid's 18
    // cells), splat once: it has no LGV settings.
    assert_eq!(runs.len(), 4, "one run per setting a gatherer uses");
    let steps: Vec<_> = runs
        .iter()
        .map(|r| r["settings"]["lgv_iterations"].as_u64())
        .collect();
    assert_eq!(steps, [None, Some(18), Some(4), None]);
    for run in runs {
        assert!(run["frame_ms"].as_f64().unwrap() > 0.0);
        assert!(run["equal_time"]["spp"].as_u64().unwrap() >= 1);
        let passes: Vec<&str> = run["passes"]
            .as_array()
            .unwrap()
            .iter()
            .map(|p| p["pass"].as_str().unwrap())
            .collect();
        assert!(passes.contains(&"photons"), "{passes:?}");
    }
    let svg = std::fs::read_to_string(out.path().join("CornellBox-Point--embedded.svg")).unwrap();
    assert!(svg.starts_with("<svg") && svg.contains("Pareto front"));
    let table = std::fs::read_to_string(out.path().join("CornellBox-Point--embedded.md")).unwrap();
    assert!(
        table.contains("every run: rays shadows") && table.contains("the path tracer at 8 spp"),
        "{table}"
    );
    assert_eq!(
        table
            .lines()
            .filter(|l| l.starts_with("| 24x16 | 2048 |"))
            .count(),
        4
    );

    let cache = out.path().join("cache");
    let cached: Vec<_> = std::fs::read_dir(&cache).unwrap().collect();
    assert_eq!(cached.len(), 1, "one cached reference");
    let path = cached[0].as_ref().unwrap().path();
    let written = std::fs::metadata(&path).unwrap().modified().unwrap();
    assert!(bench(out.path()).status.success());
    assert_eq!(std::fs::read_dir(&cache).unwrap().count(), 1);
    assert_eq!(
        std::fs::metadata(&path).unwrap().modified().unwrap(),
        written,
        "the second bench reads the cached reference"
    );
}
