"""What reduction saves on a microcontroller: the exported C controllers, measured (issue 11).

Run: ``python bench/bench_export.py [--batches 400] [--batch 1000] [--rounds 3] [--json]``.

For R15, DPP5, DPP4 (and every ``controllers/designed_*.toml`` present), each form (``ss``,
``sos``) and precision (float32, float64), exported at 1 kHz with the conditioning anti-windup:

1. **Cost per update [ns]**: a C timing harness (``gcc -O2 -std=c99``, the controller in its own
   translation unit, so every update is a real call) calls ``IDENT_step`` on a recorded error
   signal, in ``--batches`` batches of ``--batch`` calls timed with ``clock_gettime``; the
   figure is the median over batches (and over ``--rounds`` interleaved rounds, the median of
   the round medians). A baseline function with the same signature that returns its input is
   timed in the same harness run; the net cost is the difference, and R15 / DPP4 the ratio.
2. **Flash and RAM [bytes]**: ``size -A`` of ``IDENT.o`` (``gcc -O2 -c``): code ``.text``,
   coefficients ``.rodata*``; RAM is ``sizeof(IDENT_state)`` (the caller's) plus ``.data`` and
   ``.bss``. With ``arm-none-eabi-gcc`` on the PATH the same for a Cortex-M4F build
   (``-mcpu=cortex-m4 -mthumb -mfpu=fpv4-sp-d16 -mfloat-abi=hard -O2``).
3. **Closed loop in MuJoCo through the compiled code**: ``scenarios/initial_tilt_15v.toml``
   (1 deg, 15 V, ideal sensor) with ``simulate(..., implementation=CompiledController(...))``;
   the outcome, and the largest |theta| difference from the Python controller's run.
4. **The float32 question**: for each paper controller and each realisation of
   :mod:`sbtwb_sim.export.precision` (cascade state space, Schur state space, sections, direct
   polynomial), the poles of the float32-rounded coefficients (largest radius, largest shift),
   the frequency-response error of the rounding, and a 1 s replay in float32 against float64.

The machine (``lscpu``) and its load (``/proc/loadavg``) at the start and the end are printed.
Progress on stderr, tables (markdown) on stdout.
"""

from __future__ import annotations

import argparse
import json
import re
import shutil
import subprocess
import sys
import tempfile
from dataclasses import replace
from pathlib import Path

import numpy as np

from sbtwb_sim import controllers
from sbtwb_sim.discrete import LoopController
from sbtwb_sim.export import CompiledController, c_source, realize
from sbtwb_sim.export.precision import (
    REALIZATIONS,
    matched_pole_shift,
    replay,
    response_error,
    rounded_poles,
)
from sbtwb_sim.loop import simulate
from sbtwb_sim.paths import controllers_dir
from sbtwb_sim.sim.scenario import load_scenario

RATE_HZ = 1000.0
PAPER = ("paper_r15", "paper_dpp5", "paper_dpp4")
FORMS = ("ss", "sos")
PRECISIONS = ("float32", "float64")
ARM_FLAGS = ("-mcpu=cortex-m4", "-mthumb", "-mfpu=fpv4-sp-d16", "-mfloat-abi=hard", "-O2")

