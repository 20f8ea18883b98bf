"""Real toolchains for the generated C: host gcc, arm-none-eabi-gcc for the Cortex-M3, qemu.

Every function raises :class:`ToolMissing` (with the tool's name) when the
program it needs is not on PATH, so tests can skip with a clear reason, and
:class:`ToolError` with the tool's stderr when a build or run fails.
"""
from __future__ import annotations

import os
import re
import shutil
import subprocess
from dataclasses import dataclass

import numpy as np

from .ctemplates import fill, fragment

HOST_FLAGS = ("-std=c99", "-Wall", "-Wextra", "-Wpedantic", "-Wconversion", "-Werror")
SANITIZE_FLAGS = ("-fsanitize=undefined,address", "-fno-sanitize-recover=all", "-fno-omit-frame-pointer")
M3_FLAGS = ("-mcpu=cortex-m3", "-mthumb", "-Os", "-std=c99", "-Wall", "-Wextra", "-Wpedantic",
            "-Wconversion", "-Werror", "-ffunction-sections", "-fdata-sections")
QEMU_BASE = ("-M", "mps2-an385", "-cpu", "cortex-m3", "-nographic", "-monitor", "none", "-serial", "none")


class ToolMissing(RuntimeError):
    """A program needed here is not installed."""


class ToolError(RuntimeError):
    """A compiler, linker or emulator run failed."""


def need(tool: str) -> str:
    path = shutil.which(tool)
    if not path:
        raise ToolMissing(f"{tool} not found on PATH (Debian: gcc, gcc-arm-none-eabi, libnewlib-arm-none-eabi, "
                          f"qemu-system-arm)")
    return path


def _run(cmd, timeout=120, **kw) -> subprocess.CompletedProcess:
    try:
        p = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout, **kw)
    except subprocess.TimeoutExpired:
        raise ToolError(f"{os.path.basename(cmd[0])} timed out after {timeout} s") from None
    if p.returncode != 0:
        raise ToolError(f"{' '.join(map(str, cmd[:1]))} failed (exit {p.returncode}):\n{p.stderr[-4000:]}"
                        f"{p.stdout[-2000:]}")
    return p


# ------------------------------------------------------------------------------------ host

def host_build(src_dir: str, name: str, sanitize: bool = False, opt: str = "-O2", out: str | None = None,
               double: bool = True) -> str:
    """Compile ``NAME.c`` + ``NAME_test.c`` with the strict flags; returns the executable's path.

    ``double`` defines ``NAME_WITH_DOUBLE`` (the double entry, for the host checks).
    """
    cc = need("gcc")
    exe = out or os.path.join(src_dir, f"{name}_test" + ("_san" if sanitize else ""))
    cmd = [cc, *HOST_FLAGS, opt, *(SANITIZE_FLAGS if sanitize else ()),
           *((f"-D{name.upper()}_WITH_DOUBLE",) if double else ()), "-o", exe,
           os.path.join(src_dir, f"{name}.c"), os.path.join(src_dir, f"{name}_test.c")]
    _run(cmd)
    return exe


def host_run_golden(exe: str) -> str:
    return _run([exe], timeout=60).stdout


def host_lookup(exe: str, x_raw) -> tuple[np.ndarray, np.ndarray, str]:
    """Run the host test program on inputs (M, 3); returns codes, status and its stderr."""
    x = np.asarray(x_raw, dtype=np.int64)
    text = "\n".join(f"{a} {b} {c}" for a, b, c in x.tolist()) + "\n"
    env = dict(os.environ, ASAN_OPTIONS="detect_leaks=1:abort_on_error=0", UBSAN_OPTIONS="print_stacktrace=1")
    p = subprocess.run([exe, "--stdin"], input=text, capture_output=True, text=True, timeout=120, env=env)
    if p.returncode != 0:
        raise ToolError(f"{exe} --stdin failed (exit {p.returncode}): {p.stderr[-2000:]}")
    vals = np.array(p.stdout.split(), dtype=np.int64).reshape(-1, 4)
    return vals[:, :3], vals[:, 3].astype(np.uint8), p.stderr


def _float_text(v) -> str:
    v = float(v)
    return "nan" if v != v else ("inf" if v == float("inf") else ("-inf" if v == -float("inf") else v.hex()))


