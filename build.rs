//! Compiles every shader under `glsl/` (`*.comp`, `*.vert`, `*.frag`) to SPIR-V in OUT_DIR with the vendored
//! glslang, resolving `#include "..."` relative to the including file and to `glsl/common/` (those including
//! tracers.glsl once per photon tracer, [`TRACERS`]). Errors are
//! reported as `file:line: message`. Writes `shaders.rs`, a table of every module, for `src/vk/shaders.rs`.
//! Also sets `PHOTONGI_GIT_REVISION` for `--version`: the commit built from, or "unknown" without git.

use glslang::include::{IncludeHandler, IncludeResult, IncludeType};
use glslang::{
    Compiler, CompilerOptions, ShaderInput, ShaderSource, ShaderStage, SpirvVersion, Target,
    VulkanVersion,
};
use std::collections::BTreeSet;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

// Its lookups are for the crate's tests; the build needs only the table.
#[path = "src/brdf_albedo.rs"]
#[allow(dead_code)]
mod brdf_albedo;

/// A shader that includes this header is compiled once per photon tracer, `TRACER` defined as its id, into the
/// module `shader:name` (e.g. `photons.comp:fan`): a driver inlines every call before it drops the branches a
/// specialization constant rules out, so with all four tracers in one module lavapipe took 0.37 s instead of 0.1 s
/// to create the exact tracer's photon pipeline (the fan's: 0.8-0.95 s, 0.55-0.65 s alone). The names are
/// `passes::photons::Tracer::name`'s (tests/shaders.rs).
const TRACERS_HEADER: &str = "#include \"tracers.glsl\"";
const TRACERS: [(&str, &str); 4] = [
    ("exact", "0"),
    ("fan", "1"),
    ("yao2010", "2"),
    ("pyramid", "3"),
];

/// The header made here rather than read: the sizes of the rough specular lobe's albedo table, whose values
/// go to OUT_DIR/brdf_albedo.bin (little-endian f32) for `SceneGpu` to upload.
const ALBEDO_HEADER: &str = "brdf_albedo_table.glsl";

/// Resolves includes from disk (and [`ALBEDO_HEADER`] from `albedo`), and remembers every file read, for
/// `rerun-if-changed`.
struct Includes<'a> {
    common: PathBuf,
    albedo: &'a str,
    seen: BTreeSet<PathBuf>,
}

impl IncludeHandler for Includes<'_> {
    fn include(
        &mut self,
        _ty: IncludeType,
        header: &str,
        includer: &str,
        _depth: usize,
    ) -> Option<IncludeResult> {
        if header == ALBEDO_HEADER {
            return Some(IncludeResult {
                name: header.to_string(),
                data: self.albedo.to_string(),
            });
        }
        let beside = Path::new(includer).parent().map(|dir| dir.join(header));
        let candidates = beside.into_iter().chain([self.common.join(header)]);
        for path in candidates {
            if let Ok(data) = std::fs::read_to_string(&path) {
                self.seen.insert(path.clone());
                return Some(IncludeResult {
                    name: path.display().to_string(),
                    data,
                });
            }
        }
        None
    }
}

fn stage_of(path: &Path) -> Option<ShaderStage> {
    match path.extension()?.to_str()? {
        "comp" => Some(ShaderStage::Compute),
        "vert" => Some(ShaderStage::Vertex),
        "frag" => Some(ShaderStage::Fragment),
        _ => None,
    }
}

fn shader_files(dir: &Path, out: &mut Vec<PathBuf>) {
    let mut entries: Vec<_> = std::fs::read_dir(dir)
        .unwrap_or_else(|e| panic!("{}: {e}", dir.display()))
        .map(|e| e.expect("readable directory entry").path())
        .collect();
    entries.sort();
    for path in entries {
        if path.is_dir() {
            shader_files(&path, out);
        } else if stage_of(&path).is_some() {
            out.push(path);
        }
    }
}

/// glslang logs look like `ERROR: 0:12: 'x' : undeclared identifier`, where `0` is the top-level source and
/// included files appear by name; rewrite them as `file:line: message`.
fn format_log(path: &Path, log: &str) -> String {
    log.lines()
        .filter_map(|line| {
            let rest = line
                .strip_prefix("ERROR: ")
                .or_else(|| line.strip_prefix("WARNING: "))?;
            let rest = match rest.strip_prefix("0:") {
                Some(tail) => format!("{}:{tail}", path.display()),
                None => rest.to_string(),
            };
            (rest.contains(':') && !rest.contains("compilation terminated"))
                .then(|| rest.trim().to_string())
        })
        .collect::<Vec<_>>()
        .join("\n")
}

/// What `git` prints for `args` in `dir`, trimmed; None when git is missing or fails.
fn git(dir: &Path, args: &[&str]) -> Option<String> {
    let out = std::process::Command::new("git")
        .current_dir(dir)
        .args(args)
        .output()
        .ok()?;
    out.status
        .success()
        .then(|| String::from_utf8_lossy(&out.stdout).trim().to_string())
}

