//! Wall-clock benchmarks of one controller step (criterion), on the states
//! of a closed-loop scenario: the reference controller (Clarabel) runs the
//! scenario once, its measurements are recorded, and every implementation
//! then replays that measurement sequence from `init`, so all of them step
//! through the same states. One iteration is the whole scenario; criterion's
//! throughput is steps per second (time per step = 1 / throughput).
//!
//!     cargo bench --manifest-path bench/criterion/Cargo.toml   # generated/ (f64 and f32): Rust, C, reference
//!     bench/criterion.sh [config.toml ...]    # the same for some configs
//!
//! Environment: `BENCH_CONFIGS` (comma-separated config names; default all),
//! `BENCH_SCENARIO` (default `aircraft-stall`), `BENCH_REFERENCE=0`
//! to skip the (slow) reference controller. Instruction counts, which are
//! repeatable where wall-clock time on a shared machine is not, come from
//! bench/instructions.sh.

use criterion::{BenchmarkId, Criterion, SamplingMode, Throughput, criterion_group, criterion_main};
use mpcgen::analysis::qp_dump::QpRecorder;
use mpcgen::config::Config;
use mpcgen::design::tables::ControllerTables;
use mpcgen::reference::controller::ReferenceController;
use runtime::{CController, OnlineController, Reference};
use std::hint::black_box;
use std::path::{Path, PathBuf};
use std::time::Duration;

/// The measurements `[y; pla]` of every step of a reference closed loop.
type Feed = Vec<([f64; 6], f64)>;

fn workspace() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

/// A shipped config by name.
fn config_of(name: &str) -> Option<Config> {
    Config::load(&workspace().join("configs").join(format!("{name}.toml"))).ok()
}

fn record_feed(cfg: &Config, tables: &ControllerTables, scenario: &str) -> Feed {
    let scenario = mpcgen::sim::scenarios::load(scenario).expect("BENCH_SCENARIO names a built-in scenario or a file");
    let mut recorder = QpRecorder::new(ReferenceController::new(tables.clone(), true), true);
    mpcgen::sim::closed_loop::run_with_controller(cfg, &scenario, mpcgen::sim::Faults::NONE, &mut recorder)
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
    let only: Vec<String> =
        std::env::var("BENCH_CONFIGS").map_or(vec![], |v| v.split(',').map(str::to_string).collect());
    // (config, prefix, precision, has Rust, has C, bench the reference too): each config's own
    // controller, then its other-precision variant, which shares the config's reference
    let own = runtime::generated::GENERATED.iter().map(|&(n, p, r, c)| (n, p, None, r, c, true));
    let variants = runtime::generated::PRECISION_VARIANTS.iter().map(|&(n, p, q, r, c)| (n, p, Some(q), r, c, false));
    for (name, prefix, variant, has_rust, has_c, own_config) in own.chain(variants) {
        if !only.is_empty() && !only.iter().any(|o| o == name) {
            continue;
        }
        let Some(cfg) = config_of(name) else {
            eprintln!("skipping {name}: no configs/{name}.toml");
            continue;
        };
        let tables = ControllerTables::build(&cfg, cfg.model.kind).expect("a shipped config builds");
        let feed = record_feed(&cfg, &tables, &scenario);
        let precision = variant.map_or_else(|| format!("{:?}", cfg.codegen.precision).to_lowercase(), str::to_string);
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
        if with_reference && own_config {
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
