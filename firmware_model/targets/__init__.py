"""The microcontrollers the generated C is built for, run on and counted on: one interface, one registry.

A :class:`Target` holds everything the tool needs to know about one core: its
cross-compiler and flags, its float ABI, the integer widths it computes in one
instruction, the linker script and start-up file of the emulated board, how the
image is placed in that board's memory, and the emulator command.  Every consumer
(the export's object and golden checks, the flash budget, the optimiser's
``--target``, the chip comparison, benchmarks, ``fpsom reproduce``) asks
:func:`get` for a target by name and calls its methods:

* :meth:`Target.object` -- cross-compile ``NAME.c`` and report sections and symbols;
* :meth:`Target.golden_elf` -- link the golden-vector program (``golden_main.c.in``);
* :meth:`Target.run` -- run an ELF in the emulator, returning its semihosting output;
  a nonzero exit, a trap or a timeout raises :class:`~firmware_model.toolchain.ToolError`;
* :meth:`Target.bench_lookup_elf` and :meth:`Target.count_instructions` -- the
  instructions executed by each ``NAME_lookup`` call, from qemu's execution trace
  (one instruction per translation block, every block logged), between two marker
  calls, less the cost of an empty marker pair.  Deterministic: same ELF, same counts.

The generated C is the same text for every target.  The registered targets live in
their own modules (:mod:`.cortex_m`: Cortex-M0, M3, M4F; :mod:`.rv32`: rv32imc); a new
target is one module that calls :func:`register` and one line in :data:`MODULES`.
"""
from __future__ import annotations

import importlib
import os
import re
import subprocess
from dataclasses import dataclass


from ..ctemplates import fill, fragment
from ..toolchain import ObjectReport, ToolError, ToolMissing, need, run_tool, write_text