/// The 12-digit commit of a git checkout, with "-dirty" when tracked files differ from it; None for a copy
/// without `.git` (a tarball, `cargo install` from a copy: an enclosing repository's commit would be wrong).
/// Reruns when HEAD moves: edits alone do not rerun the build script (it compiles every shader), so "-dirty"
/// reflects the tree as of the last commit, checkout or shader change.
fn git_revision(manifest: &Path) -> Option<String> {
    if !manifest.join(".git").exists() {
        return None;
    }
    let commit = git(manifest, &["rev-parse", "--short=12", "HEAD"])?;
    // HEAD and the branch it names: in a worktree, both live under the main repository's .git.
    let head_ref = git(manifest, &["symbolic-ref", "-q", "HEAD"]);
    for name in ["HEAD", head_ref.as_deref().unwrap_or("HEAD"), "packed-refs"] {
        if let Some(path) = git(manifest, &["rev-parse", "--git-path", name]) {
            // A path that does not exist would make cargo rerun the build script every time.
            let path = manifest.join(path);
            if path.exists() {
                println!("cargo:rerun-if-changed={}", path.display());
            }
        }
    }
    // --no-optional-locks: no index refresh, which would itself change .git.
    let status = git(
        manifest,
        &[
            "--no-optional-locks",
            "status",
            "--porcelain",
            "--untracked-files=no",
        ],
    )?;
    Some(if status.is_empty() {
        commit
    } else {
        format!("{commit}-dirty")
    })
}

fn main() {
    let manifest = PathBuf::from(std::env::var("CARGO_MANIFEST_DIR").unwrap());
    println!(
        "cargo:rustc-env=PHOTONGI_GIT_REVISION={}",
        git_revision(&manifest).as_deref().unwrap_or("unknown")
    );
    let root = manifest.join("glsl");
    let out_dir = PathBuf::from(std::env::var("OUT_DIR").unwrap());
    let albedo_values: Vec<u8> = brdf_albedo::table()
        .iter()
        .flat_map(|v| v.to_le_bytes())
        .collect();
    std::fs::write(out_dir.join("brdf_albedo.bin"), albedo_values).unwrap();
    println!("cargo:rerun-if-changed={}", root.display());
    println!("cargo:rerun-if-changed=src/brdf_albedo.rs");
    let albedo = brdf_albedo::glsl_sizes();
    let compiler = Compiler::acquire().expect("glslang initialises");
    let options = CompilerOptions {
        target: Target::Vulkan {
            version: VulkanVersion::Vulkan1_3,
            spirv_version: SpirvVersion::SPIRV1_6,
        },
        ..CompilerOptions::default()
    };

    let mut files = Vec::new();
    shader_files(&root, &mut files);
    let mut table = String::from("/// Every compiled shader: (path under glsl/, SPIR-V words).\npub const MODULES: &[(&str, &[u8])] = &[\n");
    let mut failures = Vec::new();
    // (file, its text, the tracer it is compiled for)
    let mut compiles = Vec::new();
    for path in &files {
        let text =
            std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
        match text.contains(TRACERS_HEADER) {
            true => compiles.extend(TRACERS.map(|tracer| (path, text.clone(), Some(tracer)))),
            false => compiles.push((path, text, None)),
        }
    }
    for (path, text, variant) in compiles {
        println!("cargo:rerun-if-changed={}", path.display());
        let mut includes = Includes {
            common: root.join("common"),
            albedo: &albedo,
            seen: BTreeSet::new(),
        };
        let source = ShaderSource::from(text);
        let stage = stage_of(path).unwrap();
        let defines = variant.map(|(_, id)| [("TRACER", Some(id))]);
        let result = ShaderInput::new(
            &source,
            stage,
            &options,
            defines.as_ref().map(|d| &d[..]),
            Some(&mut includes),
        )
        .map_err(|e| e.to_string())
        .and_then(|input| compiler.create_shader(input).map_err(|e| e.to_string()))
        .and_then(|shader| shader.compile().map_err(|e| e.to_string()));
        // Every file read while compiling, also for failed compiles, so that fixing an include rebuilds.
        for seen in &includes.seen {
            println!("cargo:rerun-if-changed={}", seen.display());
        }
        let mut rel = path.strip_prefix(&root).unwrap().display().to_string();
        if let Some((name, _)) = variant {
            rel = format!("{rel}:{name}");
        }
        match result {
            Ok(words) => {
                let spv = out_dir.join(rel.replace(['/', ':'], "__") + ".spv");
                std::fs::write(&spv, bytemuck_bytes(&words)).unwrap();
                writeln!(
                    table,
                    "    ({rel:?}, include_bytes!({:?})),",
                    spv.display().to_string()
                )
                .unwrap();
            }
            Err(log) => {
                let msg = format_log(path, &log);
                failures.push(if msg.is_empty() {
                    format!("{}: {log}", path.display())
                } else {
                    msg
                });
            }
        }
    }
    if !failures.is_empty() {
        for f in &failures {
            println!("cargo:warning={}", f.replace('\n', "\ncargo:warning="));
        }
        panic!("shader compilation failed:\n{}", failures.join("\n"));
    }
    table.push_str("];\n");
    std::fs::write(out_dir.join("shaders.rs"), table).unwrap();
}

fn bytemuck_bytes(words: &[u32]) -> Vec<u8> {
    words.iter().flat_map(|w| w.to_le_bytes()).collect()
}
