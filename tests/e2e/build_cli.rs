//! End-to-end: `mpcgen build` → files → compile. What is checked in under
//! `generated/` is what the current generator emits; the emitted C is clean
//! C99 without heap or libm; the emitted Rust is a clean `#![no_std]` library.

use mpcgen_e2e::{mpcgen, scratch_dir, shipped_configs, tool_or_skip, workspace_root};
use std::path::{Path, PathBuf};
use std::process::Command;

/// Every controller folder in `generated/`: the shipped configs' and their f32 variants.
fn generated_dirs() -> Vec<PathBuf> {
    let mut v: Vec<PathBuf> = std::fs::read_dir(workspace_root().join("generated"))
        .unwrap()
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.join("manifest.json").exists())
        .collect();
    v.sort();
    assert_eq!(v.len(), 2 * shipped_configs().len(), "each shipped config and its f32 variant");
    v
}

fn read_dir_sorted(dir: &Path) -> Vec<(String, Vec<u8>)> {
    let mut v: Vec<(String, Vec<u8>)> = std::fs::read_dir(dir)
        .unwrap()
        .filter_map(|e| e.ok())
        .filter(|e| e.path().is_file())
        .map(|e| (e.file_name().to_string_lossy().to_string(), std::fs::read(e.path()).unwrap()))
        .collect();
    v.sort();
    v
}

#[test]
fn generated_folder_is_what_the_generator_emits_and_builds_are_reproducible() {
    // one fresh build per folder: equal to the checked-in files, which an earlier
    // process wrote, so the build is reproducible across processes and time as
    // well as up to date (`check_names_stale_files_and_exits_1` tests `--check`)
    for cfg in shipped_configs() {
        let name = cfg.file_stem().unwrap().to_string_lossy().to_string();
        // the config's own precision, and the f32 variant every shipped config has beside it
        for (variant, extra) in [("", vec![]), ("-f32", vec!["--precision", "f32"])] {
            let label = format!("{name}{variant}");
            let dir = scratch_dir(&format!("build-{label}"));
            let mut args = vec!["build", cfg.to_str().unwrap(), "--out", dir.to_str().unwrap()];
            args.extend(&extra);
            assert_eq!(mpcgen(&args), 0, "{label}");
            let checked_in = read_dir_sorted(&workspace_root().join("generated").join(&label));
            assert_eq!(
                read_dir_sorted(&dir),
                checked_in,
                "{label}: generated/ is stale; run mpcgen build {} {extra:?}",
                cfg.display()
            );
        }
    }
    // and the CLI's own check agrees, on the config's default out_dir
    let paper = workspace_root().join("configs/transient-hydraulic.toml");
    assert_eq!(mpcgen(&["build", paper.to_str().unwrap(), "--check"]), 0);
}

#[test]
fn every_emitted_file_ends_with_exactly_one_newline() {
    let mut seen = std::collections::BTreeSet::new();
    for dir in generated_dirs() {
        let manifest: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(dir.join("manifest.json")).unwrap()).unwrap();
        let mut emitted: Vec<String> =
            manifest["files"].as_array().unwrap().iter().map(|f| f["name"].as_str().unwrap().to_string()).collect();
        emitted.push("manifest.json".into());
        for name in emitted {
            let bytes = std::fs::read(dir.join(&name)).unwrap();
            let ext = name.rsplit('.').next().unwrap().to_string();
            assert!(bytes.ends_with(b"\n"), "{}/{name} does not end with a newline", dir.display());
            assert!(
                !bytes.ends_with(b"\n\n") && !bytes.ends_with(b"\r\n"),
                "{}/{name}: more than one final newline",
                dir.display()
            );
            seen.insert(ext);
        }
    }
    for ext in ["c", "h", "rs", "json"] {
        assert!(seen.contains(ext), "no .{ext} file in generated/ was checked");
    }
}