@dataclass(frozen=True)
class Target:
    """One core, its toolchain and the emulated board the golden vectors and counts run on."""

    name: str                   # registry key, also the CLI choice: "cortex-m3"
    title: str                  # "Arm Cortex-M3 (ARMv7-M)"
    prefix: str                 # toolchain prefix: "arm-none-eabi-"
    cflags: tuple               # core and ABI flags, compile and link
    float_abi: str              # "soft" (no FPU) or "hard, single precision (fpv4-sp-d16)"
    hard_float: bool            # single-precision float in hardware: the float entry is native code
    native_int_bits: tuple      # integer widths of one-instruction add/multiply (loads of 8/16 bit too)
    divide: bool                # a hardware integer divide instruction
    mul64: bool                 # the full 32x32 -> 64-bit product in hardware (UMULL, MULHU)
    linker_script: str          # template of the linker script
    linker_values: dict         # its keys
    startup: str                # template of the start-up file (vectors, reset, semihost(); the rest of it,
                                # sh_exit and the freestanding helpers, is startup_common.c, shared)
    placement: str              # how the image is placed in the board's memory
    emulator: tuple             # argv of the emulator up to the semihosting options
    board: str                  # the emulated board, for reports
    libc_flags: tuple = ()      # link flags giving a libc + libm (the float closed-form benchmark)
    common_flags: tuple = ("-Os", "-std=c99", "-Wall", "-Wextra", "-Wpedantic", "-Wconversion", "-Werror",
                           "-ffunction-sections", "-fdata-sections")

    # ------------------------------------------------------------------ tools
    def tool(self, what: str) -> str:
        """Path of the toolchain program ``what`` (gcc, nm, size, objdump); ToolMissing if absent."""
        return need(self.prefix + what)

    def compiler_version(self) -> str:
        out = subprocess.run([self.tool("gcc"), "--version"], capture_output=True, text=True).stdout
        return out.splitlines()[0] if out else ""

    def available(self) -> str | None:
        """None when the compiler, binutils and emulator are installed, else what is missing."""
        try:
            for t in ("gcc", "nm", "size"):
                self.tool(t)
            need(self.emulator[0])
        except ToolMissing as exc:
            return str(exc)
        return None

    def no_float_flags(self, name: str) -> tuple:
        """Flags building ``NAME.c`` without its float entry where the core has no FPU."""
        return () if self.hard_float else (f"-D{name.upper()}_NO_FLOAT",)

    # ------------------------------------------------------------------ build
    def object(self, src_dir: str, name: str, extra_flags=()) -> ObjectReport:
        """Cross-compile ``NAME.c`` (-Os, strict warnings) and report its sections and symbols."""
        cc, nm, size = self.tool("gcc"), self.tool("nm"), self.tool("size")
        obj = os.path.join(src_dir, f"{name}.{self.name}.o")
        run_tool([cc, *self.cflags, *self.common_flags, *extra_flags, "-c", "-o", obj,
                  os.path.join(src_dir, f"{name}.c")])
        secs: dict = {}
        for line in run_tool([size, "-A", obj]).stdout.splitlines():
            m = re.match(r"^(\.\S+)\s+(\d+)\s+\d+", line)
            if m:
                secs[m.group(1)] = secs.get(m.group(1), 0) + int(m.group(2))
        syms = {}
        for line in run_tool([nm, "--size", obj]).stdout.splitlines():
            parts = line.split()
            if len(parts) == 3:
                syms[parts[2]] = int(parts[0], 16)
        und = [ln.split()[-1] for ln in run_tool([nm, "-u", obj]).stdout.splitlines() if ln.strip()]
        return ObjectReport(obj, secs, syms, und)

    @property
    def startup_file(self) -> str:
        """Name of the start-up file :meth:`support` writes (its template's, without ``.in``)."""
        return self.startup[:-3] if self.startup.endswith(".in") else self.startup

    @property
    def linker_file(self) -> str:
        """Name of the linker script :meth:`support` writes."""
        return self.linker_script[:-3] if self.linker_script.endswith(".in") else self.linker_script

    def support(self, build_dir: str) -> tuple[str, str]:
        """Write the start-up file (with the shared ``startup_common.c``) and the linker script into
        ``build_dir``; returns their paths."""
        os.makedirs(build_dir, exist_ok=True)
        return (write_text(os.path.join(build_dir, self.startup_file),
                           fill(self.startup, common=fragment("startup_common.c"))),
                write_text(os.path.join(build_dir, self.linker_file), fill(self.linker_script, **self.linker_values)))

    def link(self, build_dir: str, sources, out: str, flags=(), libs=("-lgcc",)) -> str:
        """Link a bare-metal ELF for the board from ``sources`` with the start-up and linker script."""
        cc = self.tool("gcc")
        startup, ld = self.support(build_dir)
        run_tool([cc, *self.cflags, "-Os", "-std=c99", "-ffunction-sections",
                  "-fdata-sections", *flags, "-nostartfiles", "-Wl,--gc-sections", "-T", ld, "-o", out,
                  startup, *sources, *libs])
        return out

    def golden_elf(self, src_dir: str, name: str, build_dir: str | None = None, double: bool = False,
                   main_template: str = "golden_main.c.in", float_entry: bool | None = None) -> str:
        """ELF running every golden vector of the export in ``src_dir`` and printing each answer.

        ``double``: also ``NAME_lookup_d``'s vectors; ``float_entry`` (default: always): the
        float entry's, in soft float on a core without FPU; ``main_template``: the driver
        (every kind's export: ``codegen.Export.GOLDEN_MAIN``).
        """
        build_dir = build_dir or os.path.join(src_dir, f"{self.name}{'-d' if double else ''}")
        os.makedirs(build_dir, exist_ok=True)
        main = write_text(os.path.join(build_dir, "golden_main.c"),
                          fill(main_template, name=name, NAME=name.upper(), put_long=fragment("print_long.c.in")))
        flags = ["-I", src_dir, "-nostdlib"]
        if double:
            flags.append(f"-D{name.upper()}_WITH_DOUBLE")
        if float_entry is False:
            flags.append(f"-D{name.upper()}_NO_FLOAT")
        return self.link(build_dir, [os.path.join(src_dir, f"{name}.c"), main],
                         os.path.join(build_dir, f"{name}_golden.elf"), flags=flags)

    def bench_lookup_elf(self, src_dir: str, name: str, x_raw, build_dir: str) -> str:
        """ELF calling ``NAME_lookup`` on each raw input between the two markers (no float entry
        on a core without FPU: it is not what is timed)."""
        os.makedirs(build_dir, exist_ok=True)
        bench_inputs_header(os.path.join(build_dir, "bench_inputs.h"), raw=x_raw)
        markers = write_text(os.path.join(build_dir, "markers.c"), fill("bench_markers.c"))
        main = write_text(os.path.join(build_dir, "bench_main.c"), fill("bench_lookup_main.c.in", name=name))
        return self.link(build_dir, [os.path.join(src_dir, f"{name}.c"), markers, main],
                         os.path.join(build_dir, f"{name}_bench.elf"),
                         flags=("-I", src_dir, "-I", build_dir, "-nostdlib", *self.no_float_flags(name)))

    def bench_float_elf(self, robot, config: str, x_metres, build_dir: str, single: bool = False) -> str:
        """ELF timing the closed-form IK in double (or float) on each point, with the target's libm
        (in software on a core without FPU; float in hardware on an FPU core)."""
        from fixedpoint_som.robot import parse_config
        arm, elbow = parse_config(config)
        os.makedirs(build_dir, exist_ok=True)
        real = "float" if single else "double"
        bench_inputs_header(os.path.join(build_dir, "bench_inputs.h"), metres=x_metres, real=real)
        q = robot.qlim_array
        consts = {"D1": robot.d1, "A2": robot.a2, "D3": robot.d3, "A3": robot.a3, "D4": robot.d4,
                  "Q00": q[0, 0], "Q01": q[0, 1], "Q10": q[1, 0], "Q11": q[1, 1], "Q20": q[2, 0], "Q21": q[2, 1]}
        text = fill("float_ik.c.in", ARM=int(arm), ELBOW=int(elbow),
                    **{k: repr(float(v)) for k, v in consts.items()})
        ik = write_text(os.path.join(build_dir, "ik_float.c"), text)
        markers = write_text(os.path.join(build_dir, "markers.c"), fill("bench_markers.c"))
        main = write_text(os.path.join(build_dir, "bench_float_main.c"),
                          fill("bench_float_main.c.in", put_long=fragment("print_long.c.in")))
        flags = ("-I", build_dir, f"-DREAL={real}", *(("-DUSE_FLOAT",) if single else ()), *self.libc_flags)
        return self.link(build_dir, [ik, markers, main], os.path.join(build_dir, f"ik_{real}_bench.elf"),
                         flags=flags, libs=("-lm", "-lc", "-lgcc"))

    # ------------------------------------------------------------------ run
    def run(self, elf: str, timeout: float = 60, extra=()) -> str:
        """Run ``elf`` in the emulator with semihosting; returns what the program wrote.

        The semihosting console goes to a file next to the ELF (``ELF.out``), so the
        emulator's own messages never mix into the program's output.  A nonzero exit (a
        failed golden vector, a trap, an illegal instruction) raises ToolError.
        """
        qemu = need(self.emulator[0])
        out = elf + ".out"
        if os.path.exists(out):
            os.unlink(out)
        cmd = [qemu, *self.emulator[1:], "-chardev", f"file,id=shout,path={out}",
               "-semihosting-config", "enable=on,target=native,chardev=shout", *extra, "-kernel", elf]
        try:
            p = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout)
        except subprocess.TimeoutExpired:
            raise ToolError(f"{os.path.basename(qemu)} timed out after {timeout} s on {elf}") from None
        text = open(out, encoding="utf-8", errors="replace").read() if os.path.exists(out) else ""
        if p.returncode != 0:
            raise ToolError(f"{os.path.basename(qemu)} exit {p.returncode} on {elf} ({self.name}): "
                            f"{p.stderr[-2000:]} {text[-2000:]}")
        return text

    # ------------------------------------------------------------------ count
    def symbol_address(self, elf: str, symbol: str) -> int:
        for line in run_tool([self.tool("nm"), elf]).stdout.splitlines():
            parts = line.split()
            if len(parts) == 3 and parts[2] == symbol:
                return int(parts[0], 16) & ~1        # Thumb: the bit 0 of a function address
        raise ToolError(f"{symbol} not in {elf}")

    def trace_pcs(self, elf: str, trace_path: str, timeout: float = 300) -> list:
        """Per marker pair, the program counters executed between ``bench_begin`` and ``bench_end``
        (one per instruction; the first pair is the empty one)."""
        begin = self.symbol_address(elf, "bench_begin")
        end = self.symbol_address(elf, "bench_end")
        self.run(elf, timeout=timeout, extra=("-singlestep", "-d", "exec,nochain", "-D", trace_path))
        pat = re.compile(rb"^Trace \d+: 0x[0-9a-f]+ \[[0-9a-f]+/([0-9a-f]+)/")
        calls, cur = [], None
        with open(trace_path, "rb") as fh:
            for line in fh:
                m = pat.match(line)
                if not m:
                    continue
                pc = int(m.group(1), 16)
                if pc == begin:
                    cur = []
                elif pc == end and cur is not None:
                    calls.append(cur)
                    cur = None
                elif cur is not None:
                    cur.append(pc)
        if len(calls) < 2:
            raise ToolError(f"found {len(calls)} marker pairs in the trace of {elf}")
        return calls

    def count_instructions(self, elf: str, trace_path: str, timeout: float = 300) -> np.ndarray:
        """Instructions of each measured call: between the markers, less the empty pair's count
        (the call's argument set-up, the call, its body and its return)."""
        import numpy as np   # here, not at import: fpsom --help must not wait for numpy
        c = np.array([len(p) for p in self.trace_pcs(elf, trace_path, timeout)], dtype=np.int64)
        return c[1:] - c[0]


