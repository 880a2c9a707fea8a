//! `<prefix>.tables.json` is the audit trail of the emitted tables: this test
//! reads every compressed array back out of the emitted C text (VARYING,
//! FIXED, SPARSE with their row and column indices) and rebuilds each matrix
//! per grid point, which must equal the dense matrix in the companion entry
//! by entry (exactly in f64, rounded to f32 in the f32 variants). The header
//! must carry the companion's hash.

use std::path::Path;

/// The brace-enclosed initialiser of `static const <ty> <name>[...] = { ... };`.
fn initialiser<'a>(c: &'a str, name: &str) -> Option<&'a str> {
    let at = c.find(&format!(" {name}["))?;
    let open = at + c[at..].find("= {")? + 3;
    let close = open + c[open..].find("};")?;
    Some(&c[open..close])
}

/// The numbers of an initialiser, braces dropped; an `f` suffix is an f32 literal.
fn numbers(text: &str) -> Vec<f64> {
    text.split(|ch: char| ch == ',' || ch == '{' || ch == '}' || ch.is_whitespace())
        .filter(|s| !s.is_empty())
        .map(|s| match s.strip_suffix('f') {
            Some(f) => f.parse::<f32>().map(f64::from),
            None => s.parse::<f64>(),
        })
        .map(|v| v.unwrap_or_else(|_| panic!("not a number in {text:.80}")))
        .collect()
}

/// The integers of the `static const matrix <name> = { {...}, {...}, ... };` initialiser
/// (after the pointers): varying (ng, rows, cols, padded), fixed (1, rows, cols, padded), sparse count.
fn shape(c: &str, name: &str) -> ([usize; 4], [usize; 4], usize) {
    let at = c.find(&format!("static const matrix {name} = {{")).expect("matrix struct");
    let body = &c[at..at + c[at..].find("};").unwrap()];
    let lines: Vec<&str> = body.lines().skip(1).collect();
    let ints = |l: &str| -> Vec<usize> {
        l.split(',').filter_map(|f| f.trim().trim_matches('}').trim().parse().ok()).collect()
    };
    let (v, f, s) = (ints(lines[0]), ints(lines[1]), ints(lines[2]));
    ([v[0], v[1], v[2], v[3]], [f[0], f[1], f[2], f[3]], s[s.len() - 2])
}

/// Matrix `name` at grid point `g`, rebuilt from its emitted parts.
fn rebuilt(c: &str, name: &str, g: usize, rows: usize, cols: usize) -> Vec<Vec<f64>> {
    let mut m = vec![vec![0.0; cols]; rows];
    let (varying, fixed, sparse_count) = shape(c, name);
    for (part, [_, nrows, ncols, padded], point) in [("VARYING", varying, g), ("FIXED", fixed, 0)] {
        let values = numbers(initialiser(c, &format!("{name}_{part}")).unwrap());
        let row = numbers(initialiser(c, &format!("{name}_{part}_ROW")).unwrap());
        let col = numbers(initialiser(c, &format!("{name}_{part}_COL")).unwrap());
        let stored_cols = col.len();
        for j in 0..ncols {
            for r in 0..nrows {
                let v = values[(point * stored_cols + j) * padded + r];
                m[row[r] as usize][col[j] as usize] += v;
            }
        }
    }
    let values = numbers(initialiser(c, &format!("{name}_SPARSE")).unwrap());
    let row = numbers(initialiser(c, &format!("{name}_SPARSE_ROW")).unwrap());
    let col = numbers(initialiser(c, &format!("{name}_SPARSE_COL")).unwrap());
    for k in 0..sparse_count {
        m[row[k] as usize][col[k] as usize] += values[k];
    }
    m
}

#[test]
fn the_emitted_c_tables_rebuild_the_dense_companion_entry_by_entry() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("generated");
    let mut checked = 0;
    for dir in std::fs::read_dir(&root).unwrap().map(|e| e.unwrap().path()).filter(|p| p.is_dir()) {
        let manifest: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(dir.join("manifest.json")).unwrap()).unwrap();
        let prefix = manifest["prefix"].as_str().unwrap();
        let f32 = manifest["precision"].as_str() == Some("f32");
        let (Ok(c), Ok(h)) = (
            std::fs::read_to_string(dir.join(format!("{prefix}.c"))),
            std::fs::read_to_string(dir.join(format!("{prefix}.h"))),
        ) else {
            continue;
        };
        let json_text = std::fs::read_to_string(dir.join(format!("{prefix}.tables.json"))).unwrap();
        // the header names the companion with its FNV-1a 64 hash (computed here, independently)
        let mut hash: u64 = 0xcbf2_9ce4_8422_2325;
        for b in json_text.bytes() {
            hash = (hash ^ u64::from(b)).wrapping_mul(0x0000_0100_0000_01b3);
        }
        for (file, text) in [("c", &c), ("h", &h)] {
            assert!(
                text.contains(&format!("{prefix}.tables.json (FNV-1a {hash:016x})")),
                "{prefix}.{file}: companion hash"
            );
        }
        let json: serde_json::Value = serde_json::from_str(&json_text).unwrap();
        let round = |v: f64| if f32 { v as f32 as f64 } else { v };
        for entry in json["tables"].as_array().unwrap() {
            let name = entry["name"].as_str().unwrap();
            let per_point: Vec<Vec<Vec<f64>>> = serde_json::from_value(entry["per_point"].clone()).unwrap();
            let is_matrix = c.contains(&format!("static const matrix {name} = {{"));
            for (g, dense) in per_point.iter().enumerate() {
                let want: Vec<Vec<f64>> = dense.iter().map(|r| r.iter().map(|&v| round(v)).collect()).collect();
                let got = if is_matrix {
                    rebuilt(&c, name, g, dense.len(), dense[0].len())
                } else {
                    // a plain table: [outer][inner], one row per grid point (or per constant)
                    let all = numbers(initialiser(&c, name).unwrap_or_else(|| panic!("{prefix}: no {name}")));
                    let inner = dense[0].len();
                    vec![all[g * inner..(g + 1) * inner].to_vec()]
                };
                assert_eq!(got, want, "{prefix}: {name} at grid point {g}");
                checked += 1;
            }
        }
    }
    assert!(checked > 100, "only {checked} tables checked");
}