HARNESS = r"""
#define _POSIX_C_SOURCE 199309L
#include <stdio.h>
#include <stdlib.h>
#include <time.h>
#include "{ident}.h"

typedef {ident}_real real;
real baseline_step({ident}_state *s, const real *m);

static double now_ns(void)
{{
    struct timespec t;
    clock_gettime(CLOCK_MONOTONIC, &t);
    return (double) t.tv_sec * 1e9 + (double) t.tv_nsec;
}}

static int cmp(const void *a, const void *b)
{{
    double x = *(const double *) a, y = *(const double *) b;
    return (x > y) - (x < y);
}}

int main(int argc, char **argv)
{{
    FILE *f = fopen(argv[1], "rb");
    long batches = atol(argv[2]), batch = atol(argv[3]), n, i, b, k = 0;
    double *raw, *t_step, *t_base, sink = 0.0;
    real *sig;
    {ident}_state s;
    fseek(f, 0, SEEK_END);
    n = ftell(f) / (long) sizeof(double);
    fseek(f, 0, SEEK_SET);
    raw = malloc((size_t) n * sizeof(double));
    sig = malloc((size_t) n * sizeof(real) * {n_inputs});
    if (fread(raw, sizeof(double), (size_t) n, f) != (size_t) n) return 1;
    fclose(f);
    for (i = 0; i < n * {n_inputs}; ++i) sig[i] = (real) raw[i % n];
    t_step = malloc((size_t) batches * sizeof(double));
    t_base = malloc((size_t) batches * sizeof(double));
    {ident}_reset(&s);
    for (i = 0; i < n; ++i) sink += {ident}_step(&s, &sig[i * {n_inputs}]); /* warm up */
    {ident}_reset(&s);
    for (b = 0; b < batches; ++b) {{
        double t0 = now_ns(), t1, t2;
        for (i = 0; i < batch; ++i) {{
            sink += {ident}_step(&s, &sig[k * {n_inputs}]);
            if (++k == n) {{ k = 0; {ident}_reset(&s); }}
        }}
        t1 = now_ns();
        for (i = 0; i < batch; ++i) {{
            sink += baseline_step(&s, &sig[k * {n_inputs}]);
            if (++k == n) k = 0;
        }}
        t2 = now_ns();
        t_step[b] = (t1 - t0) / (double) batch;
        t_base[b] = (t2 - t1) / (double) batch;
    }}
    qsort(t_step, (size_t) batches, sizeof(double), cmp);
    qsort(t_base, (size_t) batches, sizeof(double), cmp);
    printf("%.4f %.4f %g\n", t_step[batches / 2], t_base[batches / 2], sink);
    return 0;
}}
"""

BASELINE = r"""
#include "{ident}.h"
{ident}_real baseline_step({ident}_state *s, const {ident}_real *m)
{{
    (void) s;
    return m[0];
}}
"""


M4_LINK = """\
MEMORY
{
  FLASH (rx) : ORIGIN = 0x00000000, LENGTH = 4M
  RAM (rwx) : ORIGIN = 0x20000000, LENGTH = 4M
}
SECTIONS
{
  .text : { KEEP(*(.vectors)) *(.text*) *(.rodata*) } > FLASH
  .data : { *(.data*) } > FLASH
  .bss (NOLOAD) : { *(.bss*) *(COMMON) } > RAM
  _estack = ORIGIN(RAM) + LENGTH(RAM);
}
"""

# Bare-metal harness for QEMU's mps2-an386 (Cortex-M4 with FPU). Under -icount shift=0 every
# instruction advances the virtual clock by 1 ns; SysTick (processor clock) is read before and
# after N calls. A spin loop of 2e6 instructions calibrates instructions per tick.
M4_HARNESS = r"""
#include "{ident}.h"
typedef {ident}_real real;
#define SYST_CSR (*(volatile unsigned *) 0xE000E010)
#define SYST_RVR (*(volatile unsigned *) 0xE000E014)
#define SYST_CVR (*(volatile unsigned *) 0xE000E018)
#define CPACR (*(volatile unsigned *) 0xE000ED88)
#define N {n}
extern unsigned _estack;
void reset_handler(void);
__attribute__((section(".vectors"), used)) static const void *vectors[2] = {{
    &_estack, (void *) reset_handler}};
static const real sig[N] = {{{signal}}};
static int sh_call(int op, const void *arg)
{{
    register int r0 __asm__("r0") = op;
    register const void *r1 __asm__("r1") = arg;
    __asm__ volatile("bkpt 0xab" : "+r"(r0) : "r"(r1) : "memory");
    return r0;
}}
static void put_uint(const char *label, unsigned v)
{{
    char buf[12];
    int i = 11;
    buf[i] = 0;
    do {{ buf[--i] = (char) ('0' + v % 10); v /= 10; }} while (v);
    sh_call(4, label);
    sh_call(4, &buf[i]);
    sh_call(4, "\n");
}}
__attribute__((noinline)) static void spin(unsigned n)
{{
    __asm__ volatile("1: subs %0, %0, #1\n bne 1b" : "+r"(n));
}}
void reset_handler(void)
{{
    {ident}_state s;
    volatile real sink = 0;
    unsigned t0, t1, i;
    CPACR |= 0xFu << 20;
    __asm__ volatile("dsb\n isb");
    SYST_RVR = 0xFFFFFF;
    SYST_CVR = 0;
    SYST_CSR = 5;
    t0 = SYST_CVR; spin(1000000); t1 = SYST_CVR;
    put_uint("cal ", (t0 - t1) & 0xFFFFFF);
    {ident}_reset(&s);
    t0 = SYST_CVR;
    for (i = 0; i < N; ++i) sink += {ident}_step(&s, &sig[i]);
    t1 = SYST_CVR;
    put_uint("step ", (t0 - t1) & 0xFFFFFF);
    t0 = SYST_CVR;
    for (i = 0; i < N; ++i) sink += sig[i];
    t1 = SYST_CVR;
    put_uint("base ", (t0 - t1) & 0xFFFFFF);
    sh_call(0x18, (const void *) 0x20026);
    for (;;) {{}}
}}
"""


