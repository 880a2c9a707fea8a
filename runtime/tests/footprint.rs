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
