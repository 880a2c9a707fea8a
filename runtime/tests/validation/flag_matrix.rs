//! The ECU's own compiler flags. Teams compile the emitted `.c` with their
//! flags, not ours, so every shipped controller is compiled with
//! {gcc, clang} × {-O0, -O2, -O3, -Os} × {-std=c99, -std=gnu99} ×
//! {-ffp-contract=off, fast} (x86-64 with `-mfma`, so that contraction can
//! happen at all), loaded as a shared object, and run in closed loop on the
//! truth engine through every built-in scenario:
//! - contraction off: every step bitwise equal to the generated Rust module
//!   (an object without fused multiply-adds is stepped on the Rust loop's own
//!   measurements: equal at every step, its closed loop is that loop);
//! - contraction fast: clearance within 1e-6 mil and commands within 1e-4 mil
//!   of the generated Rust module's closed loop (the validated f64 code), and,
//!   optimised, the object really holds fused multiply-adds (else the check
//!   would prove nothing).
//!
//! Those bounds presume a closed loop that does not amplify rounding. The
//! test measures that first: the generated Rust loop is run again with the
//! measured clearance offset by 1e-12 mil. Where that alone moves the loop
//! past those bounds (the flight-hydraulic configs, which ride the clearance
//! limit on the soft constraint: a 1e-12 mil offset grows to ~3e-3 mil of
//! command), no compiled variant can stay within them, and the contracted
//! builds are held to what the loop itself does with a rounding-sized
//! disturbance instead: no more than ten times that deviation.
//!
//! The Cortex-M4F object is checked for what the header comment promises:
//! arm-none-eabi-gcc -O2 compiles every controller clean in gnu99 and c99,
//! and contracts the f32 code into `vfma` only in gnu99.
//!
//! With `MPCGEN_DOC_DIR` set, the worst figures are written to
//! `$MPCGEN_DOC_DIR` (docs/generate.sh assembles docs/compiler-flags.md).

use crate::common;
use common::{Impl, run_controller};
use mpcgen::sim::scenarios::Scenario;
use mpcgen::sim::{Faults, Trajectory};
use runtime::{CController, CEntry, OnlineController, StepReport};
use std::path::{Path, PathBuf};
use std::process::Command;

const OPTS: [&str; 4] = ["-O0", "-O2", "-O3", "-Os"];
const STDS: [&str; 2] = ["-std=c99", "-std=gnu99"];
const CONTRACT: [&str; 2] = ["-ffp-contract=off", "-ffp-contract=fast"];
const STRICT: [&str; 4] = ["-Wall", "-Wextra", "-Werror", "-pedantic"];