#[test]
fn check_names_stale_files_and_exits_1() {
    let cfg = workspace_root().join("configs/transient-hydraulic.toml");
    let dir = scratch_dir("check-stale");
    assert_eq!(mpcgen(&["build", cfg.to_str().unwrap(), "--out", dir.to_str().unwrap()]), 0);
    assert_eq!(mpcgen(&["build", cfg.to_str().unwrap(), "--out", dir.to_str().unwrap(), "--check"]), 0);
    let c = dir.join("tcc_transient_hydraulic.c");
    let mut text = std::fs::read_to_string(&c).unwrap();
    text.push_str("/* edited */\n");
    std::fs::write(&c, text).unwrap();
    assert_eq!(mpcgen(&["build", cfg.to_str().unwrap(), "--out", dir.to_str().unwrap(), "--check"]), 1);
}

#[test]
fn a_bad_config_exits_2_and_writes_nothing() {
    let dir = scratch_dir("build-bad");
    let bad = dir.join("bad.toml");
    std::fs::write(&bad, "[horizon]\np = 5\nm = 8\n[codegen]\nout_dir = \"out\"\n").unwrap();
    assert_eq!(mpcgen(&["build", bad.to_str().unwrap()]), 2);
    assert!(!dir.join("out").exists(), "nothing written");
}

#[test]
fn build_without_a_config_emits_the_default_and_init_writes_it() {
    let dir = scratch_dir("build-default");
    assert_eq!(mpcgen(&["build", "--out", dir.to_str().unwrap()]), 0);
    for f in ["tcc.rs", "tcc.h", "tcc.c", "manifest.json"] {
        assert!(dir.join(f).exists(), "{f}");
    }
    let manifest: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("manifest.json")).unwrap()).unwrap();
    assert_eq!(manifest["model_kind"], "rlpv");
    assert_eq!(manifest["dimensions"]["p"], 20);
    assert_eq!(manifest["dimensions"]["nz"], 21);
    for key in ["version", "config_hash", "prediction", "precision", "table_bytes", "state_bytes", "max_iterations"] {
        assert!(manifest.get(key).is_some(), "manifest lacks {key}");
    }
}

fn compile_c(dir: &Path, compiler: &str, extra: &[&str]) -> PathBuf {
    let c = std::fs::read_dir(dir)
        .unwrap()
        .filter_map(|e| e.ok().map(|e| e.path()))
        .find(|p| p.extension().is_some_and(|x| x == "c"))
        .unwrap();
    // objects go beside the scratch folders, never into generated/ (other tests read it meanwhile)
    let objects = workspace_root().join("target").join("e2e-scratch").join("objects");
    std::fs::create_dir_all(&objects).unwrap();
    let folder = dir.parent().and_then(Path::file_name).unwrap_or_default().to_string_lossy();
    let obj = objects.join(format!("{folder}-{}.{compiler}.o", c.file_stem().unwrap().to_string_lossy()));
    let out = Command::new(compiler)
        .args(["-std=c99", "-Wall", "-Wextra", "-Werror", "-pedantic", "-O2", "-c"])
        .args(extra)
        .arg(&c)
        .arg("-o")
        .arg(&obj)
        .output()
        .unwrap();
    assert!(out.status.success(), "{compiler} {}:\n{}", c.display(), String::from_utf8_lossy(&out.stderr));
    obj
}

fn undefined_symbols(obj: &Path, nm: &str) -> Vec<String> {
    let out = Command::new(nm).arg("-u").arg(obj).output().unwrap();
    String::from_utf8_lossy(&out.stdout)
        .lines()
        .filter_map(|l| l.split_whitespace().last().map(str::to_string))
        .collect()
}

#[test]
fn emitted_c_is_clean_c99_with_no_heap_and_no_math_library() {
    let have_clang = tool_or_skip("clang", "the clang -std=c99 -pedantic compile (gcc's ran)");
    for dir in generated_dirs() {
        let obj = compile_c(&dir, "gcc", &[]);
        let undefined = undefined_symbols(&obj, "nm");
        // freestanding C may need the compiler's memset/memmove/memcpy; nothing else
        for s in &undefined {
            assert!(
                ["memset", "memmove", "memcpy"].contains(&s.as_str()),
                "{}: unexpected external symbol {s}",
                dir.display()
            );
        }
        let _ = std::fs::remove_file(&obj);
        if have_clang {
            let obj = compile_c(&dir, "clang", &[]);
            let _ = std::fs::remove_file(obj);
        }
    }
}

