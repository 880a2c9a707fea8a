#!/usr/bin/env python3
"""Fill the measured spans of docs/performance.md from the bench reports.

    bench/performance_page.py <now dir> <before dir> <page>

Both dirs hold the reports bench/performance.sh collects: shipped.txt and
variants.txt (bench/instructions.sh), qp-transient.txt and qp-flight.txt
(bench/qp_compare.sh), footprint.txt (bench/footprint.sh), build-times.txt
(CPU seconds of mpcgen build), commands.txt (bench/commands.sh: this code's
commands against the code before), and in the now dir warm-path.txt (bench/warm_path.sh) and
step-split.txt (bench/step_split.sh);
the multiply-add floor is read from generated/<config>/*.c
(what the generator emits, the code the shipped counts were taken on).
Every number on the page comes from these files; the targets are issue 18's.
"""
import pathlib
import re
import subprocess
import sys
import tempfile

from step_split import PARTS

FLASH_TARGET_B = 48 * 1024


def instructions(path):
    """{(config, impl): {median, p99, worst, mean, p, m, rows, steps}} of an instructions.txt."""
    out = {}
    for line in pathlib.Path(path).read_text().splitlines():
        f = line.split()
        if len(f) == 10 and f[1] in ("c", "rust", "reference") and f[2].isdigit():
            keys = ("p", "m", "rows", "steps", "median", "p99", "worst", "mean")
            out[(f[0], f[1])] = dict(zip(keys, map(int, f[2:])))
    return out


FOUR_SCENARIOS = ["snap-accel", "takeoff", "thrust-reverse", "aircraft-stall"]  # bench/instructions.sh's default


def scenarios(path):
    """The scenarios a report ran, as its header names them ("four scenarios" for the default four)."""
    head = pathlib.Path(path).read_text().splitlines()[0]
    names = head.split("scenarios: ", 1)[1].split(";")[0].split()
    return "four scenarios" if names == FOUR_SCENARIOS else ", ".join(names)


def qp(path):
    """{solver: {median, p99, worst, mean}} of one config's qp_compare.txt."""
    out = {}
    for line in pathlib.Path(path).read_text().splitlines():
        f = line.split()
        if len(f) == 9 and f[1].isdigit():
            out[f[0]] = dict(zip(("median", "p99", "worst", "mean"), (int(f[5]), int(f[6]), int(f[7]), float(f[8]))))
    return out


def footprint(path):
    """{(config, opt): {flash, tables, state}} of a footprint.txt."""
    out = {}
    for line in pathlib.Path(path).read_text().splitlines():
        f = line.split()
        if len(f) == 11 and f[1].isdigit():
            out[(f[0], f[4])] = {"flash": int(f[8]), "tables": int(f[9]), "state": int(f[10])}
    return out


def build_times(path):
    """{config: CPU seconds} of a build-times.txt (config, seconds per line)."""
    p = pathlib.Path(path)
    if not p.exists():
        return {}
    return {f[0]: float(f[1]) for f in (line.split() for line in p.read_text().splitlines()) if len(f) == 2}


def commands(path):
    """{(config, precision): (steps, largest |dcommand| [mil], |dcommand| where the commands first differ
    (the largest over the scenarios), steps with another iteration count)} of a commands.txt."""
    out = {}
    if not pathlib.Path(path).exists():
        raise SystemExit(f"error: no {path}: run bench/commands.sh (bench/performance.sh runs it)")
    for line in pathlib.Path(path).read_text().splitlines():
        f = line.split()
        if len(f) == 7 and f[3].isdigit():
            steps, d, first, k = out.get((f[0], f[1]), (0, 0.0, 0.0, 0))
            out[(f[0], f[1])] = (steps + int(f[3]), max(d, float(f[4])), max(first, float(f[5])), k + int(f[6]))
    return out