def host_lookup_units(exe: str, unit: str, x) -> tuple[np.ndarray, np.ndarray]:
    """The host test program's entry in physical units on targets ``x`` (M, 3).

    ``unit``: 'um' (int32 µm in, µrad out, int64), 'f' (float32 metres in, float32 radians
    out) or 'd' (float64; the program must be built with ``double=True``).
    """
    if unit == "um":
        text = "\n".join(f"{a} {b} {c}" for a, b, c in np.asarray(x, dtype=np.int64).tolist())
    else:
        dt = np.float32 if unit == "f" else np.float64
        text = "\n".join(" ".join(_float_text(v) for v in row) for row in np.asarray(x, dtype=dt).tolist())
    p = subprocess.run([exe, f"--stdin-{unit}"], input=text + "\n", capture_output=True, text=True, timeout=120)
    if p.returncode != 0:
        raise ToolError(f"{exe} --stdin-{unit} failed (exit {p.returncode}): {p.stderr[-2000:]}")
    vals = np.array(p.stdout.split(), dtype=np.uint64).reshape(-1, 4) if unit != "um" else \
        np.array(p.stdout.split(), dtype=np.int64).reshape(-1, 4)
    st = vals[:, 3].astype(np.uint8)
    if unit == "um":
        return vals[:, :3], st
    bits = vals[:, :3]
    if unit == "f":
        return bits.astype(np.uint32).view(np.float32), st
    return bits.view(np.float64), st


# ------------------------------------------------------------------------------ Cortex-M3

@dataclass
class ObjectReport:
    """What the cross-compiled ``NAME.o`` contains."""

    path: str
    sections: dict          # section name -> bytes (summed over .text.* / .rodata.* pieces)
    symbols: dict           # symbol -> size (bytes), from nm --size
    undefined: list         # undefined symbols (helper calls the object needs)

    @property
    def text(self) -> int:
        return sum(v for k, v in self.sections.items() if k == ".text" or k.startswith(".text."))

    @property
    def rodata(self) -> int:
        return sum(v for k, v in self.sections.items() if k == ".rodata" or k.startswith(".rodata."))

    @property
    def float_helpers(self) -> list:
        return [s for s in self.undefined if s.startswith(("__aeabi_f", "__aeabi_d", "__aeabi_l2f",
                                                            "__aeabi_l2d", "__aeabi_ul2", "__aeabi_i2f",
                                                            "__aeabi_ui2f", "__aeabi_i2d", "__aeabi_ui2d"))]

    @property
    def double_helpers(self) -> list:
        return [s for s in self.undefined if s.startswith("__aeabi_d") or s.endswith("2d")]

    def function_text(self, prefix: str) -> int:
        """Bytes of the functions whose names start with ``prefix`` (nm --size, code symbols)."""
        return sum(v for k, v in self.symbols.items() if k.startswith(prefix))


TARGETS = {
    "cortex-m0": ("-mcpu=cortex-m0", "-mthumb", "-mfloat-abi=soft"),
    "cortex-m3": ("-mcpu=cortex-m3", "-mthumb", "-mfloat-abi=soft"),
    "cortex-m4": ("-mcpu=cortex-m4", "-mthumb", "-mfloat-abi=hard", "-mfpu=fpv4-sp-d16"),
}
"""Cores ``arm_object`` compiles for: M0 (ARMv6-M, no UMULL, no FPU), M3, M4F (single-precision FPU)."""


def m3_object(src_dir: str, name: str, extra_flags=()) -> ObjectReport:
    """Cross-compile ``NAME.c`` for the Cortex-M3 (-Os, Thumb) and report sections and symbols."""
    return arm_object(src_dir, name, "cortex-m3", extra_flags)


def arm_object(src_dir: str, name: str, target: str = "cortex-m3", extra_flags=()) -> ObjectReport:
    """Cross-compile ``NAME.c`` for ``target`` (a key of :data:`TARGETS`; -Os, Thumb) and report it."""
    if target not in TARGETS:
        raise ValueError(f"unknown target {target!r}; choose {', '.join(TARGETS)}")
    cc = need("arm-none-eabi-gcc")
    nm = need("arm-none-eabi-nm")
    size = need("arm-none-eabi-size")
    obj = os.path.join(src_dir, f"{name}.{target}.o")
    flags = [f for f in M3_FLAGS if not f.startswith("-mcpu")]
    _run([cc, *TARGETS[target], *flags, *extra_flags, "-c", "-o", obj, os.path.join(src_dir, f"{name}.c")])
    secs = {}
    for line in _run([size, "-A", obj]).stdout.splitlines():
        m = re.match(r"^(\.\S+)\s+(\d+)\s+\d+", line)
        if m:
            secs[m.group(1)] = secs.get(m.group(1), 0) + int(m.group(2))
    syms = {}
    for line in _run([nm, "--size", obj]).stdout.splitlines():
        parts = line.split()
        if len(parts) == 3:
            syms[parts[2]] = int(parts[0], 16)
    und = [ln.split()[-1] for ln in _run([nm, "-u", obj]).stdout.splitlines() if ln.strip()]
    return ObjectReport(obj, secs, syms, und)


