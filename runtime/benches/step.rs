//! Wall-clock benchmarks of one controller step (criterion), on the states
//! of a closed-loop scenario: the reference controller (Clarabel) runs the
//! scenario once, its measurements are recorded, and every implementation
//! then replays that measurement sequence from `init`, so all of them step
//! through the same states. One iteration is the whole scenario; criterion's
//! throughput is steps per second (time per step = 1 / throughput).
//!
//!     cargo bench -p runtime --bench step                 # generated/ (f64): Rust, C, reference
//!     bench/criterion.sh                                  # the same plus an f32 variant
//!
//! Environment: `BENCH_SCENARIO` (default `aircraft-stall`), `BENCH_REFERENCE=0`
//! to skip the (slow) reference controller. Instruction counts, which are
//! repeatable where wall-clock time on a shared machine is not, come from
//! bench/instructions.sh.

use criterion::{BenchmarkId, Criterion, SamplingMode, Throughput, criterion_group, criterion_main};
use mpcgen::config::Config;
use mpcgen::qp_dump::QpRecorder;
use mpcgen::reference::ReferenceController;
use mpcgen::tables::ControllerTables;
use runtime::{CController, OnlineController, Reference};
use std::hint::black_box;
use std::path::{Path, PathBuf};
use std::time::Duration;

/// The measurements `[y; pla]` of every step of a reference closed loop.
type Feed = Vec<([f64; 6], f64)>;

fn workspace() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("..")
}

/// The config a generated folder was built from: `configs/<name>.toml`, where
/// a variant folder `<name>-f32` (bench/criterion.sh) shares its config.
fn config_of(name: &str) -> Option<Config> {
    let base = name.strip_suffix("-f32").unwrap_or(name);
    Config::load(&workspace().join("configs").join(format!("{base}.toml"))).ok()
}

/// `precision` from the manifest of a generated folder (in generated/ or an extra one).
fn precision_of(name: &str) -> String {
    let extra = std::env::var("MPCGEN_EXTRA_GENERATED").unwrap_or_default();
    let dirs = std::iter::once(workspace().join("generated").join(name))
        .chain(extra.split(':').filter(|s| !s.is_empty()).map(PathBuf::from));
    for dir in dirs {
        if dir.file_name().is_some_and(|f| f == name)
            && let Ok(text) = std::fs::read_to_string(dir.join("manifest.json"))
            && let Ok(m) = serde_json::from_str::<serde_json::Value>(&text)
        {
            return m["precision"].as_str().unwrap_or("?").to_string();
        }
    }
    "?".into()
}

fn record_feed(cfg: &Config, tables: &ControllerTables, scenario: &str) -> Feed {
    let scenario = mpcgen::scenarios::load(scenario).expect("BENCH_SCENARIO names a built-in scenario or a file");
    let mut recorder = QpRecorder::new(ReferenceController::new(tables.clone(), true), true);
    mpcgen::closed_loop::run_with_controller(cfg, &scenario, mpcgen::sim::Faults::NONE, &mut recorder)
        .expect("the scenario starts from a trim");
    recorder.steps.iter().map(|s| (s.measured, s.pla_pct)).collect()
}

fn replay(controller: &mut dyn OnlineController, feed: &Feed) {
    for (y, pla) in feed {
        black_box(controller.step(black_box(y), *pla, None));
    }
}

fn steps(c: &mut Criterion) {
    let scenario = std::env::var("BENCH_SCENARIO").unwrap_or_else(|_| "aircraft-stall".into());
    let with_reference = std::env::var("BENCH_REFERENCE").map_or(true, |v| v != "0");
    for &(name, prefix, has_rust, has_c) in runtime::generated::GENERATED {
        let Some(cfg) = config_of(name) else {
            eprintln!("skipping {name}: no configs/{name}.toml");
            continue;
        };
        let tables = ControllerTables::build(&cfg, cfg.model.kind).expect("a shipped config builds");
        let feed = record_feed(&cfg, &tables, &scenario);
        let precision = precision_of(name);
        let mut group = c.benchmark_group(format!("step/{name}/{scenario}"));
        group.throughput(Throughput::Elements(feed.len() as u64));
        group.sample_size(20).measurement_time(Duration::from_secs(3)).warm_up_time(Duration::from_secs(1));
        if has_rust {
            group.bench_function(BenchmarkId::new("generated-rust", &precision), |b| {
                b.iter(|| {
                    let mut ctl = runtime::generated::rust_controller(prefix).expect("compiled in");
                    replay(ctl.as_mut(), &feed)
                })
            });
        }
        if has_c {
            group.bench_function(BenchmarkId::new("generated-c", &precision), |b| {
                b.iter(|| {
                    let mut ctl = CController::new(prefix).expect("compiled in");
                    replay(&mut ctl, &feed)
                })
            });
        }
        // the f32 variant shares its config's reference: bench it once
        if with_reference && !name.ends_with("-f32") {
            // ~1 ms a step: ten flat samples of one scenario each
            group.sample_size(10).sampling_mode(SamplingMode::Flat).measurement_time(Duration::from_secs(5));
            group.bench_function(BenchmarkId::new("reference", "f64"), |b| {
                b.iter(|| {
                    let mut ctl = Reference(ReferenceController::new(tables.clone(), true));
                    replay(&mut ctl, &feed)
                })
            });
        }
        group.finish();
    }
}

criterion_group!(benches, steps);
criterion_main!(benches);
