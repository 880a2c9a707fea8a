//! The module tree is the pipeline: `lib.rs` declares the layers in the
//! order data flows through them, and a module may name only the layers
//! declared before it, or its own. An upward import fails here.

use std::path::{Path, PathBuf};

/// The layers in `lib.rs` order.
fn layers(lib_rs: &str) -> Vec<String> {
    lib_rs.lines().filter_map(|l| l.trim().strip_prefix("pub mod ")?.strip_suffix(';')).map(str::to_string).collect()
}

/// Layers a source text names as `crate::<layer>` outside comments.
fn named_layers(source: &str) -> Vec<String> {
    let mut names = vec![];
    for line in source.lines() {
        let code = line.split("//").next().unwrap_or("");
        let mut rest = code;
        while let Some(at) = rest.find("crate::") {
            rest = &rest[at + "crate::".len()..];
            let name: String = rest.chars().take_while(|c| c.is_ascii_alphanumeric() || *c == '_').collect();
            if !name.is_empty() {
                names.push(name);
            }
        }
    }
    names
}

/// Every `(file, own layer, named layer)` where a file names a later layer.
fn upward_imports(lib_rs: &str, files: &[(String, String)]) -> Vec<String> {
    let order = layers(lib_rs);
    let rank = |name: &str| order.iter().position(|l| l == name);
    let mut found = vec![];
    for (path, source) in files {
        let own = path.split('/').next().unwrap_or("").trim_end_matches(".rs");
        let Some(own_rank) = rank(own) else { continue };
        for named in named_layers(source) {
            if rank(&named).is_some_and(|r| r > own_rank) {
                found.push(format!("{path} (layer {own}) names crate::{named}, a later layer"));
            }
        }
    }
    found.sort();
    found.dedup();
    found
}

fn sources(dir: &Path, root: &Path, out: &mut Vec<(String, String)>) {
    let mut entries: Vec<PathBuf> = std::fs::read_dir(dir).unwrap().map(|e| e.unwrap().path()).collect();
    entries.sort();
    for p in entries {
        if p.is_dir() {
            sources(&p, root, out);
        } else if p.extension().is_some_and(|e| e == "rs") {
            let rel = p.strip_prefix(root).unwrap().to_string_lossy().replace('\\', "/");
            out.push((rel, std::fs::read_to_string(&p).unwrap()));
        }
    }
}

#[test]
fn no_module_names_a_layer_declared_after_its_own() {
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("src");
    let lib_rs = std::fs::read_to_string(src.join("lib.rs")).unwrap();
    let order = layers(&lib_rs);
    assert_eq!(
        order,
        ["config", "engine", "plant", "design", "reference", "emit", "sim", "analysis", "cli"],
        "lib.rs declares the pipeline's layers in order"
    );
    let mut files = vec![];
    sources(&src, &src, &mut files);
    // every source file belongs to a layer (lib.rs and main.rs are the crate's two roots)
    let strays: Vec<&String> = files
        .iter()
        .map(|f| &f.0)
        .filter(|p| !matches!(p.as_str(), "lib.rs" | "main.rs"))
        .filter(|p| !order.iter().any(|l| p.starts_with(&format!("{l}/"))))
        .collect();
    assert!(strays.is_empty(), "files outside the layer folders: {strays:?}");
    let upward = upward_imports(&lib_rs, &files);
    assert!(upward.is_empty(), "upward imports:\n{}", upward.join("\n"));
}

#[test]
fn an_upward_import_is_found_and_comments_are_not_imports() {
    let lib_rs = "pub mod config;\npub mod design;\npub mod cli;\n";
    let files = vec![
        ("design/tables.rs".to_string(), "use crate::config::Config;\nuse crate::cli::run; // up\n".to_string()),
        ("config/mod.rs".to_string(), "// see crate::design::tables\nfn f() { crate::config::x(); }\n".to_string()),
        ("cli/mod.rs".to_string(), "use crate::design::tables;\nuse crate::config;\n".to_string()),
    ];
    assert_eq!(upward_imports(lib_rs, &files), ["design/tables.rs (layer design) names crate::cli, a later layer"]);
}

/// Files of the layers above `plant/` that name the built-in engine (`crate::engine`).
fn engine_named_above_plant(lib_rs: &str, files: &[(String, String)]) -> Vec<String> {
    let order = layers(lib_rs);
    let plant = order.iter().position(|l| l == "plant").expect("a plant layer");
    let above = |path: &str| order[plant + 1..].iter().any(|l| path.starts_with(&format!("{l}/")));
    let mut found: Vec<String> = files
        .iter()
        .filter(|(path, source)| above(path) && named_layers(source).iter().any(|n| n == "engine"))
        .map(|(path, _)| path.clone())
        .collect();
    found.sort();
    found
}

#[test]
fn no_module_above_plant_names_the_built_in_engine() {
    // everything downstream of the plant interface works on any plant
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("src");
    let lib_rs = std::fs::read_to_string(src.join("lib.rs")).unwrap();
    let mut files = vec![];
    sources(&src, &src, &mut files);
    let named = engine_named_above_plant(&lib_rs, &files);
    assert!(named.is_empty(), "name the built-in engine above plant/: {named:?}");
    // the checker itself, on a planted case
    let planted = vec![
        ("sim/mod.rs".to_string(), "use crate::engine::TruthEngine;\n".to_string()),
        ("plant/mod.rs".to_string(), "use crate::engine::TruthEngine;\n".to_string()),
        ("design/x.rs".to_string(), "// crate::engine is not named here\n".to_string()),
    ];
    assert_eq!(engine_named_above_plant(&lib_rs, &planted), ["sim/mod.rs"]);
}