def _write(path: str, text: str) -> str:
    with open(path, "w", encoding="utf-8") as fh:
        fh.write(text)
    return path


def m3_support(build_dir: str) -> tuple[str, str]:
    """Write the mps2-an385 start-up (vector table, semihosting) and linker script; returns their paths."""
    os.makedirs(build_dir, exist_ok=True)
    return (_write(os.path.join(build_dir, "m3_startup.c"), fill("m3_startup.c")),
            _write(os.path.join(build_dir, "m3.ld"), fill("m3.ld")))


_support = m3_support


def m3_link(build_dir: str, sources, out: str, flags=(), libs=("-lgcc",)) -> str:
    """Link a bare-metal mps2-an385 ELF from ``sources`` with the start-up and linker script."""
    cc = need("arm-none-eabi-gcc")
    startup, ld = _support(build_dir)
    cmd = [cc, "-mcpu=cortex-m3", "-mthumb", "-Os", "-std=c99", "-ffunction-sections", "-fdata-sections",
           *flags, "-nostartfiles", "-Wl,--gc-sections", "-T", ld, "-o", out, startup, *sources, *libs]
    _run(cmd)
    return out


def m3_golden_elf(src_dir: str, name: str, build_dir: str | None = None, double: bool = False,
                  main_template: str = "m3_golden_main.c.in") -> str:
    """ELF that runs every golden vector of the export in ``src_dir`` (``double``: also NAME_lookup_d's).

    ``main_template``: the driver's template (every kind's export: ``codegen.Export.GOLDEN_MAIN``).
    """
    build_dir = build_dir or os.path.join(src_dir, "m3d" if double else "m3")
    os.makedirs(build_dir, exist_ok=True)
    main = _write(os.path.join(build_dir, "golden_main.c"),
                  fill(main_template, name=name, NAME=name.upper(), put_long=fragment("m3_print.c.in")))
    return m3_link(build_dir, [os.path.join(src_dir, f"{name}.c"), main],
                   os.path.join(build_dir, f"{name}_golden.elf"),
                   flags=("-I", src_dir, "-nostdlib", *((f"-D{name.upper()}_WITH_DOUBLE",) if double else ())))


def qemu_run(elf: str, timeout: float = 60, extra=()) -> str:
    """Run ``elf`` on qemu-system-arm -M mps2-an385 with semihosting; returns its semihosting output.

    The semihosting console goes to a file next to the ELF (``ELF.out``), so
    qemu's own messages can never mix into the program's output.
    """
    qemu = need("qemu-system-arm")
    out = elf + ".out"
    if os.path.exists(out):
        os.unlink(out)
    cmd = [qemu, *QEMU_BASE, "-chardev", f"file,id=shout,path={out}",
           "-semihosting-config", "enable=on,target=native,chardev=shout", *extra, "-kernel", elf]
    try:
        p = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout)
    except subprocess.TimeoutExpired:
        raise ToolError(f"qemu timed out after {timeout} s on {elf}") from None
    text = open(out, encoding="utf-8", errors="replace").read() if os.path.exists(out) else ""
    if p.returncode != 0:
        raise ToolError(f"qemu exit {p.returncode} on {elf}: {p.stderr[-2000:]} {text[-2000:]}")
    return text


def parse_outputs(text: str) -> tuple[np.ndarray, np.ndarray]:
    rows = [ln.split() for ln in text.splitlines() if re.fullmatch(r"-?\d+ -?\d+ -?\d+ -?\d+", ln.strip())]
    a = np.array(rows, dtype=np.int64).reshape(-1, 4)
    return a[:, :3], a[:, 3].astype(np.uint8)


# ------------------------------------------------------------------ instruction counting

def symbol_address(elf: str, symbol: str) -> int:
    nm = need("arm-none-eabi-nm")
    for line in _run([nm, elf]).stdout.splitlines():
        parts = line.split()
        if len(parts) == 3 and parts[2] == symbol:
            return int(parts[0], 16) & ~1
    raise ToolError(f"{symbol} not in {elf}")