def m4_instructions(c_path: Path, e: np.ndarray, precision: str, n: int = 2000) -> float | None:
    """Instructions per IDENT_step on a Cortex-M4F under QEMU (-icount), net of the loop.

    A lower bound of the cycle count (the Cortex-M4 issues at most one instruction per cycle);
    QEMU models no cycle timing. None when the toolchain or QEMU is missing or the run fails.
    """
    gcc, qemu = shutil.which("arm-none-eabi-gcc"), shutil.which("qemu-system-arm")
    if gcc is None or qemu is None:
        return None
    if _m4_inputs(c_path) != 1:
        return None
    folder = c_path.parent
    suffix = "f" if precision == "float32" else ""
    values = ", ".join(f"{float(v)!r}{suffix}" for v in e[:n])
    (folder / "m4.ld").write_text(M4_LINK)
    (folder / "m4main.c").write_text(M4_HARNESS.format(ident=c_path.stem, n=n, signal=values))
    elf = folder / "m4.elf"
    build = subprocess.run(
        [
            gcc,
            "-std=c99",
            *ARM_FLAGS,
            "-ffreestanding",
            "-nostdlib",
            "-T",
            str(folder / "m4.ld"),
            f"-I{folder}",
            "-o",
            str(elf),
            str(folder / "m4main.c"),
            str(c_path),
            "-lgcc",
        ],
        capture_output=True,
        text=True,
        check=False,
    )
    if build.returncode != 0:
        _log(f"  M4 build failed: {build.stderr.strip().splitlines()[:1]}")
        return None
    try:
        run = subprocess.run(
            [
                qemu,
                "-M",
                "mps2-an386",
                "-cpu",
                "cortex-m4",
                "-nographic",
                "-monitor",
                "none",
                "-serial",
                "none",
                "-semihosting",
                "-icount",
                "shift=0",
                "-kernel",
                str(elf),
            ],
            capture_output=True,
            text=True,
            check=False,
            timeout=120,
        )
    except subprocess.TimeoutExpired:
        return None
    text = run.stdout + run.stderr  # semihosting writes to stderr
    got = dict(line.split() for line in text.splitlines() if len(line.split()) == 2)
    if not {"cal", "step", "base"} <= set(got):
        return None
    per_tick = 2e6 / int(got["cal"])  # the spin loop: 1e6 x (subs, bne)
    return (int(got["step"]) - int(got["base"])) * per_tick / n


def _m4_inputs(c_path: Path) -> int:
    text = c_path.with_suffix(".h").read_text()
    match = re.search(rf"#define {re.escape(c_path.stem)}_N_INPUTS (\d+)", text)
    return int(match.group(1)) if match else 0


def _log(msg: str) -> None:
    print(msg, file=sys.stderr, flush=True)