#[test]
fn emitted_rust_is_a_clippy_clean_no_std_library_without_unsafe() {
    let krate = scratch_dir("no-std-crate");
    std::fs::create_dir_all(krate.join("src")).unwrap();
    std::fs::write(krate.join("Cargo.toml"), "[package]\nname = \"generated_no_std\"\nversion = \"0.0.0\"\nedition = \"2021\"\n\n[lib]\npath = \"src/lib.rs\"\n\n[workspace]\n").unwrap();
    let mut lib = String::from("#![no_std]\n#![forbid(unsafe_code)]\n");
    for dir in generated_dirs() {
        let rs = std::fs::read_dir(&dir)
            .unwrap()
            .filter_map(|e| e.ok().map(|e| e.path()))
            .find(|p| p.extension().is_some_and(|x| x == "rs"))
            .unwrap();
        let name = rs.file_stem().unwrap().to_string_lossy().to_string();
        std::fs::copy(&rs, krate.join("src").join(format!("{name}.rs"))).unwrap();
        lib.push_str(&format!("pub mod {name};\n"));
    }
    std::fs::write(krate.join("src/lib.rs"), lib).unwrap();
    let cargo = std::env::var("CARGO").unwrap_or_else(|_| "cargo".into());
    let out = Command::new(cargo)
        .args([
            "clippy",
            "--quiet",
            "--offline",
            "--",
            "-D",
            "warnings",
            "-D",
            "clippy::unwrap_used",
            "-D",
            "clippy::expect_used",
            "-D",
            "clippy::panic",
            "-D",
            "clippy::indexing_slicing",
        ])
        .current_dir(&krate)
        .env("CARGO_TARGET_DIR", krate.join("target"))
        .env_remove("RUSTFLAGS")
        .output()
        .unwrap();
    assert!(out.status.success(), "clippy on the generated modules:\n{}", String::from_utf8_lossy(&out.stderr));
}

#[test]
fn f32_output_builds_and_compiles_for_a_cortex_m4f() {
    // an f32 variant of the paper's transient case
    let dir = scratch_dir("f32-build");
    let cfg = dir.join("f32.toml");
    let text = std::fs::read_to_string(workspace_root().join("configs/transient-hydraulic.toml")).unwrap();
    let text = text
        .replace("[codegen]\n", "[codegen]\nprecision = \"f32\"\n")
        .replace("out_dir = \"../generated/transient-hydraulic\"", "out_dir = \"out\"");
    std::fs::write(&cfg, text).unwrap();
    assert_eq!(mpcgen(&["build", cfg.to_str().unwrap()]), 0);
    let out = dir.join("out");
    let _ = compile_c(&out, "gcc", &[]);
    if !tool_or_skip("arm-none-eabi-gcc", "the Cortex-M4F f32 build") {
        return;
    }
    let obj = compile_c(
        &out,
        "arm-none-eabi-gcc",
        &[
            "-mcpu=cortex-m4",
            "-mthumb",
            "-mfloat-abi=hard",
            "-mfpu=fpv4-sp-d16",
            "-ffreestanding",
            "-fno-math-errno",
            "-fsingle-precision-constant",
            "-Wdouble-promotion",
        ],
    );
    for s in undefined_symbols(&obj, "arm-none-eabi-nm") {
        assert!(["memset", "memmove", "memcpy"].contains(&s.as_str()), "unexpected external symbol {s}");
    }
    let size = Command::new("arm-none-eabi-size").arg(&obj).output().unwrap();
    eprintln!("Cortex-M4F f32 transient-hydraulic:\n{}", String::from_utf8_lossy(&size.stdout));
}

// ---- README figures ----
// Figures in README.md and docs/*.md that come from what the generator emits are
// regenerated, not typed: each `<!-- fig:NAME -->value<!-- /fig -->` span
// must hold what its source in `generated/` says now, so a figure cannot go
// stale unnoticed. `MPCGEN_UPDATE_DOCS=1` rewrites the spans instead
// (docs/generate.sh does). Names:
// - `state_bytes:<folder>:<f32|f64>`, `table_bytes:<folder>:<f32|f64>`:
//   `manifest.json` footprint (RAM of the state struct, flash of the tables);
// - `worst_case_iterations:<folder>`: the manifest's estimate.