def warm_path(path):
    """{config: (steps, most, at, daqp_there, set_change, daqp_most, daqp_cold_most)} of a warm-path.txt."""
    out = {}
    for line in pathlib.Path(path).read_text().splitlines():
        f = line.split()
        if len(f) == 8 and f[1].isdigit():
            out[f[0]] = (int(f[1]), int(f[2]), f[3], int(f[4]), int(f[5]), int(f[6]), int(f[7]))
    return out


def step_split(path):
    """{config: [(step, role, instructions, changes, {part: Ir})]} of a step-split.txt."""
    out = {}
    for line in pathlib.Path(path).read_text().splitlines():
        f = line.split()
        if len(f) == 12 and f[2] in ("median", "worst"):
            out.setdefault(f[0], []).append((f[1], f[2], int(f[3]), int(f[4]), dict(zip(PARTS, map(int, f[5:])))))
    return out


def qp_part(parts):
    return sum(v for k, v in parts.items() if k.startswith("qp_"))


def multiply_adds(c_file):
    """Multiply-adds of one step's table products (MODEL_ADVANCE, MODEL_OUTPUT, KALMAN_M,
    PREDICTION), read from the emitted matrix descriptors."""
    return sum(product_multiply_adds(descriptor(c_file, name))
               for name in ("MODEL_ADVANCE", "MODEL_OUTPUT", "KALMAN_M", "PREDICTION"))


DESCRIPTOR = re.compile(
    r"static const matrix (\w+) = \{\s*\{[^}]*?, (\d+), (\d+), (\d+), (\d+), (\d+), \w+ \},"
    r"\s*\{[^}]*?, (\d+), (\d+), (\d+), (\d+), (\d+), \w+ \},\s*\w+, \w+, \w+, \w+, (\d+), (\d+)")
BLOCK_FIELDS = ("points", "rows", "cols", "padded", "stride")


def descriptors(c_file):
    """{name: {"varying": block, "fixed": block, "sparse": entries}} of every emitted matrix
    descriptor, a block as {points, rows, cols, padded, stride}."""
    out = {}
    for m in DESCRIPTOR.finditer(pathlib.Path(c_file).read_text()):
        v = list(map(int, m.groups()[1:]))
        out[m.group(1)] = {"varying": dict(zip(BLOCK_FIELDS, v[0:5])), "fixed": dict(zip(BLOCK_FIELDS, v[5:10])),
                           "sparse": v[10]}
    return out


def descriptor(c_file, name):
    d = descriptors(c_file).get(name)
    if d is None:
        raise SystemExit(f"error: {c_file}: no matrix descriptor for {name}")
    return d


def product_multiply_adds(d):
    """Multiply-adds of one product with a matrix table: a varying block blended from two grid
    points (2 rows x cols), a fixed block once (rows x cols), each sparse entry once."""
    v, f = d["varying"], d["fixed"]
    return 2 * v["rows"] * v["cols"] + f["rows"] * f["cols"] + d["sparse"]


def matrix_bytes(c_file, real_bytes=4):
    """(bytes of the entries every matrix table must hold: each varying entry per grid point, each
    fixed and sparse entry once; bytes as stored, with the pad rows of the chunks of eight)."""
    held = stored = 0
    for d in descriptors(c_file).values():
        v, f = d["varying"], d["fixed"]
        held += v["points"] * v["rows"] * v["cols"] + f["rows"] * f["cols"] + d["sparse"]
        stored += v["points"] * v["stride"] + f["stride"] + d["sparse"]
    return held * real_bytes, stored * real_bytes


def stage_multiply_adds(config):
    """Multiply-adds of one stage of the scheduled prediction's free response: MODEL_ADVANCE with
    its varying block blended from two grid points, of the C that `mpcgen build` emits for config."""
    mpcgen = pathlib.Path(__file__).resolve().parent.parent / "target" / "release" / "mpcgen"
    with tempfile.TemporaryDirectory() as out:
        subprocess.run([str(mpcgen), "build", str(config), "--out", out], check=True, stdout=subprocess.DEVNULL)
        return product_multiply_adds(descriptor(next(pathlib.Path(out).glob("*.c")), "MODEL_ADVANCE"))