def machine() -> dict[str, str]:
    """Model name, CPUs and hypervisor from ``lscpu``; the load average."""
    info: dict[str, str] = {}
    try:
        out = subprocess.run(["lscpu"], capture_output=True, text=True, check=False).stdout
    except OSError:
        out = ""
    for line in out.splitlines():
        key, _, value = line.partition(":")
        if key.strip() in ("Model name", "CPU(s)", "Hypervisor vendor", "Architecture"):
            info[key.strip()] = value.strip()
    info["loadavg"] = Path("/proc/loadavg").read_text().strip()
    cc = subprocess.run(["gcc", "--version"], capture_output=True, text=True, check=False)
    info["gcc"] = cc.stdout.splitlines()[0] if cc.stdout else "?"
    return info


def recorded_error() -> np.ndarray:
    """10 s of e = -theta (true tilt) from the IMU scenario with DPP4 (as the tests use)."""
    scenario = load_scenario("sensor_noise")
    run = simulate(
        replace(scenario.config, duration_s=10.0),
        controllers.load("paper_dpp4"),
        name="dpp4",
        params=scenario.params,
    )
    return -run.tilt_rad


def controller_names(extra: list[str] | None = None) -> list[str]:
    """The paper's three, every designed controller shipped in controllers/, then ``extra``."""
    designed = sorted(p.stem for p in controllers_dir().glob("designed_*.toml"))
    return [*PAPER, *designed, *(extra or [])]


def export(tmp: Path, name: str, form: str, precision: str) -> Path | None:
    """Export into tmp/<name>_<form>_<precision>/; None when the form does not apply."""
    try:
        spec = controllers.load_spec(name)
        r = realize(spec.system, RATE_HZ, form)
    except Exception as exc:  # a multi-input controller has no sos form
        _log(f"  {name} {form}: not exported ({exc})")
        return None
    name = spec.name
    src = c_source(r, name, precision=precision)
    out = tmp / f"{name}_{form}_{precision}"
    out.mkdir(parents=True, exist_ok=True)
    (out / f"{src.ident}.h").write_text(src.header, encoding="utf-8")
    (out / f"{src.ident}.c").write_text(src.source, encoding="utf-8")
    return out / f"{src.ident}.c"


def sections(tool: str, obj: Path) -> dict[str, int]:
    """Section sizes of an object file from ``size -A``."""
    out = subprocess.run([tool, "-A", str(obj)], capture_output=True, text=True, check=True).stdout
    sizes: dict[str, int] = {}
    for line in out.splitlines():
        parts = line.split()
        if len(parts) >= 2 and parts[0].startswith(".") and parts[1].isdigit():
            sizes[parts[0]] = int(parts[1])
    return sizes


def footprint(c_path: Path, cc: str, size_tool: str, flags: tuple[str, ...]) -> dict[str, int]:
    """Flash (code, coefficients) and static RAM of IDENT.o."""
    obj = c_path.with_suffix(f".{Path(cc).name}.o")
    subprocess.run([cc, "-std=c99", *flags, "-c", str(c_path), "-o", str(obj)], check=True)
    s = sections(size_tool, obj)
    code = s.get(".text", 0)
    coef = sum(v for k, v in s.items() if k.startswith(".rodata"))
    data = s.get(".data", 0)
    bss = s.get(".bss", 0)
    return {"text": code, "rodata": coef, "data": data, "bss": bss, "flash": code + coef + data}


def build_harness(c_path: Path, n_inputs: int) -> Path:
    ident = c_path.stem
    folder = c_path.parent
    (folder / "harness.c").write_text(HARNESS.format(ident=ident, n_inputs=n_inputs))
    (folder / "baseline.c").write_text(BASELINE.format(ident=ident))
    exe = folder / "harness"
    subprocess.run(
        [
            "gcc",
            "-std=c99",
            "-O2",
            f"-I{folder}",
            "-o",
            str(exe),
            str(folder / "harness.c"),
            str(c_path),
            str(folder / "baseline.c"),
            "-lm",
        ],
        check=True,
    )
    return exe


def time_harness(exe: Path, signal: Path, batches: int, batch: int) -> tuple[float, float]:
    out = subprocess.run(
        ["nice", "-n", "10", str(exe), str(signal), str(batches), str(batch)],
        capture_output=True,
        text=True,
        check=True,
    ).stdout.split()
    return float(out[0]), float(out[1])