/// 12345 as "12 345" (the README's thousands separator).
fn grouped(n: u64) -> String {
    let digits = n.to_string();
    let mut out = String::new();
    for (k, c) in digits.chars().enumerate() {
        if k > 0 && (digits.len() - k).is_multiple_of(3) {
            out.push(' ');
        }
        out.push(c);
    }
    out
}

/// The value of a figure now, or why it has none.
fn figure(name: &str) -> Result<String, String> {
    let parts: Vec<&str> = name.split(':').collect();
    let manifest = |folder: &str| -> Result<serde_json::Value, String> {
        let path = workspace_root().join("generated").join(folder).join("manifest.json");
        let text = std::fs::read_to_string(&path).map_err(|e| format!("{}: {e}", path.display()))?;
        serde_json::from_str(&text).map_err(|e| format!("{}: {e}", path.display()))
    };
    let number = |v: &serde_json::Value| v.as_u64().map(grouped).ok_or_else(|| format!("{name}: not a count"));
    match parts.as_slice() {
        [kind @ ("state_bytes" | "table_bytes"), folder, precision @ ("f32" | "f64")] => {
            number(&manifest(folder)?["footprint"][precision][kind])
        }
        ["worst_case_iterations", folder] => number(&manifest(folder)?["worst_case_iterations"]),
        _ => Err(format!("unknown figure '{name}'")),
    }
}

/// README with every figure span refreshed, and the names of those that changed.
fn refreshed(text: &str) -> Result<(String, Vec<String>), String> {
    let (open, close) = ("<!-- fig:", "<!-- /fig -->");
    let (mut out, mut rest, mut changed) = (String::new(), text, vec![]);
    while let Some(start) = rest.find(open) {
        let after = &rest[start + open.len()..];
        let name_end = after.find(" -->").ok_or("a figure marker without ' -->'")?;
        let name = &after[..name_end];
        let value_start = start + open.len() + name_end + " -->".len();
        let value_len = rest[value_start..].find(close).ok_or_else(|| format!("fig:{name} is not closed"))?;
        let old = &rest[value_start..value_start + value_len];
        let new = figure(name)?;
        if old != new {
            changed.push(format!("{name}: README says {old}, now {new}"));
        }
        out.push_str(&rest[..value_start]);
        out.push_str(&new);
        rest = &rest[value_start + value_len..];
    }
    out.push_str(rest);
    Ok((out, changed))
}

#[test]
fn readme_figures_are_what_generated_says() {
    // README.md and every page of docs/
    let docs = workspace_root().join("docs");
    let mut pages = vec![workspace_root().join("README.md")];
    let mut more: Vec<_> = std::fs::read_dir(&docs)
        .unwrap()
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|x| x == "md"))
        .collect();
    more.sort();
    pages.extend(more);
    let (mut marked, mut stale) = (0, vec![]);
    for path in pages {
        let text = std::fs::read_to_string(&path).unwrap();
        let (new, changed) = refreshed(&text).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
        marked += text.matches("<!-- fig:").count();
        if std::env::var("MPCGEN_UPDATE_DOCS").as_deref() == Ok("1") {
            std::fs::write(&path, new).unwrap();
        } else {
            stale.extend(changed.into_iter().map(|c| format!("{}: {c}", path.display())));
        }
    }
    assert!(marked >= 4, "the derived figures are marked");
    assert!(stale.is_empty(), "stale figures (docs/generate.sh rewrites them):\n{}", stale.join("\n"));
}

#[test]
fn figure_spans_are_parsed_and_checked() {
    assert_eq!(grouped(2352), "2 352");
    assert_eq!(grouped(90120), "90 120");
    assert_eq!(grouped(512), "512");
    let real = figure("state_bytes:transient-hydraulic:f64").unwrap();
    let doc = "a <!-- fig:state_bytes:transient-hydraulic:f64 -->1<!-- /fig --> b";
    let (new, changed) = refreshed(doc).unwrap();
    assert_eq!(new, format!("a <!-- fig:state_bytes:transient-hydraulic:f64 -->{real}<!-- /fig --> b"));
    assert_eq!(changed.len(), 1);
    assert!(refreshed("<!-- fig:nonsense -->1<!-- /fig -->").is_err());
    assert!(refreshed("<!-- fig:worst_case_iterations:transient-hydraulic -->8").is_err());
}