def fmt(x):
    return f"{x:,.0f}".replace(",", " ")


def ratio(a, b):
    return f"{a / b:.2f}"


def verdict(ok):
    return "met" if ok else "**missed**"


def main():
    now_dir, before_dir, page_path = map(pathlib.Path, sys.argv[1:4])
    now, before = instructions(now_dir / "shipped.txt"), instructions(before_dir / "shipped.txt")
    var_now, var_before = instructions(now_dir / "variants.txt"), instructions(before_dir / "variants.txt")
    var_scen = scenarios(now_dir / "variants.txt")
    if scenarios(before_dir / "variants.txt") != var_scen:
        raise SystemExit("the variants before and now ran different scenarios")
    fp_now, fp_before = footprint(now_dir / "footprint.txt"), footprint(before_dir / "footprint.txt")
    bt_now, bt_before = build_times(now_dir / "build-times.txt"), build_times(before_dir / "build-times.txt")
    qps = {case: (qp(now_dir / f"qp-{case}.txt"), qp(before_dir / f"qp-{case}.txt")) for case in ("transient", "flight")}
    spans = {}

    configs = sorted({c for c, _ in now}, key=lambda c: (not c.startswith("transient"), c))
    rows = ["| config (p, m, rows) | impl | before median / p99 / worst | now median / p99 / worst | now / before (median, worst) |",
            "|---|---|---|---|---|"]
    for c in configs:
        for impl in ("c", "rust", "reference"):
            n, b = now.get((c, impl)), before.get((c, impl))
            if n is None:
                continue
            dims = f"{c} ({n['p']}, {n['m']}, {n['rows']})" if impl == "c" else ""
            was = f"{fmt(b['median'])} / {fmt(b['p99'])} / {fmt(b['worst'])}" if b else "(not counted)"
            change = f"{ratio(n['median'], b['median'])}, {ratio(n['worst'], b['worst'])}" if b else ""
            rows.append(f"| {dims} | {impl} | {was} | {fmt(n['median'])} / {fmt(n['p99'])} / {fmt(n['worst'])} | {change} |")
    spans["instructions"] = "\n".join(rows)

    order = sorted({c for c, _ in var_now}, key=lambda c: (("scheduled" in c), var_now[(c, "c")]["m"], var_now[(c, "c")]["p"]))
    rows = [f"| config (p, m, rows), {var_scen} | C before median / worst | C now median / worst | now worst / median | Rust now median / worst | Rust / C (median, worst) |",
            "|---|---|---|---|---|---|"]
    for c in order:
        n, b, r = var_now[(c, "c")], var_before.get((c, "c")), var_now[(c, "rust")]
        was = f"{fmt(b['median'])} / {fmt(b['worst'])}" if b else "(not counted)"
        rows.append(f"| {c} ({n['p']}, {n['m']}, {n['rows']}) | {was} | {fmt(n['median'])} / {fmt(n['worst'])} | "
                    f"{ratio(n['worst'], n['median'])} | {fmt(r['median'])} / {fmt(r['worst'])} | "
                    f"{ratio(r['median'], n['median'])}, {ratio(r['worst'], n['worst'])} |")
    spans["variants"] = "\n".join(rows)

    # scheduled against frozen at the same p
    frozen_of = {20: "transient-hydraulic", 50: "paper-p50", 100: "paper-p100"}
    rows = [f"| p | frozen C median ({var_scen}) | scheduled C median before → now | scheduled / frozen before → now | `mpcgen build` CPU s before → now |",
            "|---|---|---|---|---|"]
    sched_ratio = {}
    for p, frozen in frozen_of.items():
        s = f"paper-scheduled-p{p}"
        if (s, "c") not in var_now or (frozen, "c") not in var_now:
            continue
        fz, sn, sb = var_now[(frozen, "c")], var_now[(s, "c")], var_before.get((s, "c"))
        fzb = var_before.get((frozen, "c"))
        sched_ratio[p] = sn["median"] / fz["median"]
        was = f"{ratio(sb['median'], fzb['median'])} → " if sb and fzb else ""
        times = f"{bt_before[s]:.1f} → {bt_now[s]:.1f}" if s in bt_before and s in bt_now else (f"{bt_now[s]:.1f}" if s in bt_now else "")
        rows.append(f"| {p} | {fmt(fz['median'])} | {fmt(sb['median']) + ' → ' if sb else ''}{fmt(sn['median'])} | "
                    f"{was}{sched_ratio[p]:.2f} | {times} |")
    spans["scheduled"] = "\n".join(rows)

    rows = ["| config | solver | before median / mean | now median / mean | now worst |", "|---|---|---|---|---|"]
    for case, (n, b) in qps.items():
        for solver in ("emitted-cold", "emitted-warm", "daqp", "daqp-solve", "clarabel"):
            if solver not in n:
                continue
            was = f"{fmt(b[solver]['median'])} / {fmt(b[solver]['mean'])}" if solver in b else ""
            rows.append(f"| {case} | {solver} | {was} | {fmt(n[solver]['median'])} / {fmt(n[solver]['mean'])} | {fmt(n[solver]['worst'])} |")
    spans["qp"] = "\n".join(rows)

    rows = ["| config | flash -O2 before → now | flash -Os before → now | of which tables (now) | state (now) |", "|---|---|---|---|---|"]
    for c in sorted({c for c, _ in fp_now}, key=lambda c: (not c.startswith("transient"), c)):
        cell = []
        for opt in ("-O2", "-Os"):
            n, b = fp_now[(c, opt)], fp_before.get((c, opt))
            cell.append(f"{fmt(b['flash'])} → {fmt(n['flash'])}" if b else fmt(n["flash"]))
        rows.append(f"| {c} | {cell[0]} | {cell[1]} | {fmt(fp_now[(c, '-O2')]['tables'])} | {fmt(fp_now[(c, '-O2')]['state'])} |")
    spans["footprint"] = "\n".join(rows)

    # the targets of issue 18, each checked on the figures above
    flight = [c for c in configs if c.startswith("flight")]
    t = now["transient-hydraulic", "c"]
    rows = ["| target | measured | |", "|---|---|---|"]
    rows.append(f"| paper case C median ≤ 5 000, worst ≤ 10 000 | {fmt(t['median'])} / {fmt(t['worst'])} | "
                f"{verdict(t['median'] <= 5000 and t['worst'] <= 10000)} |")
    fm = max(now[(c, 'c')]['median'] for c in flight)
    fw = max(now[(c, 'c')]['worst'] for c in flight)
    rows.append(f"| flight cases C median ≤ 10 000, worst ≤ 30 000 (the largest of the four) | {fmt(fm)} / {fmt(fw)} | "
                f"{verdict(fm <= 10000 and fw <= 30000)} |")
    m_sweep = [c for c in order if "scheduled" not in c and var_now[(c, "c")]["p"] == 50]
    spread = max(var_now[(c, "c")]["worst"] / var_now[(c, "c")]["median"] for c in m_sweep)
    rows.append(f"| worst ≤ 3× median, m ≤ 10 at p = 50 (C, {var_scen}; the largest) | {spread:.2f}× | {verdict(spread <= 3.0)} |")
    sr = ", ".join(f"{sched_ratio[p]:.2f}× at p = {p}" for p in (20, 50) if p in sched_ratio)
    rows.append(f"| `scheduled` ≤ 4× `frozen` at p = 20 and 50 | {sr} | "
                f"{verdict(all(sched_ratio.get(p, 99) <= 4.0 for p in (20, 50)))} |")
    sched_bt = {c: s for c, s in bt_now.items() if "scheduled" in c}
    if sched_bt:
        rows.append(f"| `mpcgen build` of a scheduled config ≤ 2 s (CPU, the largest) | {max(sched_bt.values()):.1f} s "
                    f"({max(sched_bt, key=sched_bt.get)}) | {verdict(max(sched_bt.values()) <= 2.0)} |")
    rr = [(now[(c, 'rust')]['median'] / now[(c, 'c')]['median'], now[(c, 'rust')]['worst'] / now[(c, 'c')]['worst'], c)
          for c in configs]
    rm, rw = max(r[0] for r in rr), max(r[1] for r in rr)
    vr = [(var_now[(c, 'rust')]['median'] / var_now[(c, 'c')]['median'], var_now[(c, 'rust')]['worst'] / var_now[(c, 'c')]['worst'])
          for c in order if "scheduled" not in c]
    rows.append(f"| generated Rust ≤ 1.1× the C, median and worst (every shipped config; the largest) | "
                f"{rm:.2f}× / {rw:.2f}× ({max(rr, key=lambda r: r[1])[2]}; the frozen bench variants up to "
                f"{max(v[0] for v in vr):.2f}× / {max(v[1] for v in vr):.2f}×) | {verdict(rm <= 1.1 and rw <= 1.1)} |")
    fq = qps["flight"][0]
    wm, wmean = fq["emitted-warm"]["median"] / fq["daqp-solve"]["median"], fq["emitted-warm"]["mean"] / fq["daqp-solve"]["mean"]
    rows.append(f"| emitted QP warm ≤ 1.0× DAQP's solve phase, median and mean, flight QPs | {wm:.2f}× / {wmean:.2f}× | "
                f"{verdict(wm <= 1.0 and wmean <= 1.0)} |")
    fl = max(fp_now[(c, "-Os")]["flash"] for c in flight if (c, "-Os") in fp_now)
    rows.append(f"| f32 Cortex-M4F flash of the flight configs ≤ 48 KiB = 49 152 B (-Os, the largest) | {fmt(fl)} B | "
                f"{verdict(fl <= FLASH_TARGET_B)} |")
    spans["targets"] = "\n".join(rows)

    # floors: what the arithmetic needs
    root = pathlib.Path(__file__).resolve().parent.parent
    rows = ["| config | table multiply-adds per step | C median | median / multiply-adds | QP rows × variables | "
            "flash: f32 tables + code at -Os | f32 matrix entries held / stored [B] |",
            "|---|---|---|---|---|---|---|"]
    for c in configs:
        gen = sorted((root / "generated" / c).glob("*.c"))
        if not gen:
            continue
        macs = multiply_adds(gen[0])
        n = now[(c, "c")]
        fpc = fp_now.get((c, "-Os"))
        flash = f"{fmt(fpc['tables'])} + {fmt(fpc['flash'] - fpc['tables'])}" if fpc else ""
        f32 = sorted((root / "generated" / f"{c}-f32").glob("*.c"))
        held = "{} / {}".format(*map(fmt, matrix_bytes(f32[0]))) if f32 else ""
        rows.append(f"| {c} | {fmt(macs)} | {fmt(n['median'])} | {n['median'] / macs:.2f} | {n['rows']} × {n['m'] + 1} | "
                    f"{flash} | {held} |")
    spans["floors"] = "\n".join(rows)

    # the scheduled prediction's floor: its stage kernel per horizon step
    rows = ["| p | stage multiply-adds (`MODEL_ADVANCE`, blended) | scheduled − frozen C median, per stage | "
            "per multiply-add | per stage at 4× frozen | per multiply-add that needs |",
            "|---|---|---|---|---|---|"]
    for p, frozen in frozen_of.items():
        s_name = f"paper-scheduled-p{p}"
        if (s_name, "c") not in var_now:
            continue
        macs = stage_multiply_adds(root / "bench" / "configs" / f"{s_name}.toml")
        extra = (var_now[(s_name, "c")]["median"] - var_now[(frozen, "c")]["median"]) / p
        budget = 3 * var_now[(frozen, "c")]["median"] / p
        rows.append(f"| {p} | {fmt(macs)} | {fmt(extra)} | {extra / macs:.2f} | {fmt(budget)} | {budget / macs:.2f} |")
    spans["scheduled-floor"] = "\n".join(rows)

    rows = ["| config | precision | steps (four scenarios) | largest \\|command now − before\\| [mil] | "
            "\\|command now − before\\| where the commands first differ [mil] (the largest of the four) | "
            "steps with another QP iteration count |",
            "|---|---|---|---|---|---|"]
    cmd = commands(now_dir / "commands.txt")
    for c, prec in sorted(cmd, key=lambda cp: (not cp[0].startswith("transient"), cp[0], cp[1] != "f64")):
        steps, d, first, k = cmd[(c, prec)]
        rows.append(f"| {c} | {prec} | {fmt(steps)} | {d:.1e} | {first:.1e} | {k} |")
    spans["commands"] = "\n".join(rows)

    rows = ["| config (p, m, rows) | steps | most changes, emitted QP warm | at (scenario:step) | DAQP warm there | "
            "optimal set change there | most changes, DAQP warm / cold |",
            "|---|---|---|---|---|---|---|"]
    wp = warm_path(now_dir / "warm-path.txt")
    for c in sorted(wp, key=lambda c: var_now[(c, "c")]["m"] if (c, "c") in var_now else 0):
        steps, most, at, daqp_there, change, daqp_most, cold_most = wp[c]
        n = var_now.get((c, "c"))
        dims = f" ({n['p']}, {n['m']}, {n['rows']})" if n else ""
        rows.append(f"| {c}{dims} | {fmt(steps)} | {most} | {at.replace(',', ', ')} | {daqp_there} | {change} | "
                    f"{daqp_most} / {cold_most} |")
    spans["warm-path"] = "\n".join(rows)

    split = step_split(now_dir / "step-split.txt")
    rows = ["| config | step (scenario:step) | | instructions | QP changes | table products | rest of the step | "
            "QP scan | QP working set | QP primal and refinement | QP checks | QP rest |",
            "|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for c, steps in split.items():
        for step, role, n, changes, parts in steps:
            rows.append(f"| {c} | {step} | {role} | {fmt(n)} | {changes} | " + " | ".join(fmt(parts[k]) for k in PARTS) + " |")
    spans["step-split"] = "\n".join(rows)

    # what worst <= 3x median needs of the QP: with the table products and the rest of each step as
    # they are, F_w + k Q_w <= 3 (F_m + k Q_m) for every listed step above 3x
    rows = ["| config | 3 × median | steps above it (of those listed) | QP at most, × today's (every step's) | "
            "the costliest step with the median's table products |",
            "|---|---|---|---|---|"]
    for c, steps in split.items():
        if c not in m_sweep:
            continue
        (_, _, med, _, mp), = [s for s in steps if s[1] == "median"]
        worst = [s for s in steps if s[1] == "worst"]
        fm, qm = med - qp_part(mp), qp_part(mp)
        over = [s for s in worst if s[2] > 3 * med]
        # a step whose QP is at most 3x the median's needs its other parts faster: no k does it
        ks = [(3 * fm - (n - qp_part(p))) / (qp_part(p) - 3 * qm) if qp_part(p) > 3 * qm else 0.0
              for _, _, n, _, p in over]
        k = f"{min(ks):.2f}" if over else "(none above)"
        step, _, n, _, p = worst[0]
        grid = n - (p["tables"] - mp["tables"])
        rows.append(f"| {c} | {fmt(3 * med)} | {len(over)} of {len(worst)} | {k} | {fmt(grid)} ({step}, "
                    f"{'within' if grid <= 3 * med else 'above'} 3×) |")
    spans["m-spread-budget"] = "\n".join(rows)

    page = page_path.read_text()
    for name, body in spans.items():
        start, end = f"<!-- perf:{name} -->\n", "<!-- /perf -->"
        pattern = re.escape(start) + ".*?" + re.escape(end)
        if not re.search(pattern, page, flags=re.S):
            raise SystemExit(f"error: {page_path}: no span <!-- perf:{name} --> ... <!-- /perf -->")
        page = re.sub(pattern, lambda _: start + body + "\n" + end, page, flags=re.S)
    page_path.write_text(page)
    return 0


if __name__ == "__main__":
    sys.exit(main())