def closed_loop(c_path: Path | None, name: str) -> dict[str, object]:
    """initial_tilt_15v through the compiled controller (or the Python one when c_path is None)."""
    scenario = load_scenario("initial_tilt_15v")
    if c_path is None:
        run = simulate(scenario.config, controllers.load(name), name=name, params=scenario.params)
    else:
        impl = CompiledController(c_path)
        run = simulate(
            scenario.config, None, name=name, params=scenario.params, implementation=impl
        )
    return {"outcome": run.outcome, "tilt_rad": run.tilt_rad, "max_tilt_deg": run.max_abs_tilt_deg}


def replay_deviation(c_path: Path, name: str, e: np.ndarray) -> dict[str, float]:
    """The compiled controller on the recorded error against the loop's float64 controller.

    ``clamped_v``: max |u_C - u_Python| [V] over 10 s at +-15 V with conditioning (the
    open-loop replay saturates most of the time); ``unclamped_rel_1s``: the first second without
    bounds, relative to the running maximum of |u_Python|.
    """
    comp = CompiledController(c_path)
    dc = realize(controllers.load(name), RATE_HZ).discrete
    loop = LoopController(dc, "conditioning")
    loop.reset()
    ref = np.array([loop.step((x,), -15.0, 15.0)[1] for x in e.tolist()])
    got, _ = comp.run(e, -15.0, 15.0)
    e1 = e[:1001]
    loop.reset()
    ref1 = np.array([loop.step((x,), -np.inf, np.inf)[0] for x in e1.tolist()])
    got1, _ = comp.run(e1)
    scale = np.maximum.accumulate(np.abs(ref1))
    return {
        "clamped_v": float(np.max(np.abs(got - ref))),
        "unclamped_rel_1s": float(np.max(np.abs(got1 - ref1) / scale)),
    }


def float32_question(e: np.ndarray) -> list[dict[str, object]]:
    """Item 4: every realisation of every paper controller, rounded to float32 (and float64)."""
    rows = []
    e1 = e[:1001]
    for name in (*PAPER, "paper_dpp3"):
        dc = realize(controllers.load(name), RATE_HZ).discrete
        exact = np.linalg.eigvals(dc.A)
        ref = replay("cascade", dc, e1, np.float64)
        scale = np.maximum.accumulate(np.abs(ref))
        for kind in REALIZATIONS:
            row: dict[str, object] = {"controller": name, "realization": kind}
            for label, dtype in (("f64", np.float64), ("f32", np.float32)):
                p = rounded_poles(kind, dc, dtype)
                row[f"max_radius_{label}"] = float(np.max(np.abs(p)))
                row[f"n_unstable_{label}"] = int(np.sum(np.abs(p) > 1 + 1e-9))
                row[f"pole_shift_{label}"] = matched_pole_shift(p, exact)
                # the double pole at s = 0 is z = 1: how far outside the unit circle it moves
                near_one = p[np.abs(p - 1.0) < 1e-3]
                row[f"z1_radius_minus_1_{label}"] = (
                    float(np.max(np.abs(near_one)) - 1.0) if near_one.size else None
                )
                row[f"response_error_{label}"] = response_error(kind, dc, dtype)
                y = replay(kind, dc, e1, dtype)
                dev = np.abs(y - ref) / scale
                row[f"replay_dev_{label}"] = float(np.max(dev)) if np.all(np.isfinite(y)) else None
            row["n_unstable_exact"] = int(np.sum(np.abs(exact) > 1 + 1e-9))
            rows.append(row)
    return rows


def _fmt(x: object, spec: str = ".3g") -> str:
    if x is None:
        return "overflow"
    if isinstance(x, float):
        return format(x, spec)
    return str(x)