def bench_inputs_header(path: str, raw=None, metres=None, real: str = "double") -> str:
    """``bench_inputs.h``: the raw codes (``bench_in``) or metres (``bench_m``) a benchmark runs on."""
    import numpy as np   # here, not at import: fpsom --help must not wait for numpy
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
    return write_text(path, "\n".join(lines) + "\n")


# ---------------------------------------------------------------------- registry

REGISTRY: dict[str, Target] = {}
"""Registered targets by name, in registration order (the CLI's ``--target`` choices)."""

ALIASES = {"cortex-m4": "cortex-m4f"}
"""Older spellings still accepted by :func:`get`."""

MODULES = ("cortex_m", "rv32")
"""The modules of this package that register targets (imported on first use)."""

DEFAULT = "cortex-m3"


def register(target: Target) -> Target:
    """Add ``target`` to the registry (its name must be new); returns it."""
    if target.name in REGISTRY:
        raise ValueError(f"target {target.name!r} is already registered")
    REGISTRY[target.name] = target
    return target


def _load() -> None:
    if not REGISTRY:
        for m in MODULES:
            importlib.import_module(f"{__name__}.{m}")


def names() -> tuple:
    """Names of the registered targets, in registration order."""
    _load()
    return tuple(REGISTRY)


def get(target) -> Target:
    """The registered target ``target`` (a name, an alias, or a :class:`Target` itself).

    An unknown name raises ValueError listing the choices.
    """
    if isinstance(target, Target):
        return target
    _load()
    key = ALIASES.get(target, target)
    if key not in REGISTRY:
        raise ValueError(f"unknown target {target!r}; choose {', '.join(REGISTRY)}")
    return REGISTRY[key]


def all_targets() -> tuple:
    """Every registered :class:`Target`."""
    _load()
    return tuple(REGISTRY.values())
