//! The manifest's state size is the compiled C `sizeof` of the state struct.

use std::path::Path;

#[test]
fn manifest_state_size_is_the_compiled_sizeof() {
    for &(name, prefix, _, has_c) in runtime::generated::GENERATED {
        if !has_c {
            continue;
        }
        let manifest = Path::new(env!("CARGO_MANIFEST_DIR")).join("../generated").join(name).join("manifest.json");
        let m: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(manifest).unwrap()).unwrap();
        let estimate = m["state_bytes"].as_f64().unwrap();
        let actual = runtime::CController::new(prefix).unwrap().state_bytes() as f64;
        eprintln!("{name}: state {actual} bytes (manifest {estimate})");
        assert_eq!(estimate, actual, "{name}: manifest {estimate} vs sizeof {actual}");
    }
}

/// The manifest's per-precision footprint (state and table bytes, f32 and
/// f64) is what a C compiler lays out: each precision is emitted, compiled
/// with a probe that includes the controller source, and its `sizeof`s are
/// compared, for a frozen and a scheduled controller (different state fields).
#[test]
fn manifest_footprint_per_precision_is_the_compiled_sizeof() {
    use mpcgen::config::{Precision, PredictionMode};
    for prediction in [PredictionMode::Frozen, PredictionMode::Scheduled] {
        let mut cfg = mpcgen::config::Config::load(
            &Path::new(env!("CARGO_MANIFEST_DIR")).join("../configs/transient-hydraulic.toml"),
        )
        .unwrap();
        cfg.model.prediction = prediction;
        let tables = mpcgen::design::tables::ControllerTables::build(&cfg, cfg.model.kind).unwrap();
        let declared = mpcgen::emit::context::emit(&cfg, &tables).unwrap().footprint;
        for (precision, expected) in [(Precision::F32, declared.f32), (Precision::F64, declared.f64)] {
            cfg.codegen.precision = precision;
            let emitted = mpcgen::emit::context::emit(&cfg, &tables).unwrap();
            assert_eq!(
                (emitted.footprint.table_bytes, emitted.footprint.state_bytes),
                (expected.table_bytes, expected.state_bytes),
                "{prediction:?} {precision:?}: the configured precision's figures are its row of the footprint"
            );
            let dir = std::env::temp_dir()
                .join(format!("mpcgen-footprint-{}-{prediction:?}-{precision:?}", std::process::id()));
            std::fs::create_dir_all(&dir).unwrap();
            for (name, text) in &emitted.files {
                std::fs::write(dir.join(name), text).unwrap();
            }
            let prefix = &cfg.codegen.prefix;
            // every table's values, every array of the matrix tables (values and indices), the stale counts
            let ctx = mpcgen::emit::context::context(&cfg, &tables, true);
            let names: Vec<String> = ctx
                .tables
                .iter()
                .map(|t| t.name.clone())
                .chain(ctx.matrices.iter().flat_map(|t| t.c_arrays()))
                .chain(["STALE_SAMPLES".to_string()])
                .collect();
            let probe = format!(
                "#include <stdio.h>\n#include \"{prefix}.c\"\nint main(void) {{ unsigned long t = 0; {} printf(\"%lu %lu\\n\", t, (unsigned long)sizeof({prefix}_state)); return 0; }}\n",
                names.iter().map(|n| format!("t += sizeof {n};")).collect::<String>()
            );
            std::fs::write(dir.join("probe.c"), probe).unwrap();
            let exe = dir.join("probe");
            let built = std::process::Command::new("gcc")
                .args(["-std=c99", "-w", "-I"])
                .arg(&dir)
                .arg(dir.join("probe.c"))
                .arg("-o")
                .arg(&exe)
                .output()
                .unwrap();
            assert!(built.status.success(), "{}", String::from_utf8_lossy(&built.stderr));
            let out = String::from_utf8(std::process::Command::new(&exe).output().unwrap().stdout).unwrap();
            let sizes: Vec<usize> = out.split_whitespace().map(|v| v.parse().unwrap()).collect();
            eprintln!(
                "{prediction:?} {precision:?}: tables {} B, state {} B (manifest {expected:?})",
                sizes[0], sizes[1]
            );
            assert_eq!(sizes, vec![expected.table_bytes, expected.state_bytes], "{prediction:?} {precision:?}");
            // completeness, independent of the generator's list of arrays: all the
            // read-only data the compiler lays out (`nm -S`, types r/R), less the
            // scalar constants, is what the footprint counts as tables
            let obj = dir.join("controller.o");
            let compiled = std::process::Command::new("gcc")
                .args(["-std=c99", "-O0", "-c"])
                .arg(dir.join(format!("{prefix}.c")))
                .arg("-o")
                .arg(&obj)
                .output()
                .unwrap();
            assert!(compiled.status.success(), "{}", String::from_utf8_lossy(&compiled.stderr));
            let nm = std::process::Command::new("nm").arg("-S").arg(&obj).output().expect("nm (binutils)");
            let scalars: Vec<&str> = ctx.constants.iter().map(|k| k.name.as_str()).collect();
            let rodata: usize = String::from_utf8(nm.stdout)
                .unwrap()
                .lines()
                .filter_map(|l| match l.split_whitespace().collect::<Vec<_>>()[..] {
                    [_, size, kind, name] if (kind == "r" || kind == "R") && !scalars.contains(&name) => {
                        Some(usize::from_str_radix(size, 16).unwrap())
                    }
                    _ => None,
                })
                .sum();
            assert_eq!(rodata, expected.table_bytes, "{prediction:?} {precision:?}: read-only arrays in the object");
            let _ = std::fs::remove_dir_all(&dir);
        }
    }
}