def _z1(x: object) -> str:
    return "lost (no pole within 1e-3 of z = 1)" if x is None else f"{x:.1e}"


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--batches", type=int, default=400)
    parser.add_argument("--batch", type=int, default=1000)
    parser.add_argument("--rounds", type=int, default=3)
    parser.add_argument("--json", action="store_true", help="print JSON instead of tables")
    parser.add_argument("--json-out", metavar="PATH", help="also write the JSON to PATH")
    parser.add_argument(
        "--extra", action="append", metavar="CONTROLLER", help="another controller (name or path)"
    )
    parser.add_argument("--skip-loop", action="store_true", help="leave out the MuJoCo runs")
    args = parser.parse_args()
    if shutil.which("gcc") is None:
        print("no gcc on this machine: nothing to measure", file=sys.stderr)
        return 1
    arm = shutil.which("arm-none-eabi-gcc")
    arm_size = shutil.which("arm-none-eabi-size")
    info_start = machine()
    _log(f"machine: {info_start}")
    _log("recording the error signal (10 s, IMU, DPP4) ...")
    e = recorded_error()
    rows: list[dict[str, object]] = []
    with tempfile.TemporaryDirectory(prefix="bench_export_") as tmp_name:
        tmp = Path(tmp_name)
        signal = tmp / "signal.f64"
        signal.write_bytes(np.ascontiguousarray(e, dtype="<f8").tobytes())
        jobs = []
        comp_inputs: list[int] = []
        for name in controller_names(args.extra):
            for form in FORMS:
                for precision in PRECISIONS:
                    c_path = export(tmp, name, form, precision)
                    if c_path is None:
                        continue
                    comp = CompiledController(c_path)
                    row: dict[str, object] = {
                        "controller": controllers.load_spec(name).name,
                        "ref": name,
                        "form": form,
                        "precision": precision,
                        "order": int(controllers.load(name).nstates),
                        "state_bytes": comp.n_state_bytes,
                        "x86": footprint(c_path, "gcc", "size", ("-O2",)),
                    }
                    if arm and arm_size:
                        row["arm"] = footprint(c_path, arm, arm_size, ARM_FLAGS)
                        row["m4_instructions"] = m4_instructions(c_path, e, precision)
                    jobs.append((row, build_harness(c_path, comp.n_inputs), c_path))
                    comp_inputs.append(comp.n_inputs)
                    rows.append(row)
        _log(f"timing {len(jobs)} builds, {args.rounds} interleaved rounds ...")
        samples: dict[int, list[tuple[float, float]]] = {i: [] for i in range(len(jobs))}
        for rnd in range(args.rounds):
            for i, (_, exe, _) in enumerate(jobs):
                samples[i].append(time_harness(exe, signal, args.batches, args.batch))
            _log(f"  round {rnd + 1}/{args.rounds} done")
        for i, (row, _, c_path) in enumerate(jobs):
            step = float(np.median([s[0] for s in samples[i]]))
            base = float(np.median([s[1] for s in samples[i]]))
            row.update(ns_per_update=step, ns_baseline=base, ns_net=step - base)
            if comp_inputs[i] == 1:
                row["replay"] = replay_deviation(c_path, str(row["ref"]), e)
            if not args.skip_loop:
                _log(f"  closed loop: {row['controller']} {row['form']} {row['precision']}")
                got = closed_loop(c_path, str(row["ref"]))
                py = closed_loop(None, str(row["ref"]))
                n = min(len(got["tilt_rad"]), len(py["tilt_rad"]))  # type: ignore[arg-type]
                diff = np.abs(got["tilt_rad"][:n] - py["tilt_rad"][:n])  # type: ignore[index]
                row.update(
                    outcome=got["outcome"],
                    python_outcome=py["outcome"],
                    max_tilt_deg=got["max_tilt_deg"],
                    max_theta_diff_rad=float(np.max(diff)),
                )
    question = float32_question(e)
    info_end = machine()
    doc = {"machine_start": info_start, "machine_end": info_end, "rows": rows, "float32": question}
    if args.json_out:
        Path(args.json_out).write_text(json.dumps(doc, indent=2, default=float))
    if args.json:
        print(json.dumps(doc, indent=2, default=float))
        return 0
    print(
        f"machine: {info_start.get('Model name')} ({info_start.get('CPU(s)')} CPUs, "
        f"{info_start.get('Hypervisor vendor', 'bare metal')}), {info_start['gcc']}; "
        f"load average at start {info_start['loadavg']}, at end {info_end['loadavg']}"
    )
    print()
    head = (
        "controller | form | precision | ns/update | net ns | x86 flash (code+coef) B | "
        "RAM B | M4F flash (code+coef) B | M4F instructions/update | "
        "closed loop 1 deg 15 V | max dtheta vs Python rad"
    )
    print("| " + head + " |")
    print("|" + "---|" * len(head.split("|")))
    for r in rows:
        x = r["x86"]
        a = r.get("arm")
        arm_text = f"{a['flash']} ({a['text']}+{a['rodata']})" if a else "-"  # type: ignore[index]
        ram = int(r["state_bytes"]) + x["data"] + x["bss"]  # type: ignore[index,operator]
        print(
            f"| {r['controller']} | {r['form']} | {r['precision']} | {r['ns_per_update']:.1f} | "
            f"{r['ns_net']:.1f} | {x['flash']} ({x['text']}+{x['rodata']}) | {ram} | "  # type: ignore[index]
            f"{arm_text} | {_fmt(r.get('m4_instructions'), '.0f')} | "
            f"{r.get('outcome', '-')} (Python: {r.get('python_outcome', '-')}) | "
            f"{_fmt(r.get('max_theta_diff_rad'))} |"
        )
    print()
    print(
        "| controller | form | precision | replay 10 s at +-15 V: max abs(u - u_Python) V | "
        "replay 1 s unclamped: max rel. dev |"
    )
    print("|---|---|---|---|---|")
    for r in rows:
        if "replay" not in r:
            continue
        rp = r["replay"]
        print(
            f"| {r['controller']} | {r['form']} | {r['precision']} | "  # type: ignore[index]
            f"{rp['clamped_v']:.3g} | {rp['unclamped_rel_1s']:.3g} |"
        )  # type: ignore[index]
    print()
    print("R15 / DPP4 ratios (same form and precision):")
    for form in FORMS:
        for precision in PRECISIONS:
            pick = {
                r["controller"]: r
                for r in rows
                if r["form"] == form and r["precision"] == precision
            }
            if "paper_r15" in pick and "paper_dpp4" in pick:
                r15, d4 = pick["paper_r15"], pick["paper_dpp4"]
                parts = [
                    f"ns/update {r15['ns_per_update'] / d4['ns_per_update']:.2f}",  # type: ignore[operator]
                    f"net ns {r15['ns_net'] / d4['ns_net']:.2f}",  # type: ignore[operator]
                    f"x86 flash {r15['x86']['flash'] / d4['x86']['flash']:.2f}",  # type: ignore[index]
                    f"state RAM {r15['state_bytes'] / d4['state_bytes']:.2f}",  # type: ignore[operator]
                ]
                if "arm" in r15:
                    parts.append(f"M4F flash {r15['arm']['flash'] / d4['arm']['flash']:.2f}")  # type: ignore[index]
                if r15.get("m4_instructions") and d4.get("m4_instructions"):
                    ratio = r15["m4_instructions"] / d4["m4_instructions"]  # type: ignore[operator]
                    parts.append(f"M4F instructions {ratio:.2f}")
                print(f"- {form} {precision}: " + ", ".join(parts))
    print()
    print(
        "| controller | realisation | max pole radius f64 / f32 | double pole at z = 1: max "
        "radius - 1, f64 / f32 | poles outside 1 + 1e-9, exact / f64 / f32 | pole shift f32 | "
        "response error f64 / f32 | 1 s replay dev f64 / f32 |"
    )
    print("|---|---|---|---|---|---|---|---|")
    for q in question:
        print(
            f"| {q['controller']} | {q['realization']} | {q['max_radius_f64']:.7f} / "
            f"{q['max_radius_f32']:.7f} | {_z1(q['z1_radius_minus_1_f64'])} / "
            f"{_z1(q['z1_radius_minus_1_f32'])} | "
            f"{q['n_unstable_exact']} / {q['n_unstable_f64']} / "
            f"{q['n_unstable_f32']} | {_fmt(q['pole_shift_f32'], '.2e')} | "
            f"{_fmt(q['response_error_f64'], '.2e')} / {_fmt(q['response_error_f32'], '.2e')} | "
            f"{_fmt(q['replay_dev_f64'], '.2e')} / {_fmt(q['replay_dev_f32'], '.2e')} |"
        )
    return 0


if __name__ == "__main__":
    sys.exit(main())