fn scratch(test: &str) -> PathBuf {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join("flag-matrix").join(test);
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

fn generated(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../generated").join(name)
}

/// A controller compiled with one set of flags, loaded from its shared object
/// (the emitted `.c` and its `runtime::shim_source` shim).
struct Loaded {
    // dropped before the library whose code it calls
    controller: CController,
    _lib: libloading::Library,
}

/// A symbol of a loaded library, copied out (function pointers).
///
/// # Safety
/// `T` must be the symbol's real type.
unsafe fn symbol<T: Copy>(lib: &libloading::Library, name: &str) -> T {
    // SAFETY: as the caller promises.
    unsafe { *lib.get::<T>(name.as_bytes()).unwrap_or_else(|e| panic!("{name}: {e}")) }
}

impl Loaded {
    fn new(so: &Path, prefix: &str) -> Loaded {
        // SAFETY: the object holds the emitted controller and its shim, which have no
        // initialisers; the shim's functions have CEntry's signatures, and the library
        // outlives the controller (field order).
        unsafe {
            let lib = libloading::Library::new(so).expect("the shared object loads");
            let entry = CEntry {
                create: symbol(&lib, &format!("{prefix}_shim_create")),
                destroy: symbol(&lib, &format!("{prefix}_shim_destroy")),
                state_bytes: symbol(&lib, &format!("{prefix}_shim_state_bytes")),
                step: symbol(&lib, &format!("{prefix}_shim_step")),
            };
            let controller = CController::from_entry(entry).expect("the shim allocates a state");
            Loaded { controller, _lib: lib }
        }
    }
}

impl OnlineController for Loaded {
    fn step(&mut self, y: &[f64; 6], pla_pct: f64, setpoint_mil: Option<f64>) -> StepReport {
        self.controller.step(y, pla_pct, setpoint_mil)
    }
}

/// Fused multiply-add instructions in an object's disassembly.
fn fma_count(objdump: &str, obj: &Path) -> usize {
    let out = Command::new(objdump).arg("-d").arg(obj).output().expect("objdump runs");
    String::from_utf8_lossy(&out.stdout)
        .lines()
        .filter_map(|l| l.split('\t').nth(2))
        .filter(|ins| {
            let op = ins.split_whitespace().next().unwrap_or("");
            // x86: vfmadd/vfmsub/vfnmadd/vfnmsub…; Arm: vfma/vfms/vfnma/vfnms
            op.starts_with("vfma") || op.starts_with("vfms") || op.starts_with("vfnma") || op.starts_with("vfnms")
        })
        .count()
}

/// Compile `cc flags... controller.c shim.c` into a shared object.
fn compile(dir: &Path, name: &str, prefix: &str, cc: &str, flags: &[&str]) -> PathBuf {
    let tag: String =
        flags.iter().map(|f| f.trim_start_matches('-').replace(['=', '-'], "")).collect::<Vec<_>>().join("_");
    let so = dir.join(format!("{name}-{cc}-{tag}.so"));
    let shim_c = dir.join(format!("{prefix}_shim.c"));
    if !shim_c.exists() {
        std::fs::write(&shim_c, runtime::shim_source(prefix)).unwrap();
    }
    let gen_dir = generated(name);
    let out = Command::new(cc)
        .args(flags)
        .args(STRICT)
        .args(["-mfma", "-fPIC", "-shared", "-I"])
        .arg(&gen_dir)
        .arg(gen_dir.join(format!("{prefix}.c")))
        .arg(&shim_c)
        .arg("-o")
        .arg(&so)
        .output()
        .expect("the compiler runs");
    assert!(out.status.success(), "{name}: {cc} {flags:?}:\n{}", String::from_utf8_lossy(&out.stderr));
    so
}

/// One compiled variant's worst differences from the generated Rust, over every scenario.
struct Outcome {
    label: String,
    /// The loop's own deviation under a 1e-12 mil clearance offset (clearance, command) [mil].
    sensitivity: (f64, f64),
    contracted: bool,
    fmas: usize,
    bitwise: bool,
    clr_mil: f64,
    command_mil: f64,
}

fn compare(rust: &[(Trajectory, Vec<StepReport>)], c: &[(Trajectory, Vec<StepReport>)]) -> (bool, f64, f64) {
    let (mut bitwise, mut clr, mut cmd) = (true, 0.0f64, 0.0f64);
    for ((tr, rr), (tc, rc)) in rust.iter().zip(c) {
        assert_eq!(tr.samples.len(), tc.samples.len());
        bitwise &= rr.len() == rc.len() && rr.iter().zip(rc).all(|(a, b)| a.bits() == b.bits());
        for (a, b) in tr.samples.iter().zip(&tc.samples) {
            clr = clr.max((a.clr_mil - b.clr_mil).abs());
            cmd = cmd.max((a.command_mil - b.command_mil).abs());
        }
    }
    (bitwise, clr, cmd)
}

/// The generated controller, keeping what it was given at each step (measurements, PLA).
struct Feed {
    controller: Box<dyn OnlineController>,
    inputs: Vec<([f64; 6], f64)>,
}

impl OnlineController for Feed {
    fn step(&mut self, y: &[f64; 6], pla_pct: f64, setpoint_mil: Option<f64>) -> StepReport {
        self.inputs.push((*y, pla_pct));
        self.controller.step(y, pla_pct, setpoint_mil)
    }
}

/// A compiled object against the generated Rust loop: (bitwise, worst clearance
/// and command differences [mil]). Without fused multiply-adds it should step
/// bitwise like the Rust module on the Rust loop's own measurements (`feeds`),
/// and then, by induction over the steps, its closed loop is the Rust loop
/// itself; otherwise the loop is closed with it.
fn against_rust(
    name: &str,
    prefix: &str,
    so: &Path,
    fmas: usize,
    scenarios: &[Scenario],
    feeds: &[Vec<([f64; 6], f64)>],
    rust: &[(Trajectory, Vec<StepReport>)],
) -> (bool, f64, f64) {
    let replays_bitwise = fmas == 0
        && feeds.iter().zip(rust).all(|(feed, (_, reports))| {
            let mut c = Loaded::new(so, prefix);
            feed.iter().zip(reports).all(|((y, pla), r)| c.step(y, *pla, None).bits() == r.bits())
        });
    if replays_bitwise {
        return (true, 0.0, 0.0);
    }
    let c: Vec<_> =
        scenarios.iter().map(|s| run_controller(name, &mut Loaded::new(so, prefix), s, Faults::default())).collect();
    compare(rust, &c)
}

/// The generated controller with its clearance measurement offset by a constant.
struct Offset(Box<dyn OnlineController>, f64);

impl OnlineController for Offset {
    fn step(&mut self, y: &[f64; 6], pla_pct: f64, setpoint_mil: Option<f64>) -> StepReport {
        let mut y = *y;
        y[3] += self.1;
        self.0.step(&y, pla_pct, setpoint_mil)
    }
}

/// How far a rounding-sized disturbance (1e-12 mil on the measured
/// clearance) moves the generated Rust closed loop: (clearance, command) [mil].
fn loop_sensitivity(
    name: &str,
    prefix: &str,
    scenarios: &[Scenario],
    rust: &[(Trajectory, Vec<StepReport>)],
) -> (f64, f64) {
    let offset: Vec<_> = scenarios
        .iter()
        .map(|s| {
            run_controller(name, &mut Offset(common::controller(name, prefix, Impl::Rust), 1e-12), s, Faults::default())
        })
        .collect();
    let (_, clr, cmd) = compare(rust, &offset);
    (clr, cmd)
}

fn cpu_has_fma() -> bool {
    std::fs::read_to_string("/proc/cpuinfo")
        .is_ok_and(|t| t.lines().any(|l| l.starts_with("flags") && l.split_whitespace().any(|f| f == "fma")))
}

#[test]
fn every_shipped_controller_under_the_ecus_flags_in_closed_loop() {
    if !cfg!(all(target_arch = "x86_64", target_os = "linux")) || !cpu_has_fma() {
        mpcgen_e2e::skip("the flag matrix needs x86-64 Linux with FMA (it compiles with -mfma)");
        return;
    }
    let mut compilers = vec!["gcc"];
    if mpcgen_e2e::tool_or_skip("clang", "the clang half of the flag matrix") {
        compilers.push("clang");
    }
    let dir = scratch("x86-64");
    let scenarios: Vec<Scenario> =
        mpcgen::sim::scenarios::BUILT_IN.iter().map(|s| mpcgen::sim::scenarios::built_in(s).unwrap()).collect();
    let mut outcomes = vec![];
    for &(name, prefix, has_rust, has_c) in runtime::generated::GENERATED {
        assert!(has_rust && has_c, "{name}");
        let mut feeds = vec![];
        let rust: Vec<_> = scenarios
            .iter()
            .map(|s| {
                let mut feed = Feed { controller: common::controller(name, prefix, Impl::Rust), inputs: vec![] };
                let run = run_controller(name, &mut feed, s, Faults::default());
                feeds.push(feed.inputs);
                run
            })
            .collect();
        let sensitivity = loop_sensitivity(name, prefix, &scenarios, &rust);
        let mut jobs = vec![];
        for cc in &compilers {
            for opt in OPTS {
                for std in STDS {
                    for contract in CONTRACT {
                        jobs.push((*cc, [opt, std, contract]));
                    }
                }
            }
        }
        // two workers: compiling and the closed loops share the machine's cores
        let next = std::sync::atomic::AtomicUsize::new(0);
        let results = std::sync::Mutex::new(vec![]);
        std::thread::scope(|scope| {
            for _ in 0..2 {
                scope.spawn(|| {
                    loop {
                        let k = next.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
                        let Some((cc, flags)) = jobs.get(k) else { break };
                        let so = compile(&dir, name, prefix, cc, flags);
                        let fmas = fma_count("objdump", &so);
                        let (bitwise, clr_mil, command_mil) =
                            against_rust(name, prefix, &so, fmas, &scenarios, &feeds, &rust);
                        let _ = std::fs::remove_file(&so);
                        results.lock().unwrap().push(Outcome {
                            label: format!("{name} {cc} {}", flags.join(" ")),
                            sensitivity,
                            contracted: flags[2].ends_with("fast"),
                            fmas,
                            bitwise,
                            clr_mil,
                            command_mil,
                        });
                    }
                });
            }
        });
        outcomes.extend(results.into_inner().unwrap());
    }
    outcomes.sort_by(|a, b| a.label.cmp(&b.label));
    let report = report(&outcomes, &compilers, scenarios.len());
    eprintln!("{report}");
    let mut failures = vec![];
    for o in &outcomes {
        eprintln!("{}: fma {} bitwise {} clr {:.2e} cmd {:.2e}", o.label, o.fmas, o.bitwise, o.clr_mil, o.command_mil);
        if o.contracted {
            let (clr_bound, command_bound) = contraction_bounds(o.sensitivity);
            if o.clr_mil > clr_bound || o.command_mil > command_bound {
                failures.push(format!(
                    "{}: clearance {:.2e} mil, command {:.2e} mil from the generated Rust (bounds {clr_bound:.1e}, {command_bound:.1e})",
                    o.label, o.clr_mil, o.command_mil
                ));
            }
            if !o.label.contains("-O0") && o.fmas == 0 {
                failures
                    .push(format!("{}: no fused multiply-add in the object: contraction was not exercised", o.label));
            }
        } else {
            if o.fmas != 0 {
                failures.push(format!("{}: {} fused multiply-adds although contraction is off", o.label, o.fmas));
            }
            if !o.bitwise {
                failures.push(format!(
                    "{}: not bitwise equal to the generated Rust (clearance {:.2e} mil)",
                    o.label, o.clr_mil
                ));
            }
        }
    }
    assert!(failures.is_empty(), "{} of {} builds:\n{}", failures.len(), outcomes.len(), failures.join("\n"));
    if let Ok(doc) = std::env::var("MPCGEN_DOC_DIR") {
        std::fs::write(Path::new(&doc).join("compiler-flags-x86-64.md"), report).unwrap();
    }
}

/// What a contracted build may deviate from the generated Rust (clearance, command) [mil]:
/// 1e-6 / 1e-4 where the loop keeps a rounding-sized disturbance within
/// those bounds itself; else ten times the loop's own deviation under it.
fn contraction_bounds(sensitivity: (f64, f64)) -> (f64, f64) {
    const BOUNDS: (f64, f64) = (1e-6, 1e-4);
    if sensitivity.0 <= BOUNDS.0 && sensitivity.1 <= BOUNDS.1 {
        BOUNDS
    } else {
        (10.0 * sensitivity.0, 10.0 * sensitivity.1)
    }
}

/// The figures as a markdown page.
fn report(outcomes: &[Outcome], compilers: &[&str], scenarios: usize) -> String {
    let mut s = format!(
        "## x86-64: the closed loop under each flag set\n\n\
         Every shipped controller (f64) compiled with {{{}}} × {{{}}} × {{{}}} × {{{}}}, `-mfma`, each run in \
         closed loop on the truth engine through the {scenarios} built-in scenarios and compared with the \
         generated Rust module at every sample. *Loop sensitivity*: how far the generated Rust loop itself \
         moves when its clearance measurement is offset by 1e-12 mil (clearance / command, mil).\n\n\
         | config | loop sensitivity | compiler | contract | builds | bitwise equal | FMAs in the object | worst clearance diff [mil] | worst command diff [mil] | bound asserted |\n\
         |---|---|---|---|---|---|---|---|---|---|\n",
        compilers.join(", "),
        OPTS.join(", "),
        STDS.join(", "),
        CONTRACT.join(", ")
    );
    let mut configs: Vec<&str> = outcomes.iter().filter_map(|o| o.label.split(' ').next()).collect();
    configs.dedup();
    for config in configs {
        for cc in compilers {
            for contract in CONTRACT {
                let group: Vec<&Outcome> = outcomes
                    .iter()
                    .filter(|o| o.label.starts_with(&format!("{config} {cc} ")) && o.label.ends_with(contract))
                    .collect();
                let Some(first) = group.first() else { continue };
                let (lo, hi) = group.iter().fold((usize::MAX, 0), |(lo, hi), o| (lo.min(o.fmas), hi.max(o.fmas)));
                let bound = if !first.contracted {
                    "bitwise".to_string()
                } else {
                    let (c, u) = contraction_bounds(first.sensitivity);
                    format!("{c:.0e} / {u:.0e}")
                };
                s += &format!(
                    "| {config} | {:.1e} / {:.1e} | {cc} | {} | {} | {} | {lo}…{hi} | {:.1e} | {:.1e} | {bound} |\n",
                    first.sensitivity.0,
                    first.sensitivity.1,
                    contract.trim_start_matches("-ffp-contract="),
                    group.len(),
                    group.iter().filter(|o| o.bitwise).count(),
                    group.iter().map(|o| o.clr_mil).fold(0.0, f64::max),
                    group.iter().map(|o| o.command_mil).fold(0.0, f64::max),
                );
            }
        }
    }
    s += "\nAt -O0 neither compiler fuses, whatever -ffp-contract says, so those builds stay bitwise equal.\n";
    let mut amplifying: Vec<String> = outcomes
        .iter()
        .filter(|o| contraction_bounds(o.sensitivity) != (1e-6, 1e-4))
        .map(|o| format!("{} (command ×{:.0e})", o.label.split(' ').next().unwrap_or(""), o.sensitivity.1 / 1e-12))
        .collect();
    amplifying.dedup();
    if !amplifying.is_empty() {
        s += &format!(
            "\nThe closed loop itself amplifies a 1e-12 mil disturbance past 1e-6 / 1e-4 mil in: {}. These configs \
             ride the clearance limit on the soft constraint for most of every scenario; measured there, a \
             1e-12 mil offset grows about tenfold every 2 s and levels off near 1e-3 mil of command, so any \
             rounding difference (another compiler, FMA, f32) ends up the same size. Their contracted builds \
             are held to ten times the loop's own sensitivity instead of the fixed bounds.\n",
            amplifying.join(", ")
        );
    }
    s
}

#[test]
fn cortex_m4f_objects_compile_clean_and_contract_only_in_gnu_mode() {
    if !mpcgen_e2e::tool_or_skip("arm-none-eabi-gcc", "the Cortex-M4F flag checks") {
        return;
    }
    let dir = scratch("cortex-m4f");
    let arm = ["-mcpu=cortex-m4", "-mthumb", "-mfloat-abi=hard", "-mfpu=fpv4-sp-d16", "-O2", "-ffreestanding"];
    let own = runtime::generated::GENERATED.iter().map(|&(n, p, ..)| (n.to_string(), p, "f64"));
    let f32s = runtime::generated::PRECISION_VARIANTS.iter().map(|&(n, p, q, ..)| (format!("{n}-{q}"), p, q));
    let mut rows = vec![];
    for (folder, prefix, precision) in own.chain(f32s) {
        let mut counts = vec![];
        for std in STDS {
            let obj = dir.join(format!("{prefix}{std}.o"));
            let gen_dir = generated(&folder);
            let out = Command::new("arm-none-eabi-gcc")
                .arg(std)
                .args(STRICT)
                .args(arm)
                .arg("-I")
                .arg(&gen_dir)
                .arg("-c")
                .arg(gen_dir.join(format!("{prefix}.c")))
                .arg("-o")
                .arg(&obj)
                .output()
                .unwrap();
            assert!(out.status.success(), "{folder} {std}:\n{}", String::from_utf8_lossy(&out.stderr));
            counts.push(fma_count("arm-none-eabi-objdump", &obj));
        }
        rows.push(format!("| {folder} | {precision} | {} | {} |", counts[0], counts[1]));
        assert_eq!(counts[0], 0, "{folder}: -std=c99 must not contract");
        if precision == "f32" {
            // the header comment's claim: gcc's GNU mode fuses the single-precision FPU's multiply-adds
            assert!(counts[1] > 0, "{folder}: gnu99 did not contract; the header comment's flag advice is stale");
        }
    }
    let page = format!(
        "## Cortex-M4F: arm-none-eabi-gcc {}\n\nFused multiply-adds (`vfma`, `vfms`, …) in each object, \
         compiled clean with `-Wall -Wextra -Werror -pedantic`. The FPU is single precision: f64 code calls \
         the soft-float library and has none.\n\n| controller | precision | -std=c99 | -std=gnu99 |\n|---|---|---|---|\n{}\n",
        arm.join(" "),
        rows.join("\n")
    );
    eprintln!("{page}");
    if let Ok(doc) = std::env::var("MPCGEN_DOC_DIR") {
        std::fs::write(Path::new(&doc).join("compiler-flags-cortex-m4f.md"), page).unwrap();
    }
}