def count_instructions(elf: str, trace_path: str, timeout: float = 300) -> np.ndarray:
    """Instructions executed between each ``bench_begin`` call and the following ``bench_end``.

    qemu runs one instruction per translation block (``-singlestep``) with
    chaining off and logs every block it executes (``-d exec,nochain``); the
    count between the marker entries, less the first (empty) pair's count, is
    the cost of the measured call, including its argument set-up and return.
    Deterministic: the same ELF gives the same counts.
    """
    begin = symbol_address(elf, "bench_begin")
    end = symbol_address(elf, "bench_end")
    qemu_run(elf, timeout=timeout, extra=("-singlestep", "-d", "exec,nochain", "-D", trace_path))
    pat = re.compile(rb"^Trace \d+: 0x[0-9a-f]+ \[[0-9a-f]+/([0-9a-f]+)/")
    counts = []
    inside = False
    n = 0
    with open(trace_path, "rb") as fh:
        for line in fh:
            m = pat.match(line)
            if not m:
                continue
            pc = int(m.group(1), 16)
            if pc == begin:
                inside, n = True, 0
            elif pc == end and inside:
                counts.append(n)
                inside = False
            elif inside:
                n += 1
    if len(counts) < 2:
        raise ToolError(f"found {len(counts)} marker pairs in the trace of {elf}")
    c = np.array(counts, dtype=np.int64)
    return c[1:] - c[0]


# ---------------------------------------------------------------------- benchmark ELFs

def _inputs_header(path: str, raw=None, metres=None, real: str = "double") -> str:
    lines = ["#include <stdint.h>"]
    if raw is not None:
        raw = np.asarray(raw, dtype=np.int64)
        lines.append(f"#define BENCH_COUNT {len(raw)}u")
        lines.append(f"static const int32_t bench_in[{len(raw)}][3] = {{")
        lines += ["    {%d, %d, %d}," % tuple(r) for r in raw.tolist()]
        lines.append("};")
    if metres is not None:
        m = np.asarray(metres, dtype=np.float64)
        lines.append(f"#define BENCH_COUNT {len(m)}u")
        lines.append(f"static const {real} bench_m[{len(m)}][3] = {{")
        suffix = "f" if real == "float" else ""
        lines += ["    {%s}," % ", ".join(f"{float(v)!r}{suffix}" for v in r) for r in m.tolist()]
        lines.append("};")
    return _write(path, "\n".join(lines) + "\n")


def m3_bench_lookup_elf(src_dir: str, name: str, x_raw, build_dir: str) -> str:
    """ELF timing ``NAME_lookup`` on each input between the two markers."""
    os.makedirs(build_dir, exist_ok=True)
    _inputs_header(os.path.join(build_dir, "bench_inputs.h"), raw=x_raw)
    markers = _write(os.path.join(build_dir, "markers.c"), fill("m3_bench_markers.c"))
    main = _write(os.path.join(build_dir, "bench_main.c"), fill("m3_bench_lookup_main.c.in", name=name))
    return m3_link(build_dir, [os.path.join(src_dir, f"{name}.c"), markers, main],
                   os.path.join(build_dir, f"{name}_bench.elf"), flags=("-I", src_dir, "-I", build_dir, "-nostdlib"))


def m3_bench_float_elf(robot, config: str, x_metres, build_dir: str, single: bool = False) -> str:
    """ELF timing the closed-form IK in soft-float double (or float) on each point (newlib libm)."""
    from fixedpoint_som.robot import parse_config
    arm, elbow = parse_config(config)
    os.makedirs(build_dir, exist_ok=True)
    real = "float" if single else "double"
    _inputs_header(os.path.join(build_dir, "bench_inputs.h"), metres=x_metres, real=real)
    q = robot.qlim_array
    consts = {"D1": robot.d1, "A2": robot.a2, "D3": robot.d3, "A3": robot.a3, "D4": robot.d4,
              "Q00": q[0, 0], "Q01": q[0, 1], "Q10": q[1, 0], "Q11": q[1, 1], "Q20": q[2, 0], "Q21": q[2, 1]}
    text = fill("m3_float_ik.c.in", ARM=int(arm), ELBOW=int(elbow), **{k: repr(float(v)) for k, v in consts.items()})
    ik = _write(os.path.join(build_dir, "ik_float.c"), text)
    markers = _write(os.path.join(build_dir, "markers.c"), fill("m3_bench_markers.c"))
    main = _write(os.path.join(build_dir, "bench_float_main.c"),
                  fill("m3_bench_float_main.c.in", put_long=fragment("m3_print.c.in")))
    flags = ("-I", build_dir, f"-DREAL={real}", *(("-DUSE_FLOAT",) if single else ()), "-mfloat-abi=soft",
             "--specs=nano.specs", "--specs=nosys.specs")
    return m3_link(build_dir, [ik, markers, main], os.path.join(build_dir, f"ik_{real}_bench.elf"),
                   flags=flags, libs=("-lm", "-lc", "-lgcc"))
