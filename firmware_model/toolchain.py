"""Real toolchains for the generated C: host gcc (strict flags, sanitizers) and the shared tool runner.

The cross-compilers and emulators of the microcontroller targets are behind
:mod:`firmware_model.targets` (``targets.get(name).object / golden_elf / run / count_instructions``).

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



HOST_FLAGS = ("-std=c99", "-Wall", "-Wextra", "-Wpedantic", "-Wconversion", "-Werror")
SANITIZE_FLAGS = ("-fsanitize=undefined,address", "-fno-sanitize-recover=all", "-fno-omit-frame-pointer")

class ToolMissing(RuntimeError):
    """A program needed here is not installed."""


class ToolError(RuntimeError):
    """A compiler, linker or emulator run failed."""


def need(tool: str) -> str:
    path = shutil.which(tool)
    if not path:
        raise ToolMissing(f"{tool} not found on PATH (Debian: gcc, gcc-arm-none-eabi, libnewlib-arm-none-eabi, "
                          f"qemu-system-arm, gcc-riscv64-unknown-elf, picolibc-riscv64-unknown-elf, "
                          f"qemu-system-misc)")
    return path


def run_tool(cmd, timeout=120, **kw) -> subprocess.CompletedProcess:
    """Run a compiler, linker or tool; ToolError (with its stderr) when it fails or times out."""
    try:
        p = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout, **kw)
    except subprocess.TimeoutExpired:
        raise ToolError(f"{os.path.basename(cmd[0])} timed out after {timeout} s") from None
    if p.returncode != 0:
        raise ToolError(f"{' '.join(map(str, cmd[:1]))} failed (exit {p.returncode}):\n{p.stderr[-4000:]}"
                        f"{p.stdout[-2000:]}")
    return p


_run = run_tool


def write_text(path: str, text: str) -> str:
    with open(path, "w", encoding="utf-8") as fh:
        fh.write(text)
    return path


# ------------------------------------------------------------------------------------ host

def host_build(src_dir: str, name: str, sanitize: bool = False, opt: str = "-O2", out: str | None = None,
               double: bool = True, defines=()) -> str:
    """Compile ``NAME.c`` + ``NAME_test.c`` with the strict flags; returns the executable's path.

    ``double`` defines ``NAME_WITH_DOUBLE`` (the double entry, for the host checks); ``defines`` are further
    ``-D`` macros (e.g. ``__ARM_ARCH_6M__``: the ARMv6-M branches of the product helpers, on the host).
    """
    cc = need("gcc")
    exe = out or os.path.join(src_dir, f"{name}_test" + ("_san" if sanitize else "") + "".join(f"_{d}" for d in defines))
    cmd = [cc, *HOST_FLAGS, opt, *(SANITIZE_FLAGS if sanitize else ()),
           *((f"-D{name.upper()}_WITH_DOUBLE",) if double else ()), *(f"-D{d}" for d in defines), "-o", exe,
           os.path.join(src_dir, f"{name}.c"), os.path.join(src_dir, f"{name}_test.c")]
    _run(cmd)
    return exe


def host_run_golden(exe: str) -> str:
    return _run([exe], timeout=60).stdout


def host_lookup(exe: str, x_raw) -> tuple[np.ndarray, np.ndarray, str]:
    """Run the host test program on inputs (M, 3); returns codes (M, J), status and its stderr."""
    import numpy as np   # here, not at import: fpsom --help must not wait for numpy
    x = np.asarray(x_raw, dtype=np.int64)
    text = "\n".join(f"{a} {b} {c}" for a, b, c in x.tolist()) + "\n"
    env = dict(os.environ, ASAN_OPTIONS="detect_leaks=1:abort_on_error=0", UBSAN_OPTIONS="print_stacktrace=1")
    p = subprocess.run([exe, "--stdin"], input=text, capture_output=True, text=True, timeout=120, env=env)
    if p.returncode != 0:
        raise ToolError(f"{exe} --stdin failed (exit {p.returncode}): {p.stderr[-2000:]}")
    vals = np.array(p.stdout.split(), dtype=np.int64).reshape(len(x), -1)   # one line per input: J codes, status
    return vals[:, :-1], vals[:, -1].astype(np.uint8), p.stderr


def _float_text(v) -> str:
    v = float(v)
    return "nan" if v != v else ("inf" if v == float("inf") else ("-inf" if v == -float("inf") else v.hex()))


def host_lookup_units(exe: str, unit: str, x) -> tuple[np.ndarray, np.ndarray]:
    """The host test program's entry in physical units on targets ``x`` (M, 3).

    ``unit``: 'um' (int32 µm in, µrad out, int64), 'f' (float32 metres in, float32 radians
    out) or 'd' (float64; the program must be built with ``double=True``).
    """
    import numpy as np   # here, not at import: fpsom --help must not wait for numpy
    if unit == "um":
        text = "\n".join(f"{a} {b} {c}" for a, b, c in np.asarray(x, dtype=np.int64).tolist())
    else:
        dt = np.float32 if unit == "f" else np.float64
        text = "\n".join(" ".join(_float_text(v) for v in row) for row in np.asarray(x, dtype=dt).tolist())
    p = subprocess.run([exe, f"--stdin-{unit}"], input=text + "\n", capture_output=True, text=True, timeout=120)
    if p.returncode != 0:
        raise ToolError(f"{exe} --stdin-{unit} failed (exit {p.returncode}): {p.stderr[-2000:]}")
    M = len(np.asarray(x))
    vals = np.array(p.stdout.split(), dtype=np.uint64).reshape(M, -1) if unit != "um" else \
        np.array(p.stdout.split(), dtype=np.int64).reshape(M, -1)      # one line per target: J values, status
    st = vals[:, -1].astype(np.uint8)
    if unit == "um":
        return vals[:, :-1], st
    bits = vals[:, :-1]
    if unit == "f":
        return bits.astype(np.uint32).view(np.float32), st
    return bits.view(np.float64), st


# ------------------------------------------------------------------------ cross targets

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
        """Software floating-point calls: the Arm EABI's ``__aeabi_f*``/``d*``/conversions and
        libgcc's generic ``__addsf3``, ``__floatsisf``, ``__fixdfsi``, ... (RISC-V)."""
        return [s for s in self.undefined if s.startswith(("__aeabi_f", "__aeabi_d", "__aeabi_l2f",
                                                            "__aeabi_l2d", "__aeabi_ul2", "__aeabi_i2f",
                                                            "__aeabi_ui2f", "__aeabi_i2d", "__aeabi_ui2d"))
                or re.fullmatch(r"__\w*[sd]f\w*", s)]

    @property
    def double_helpers(self) -> list:
        return [s for s in self.float_helpers if s.startswith("__aeabi_d") or s.endswith("2d")
                or re.fullmatch(r"__\w*df\w*", s)]

    def function_text(self, prefix: str) -> int:
        """Bytes of the functions whose names start with ``prefix`` (nm --size, code symbols)."""
        return sum(v for k, v in self.symbols.items() if k.startswith(prefix))


def parse_outputs(text: str) -> tuple[np.ndarray, np.ndarray]:
    """The raw-code lines "t0 .. t(J-1) status" of a golden run's output: codes (M, J) and status (M,)."""
    import numpy as np   # here, not at import: fpsom --help must not wait for numpy
    rows = [ln.split() for ln in text.splitlines() if re.fullmatch(r"-?\d+(?: -?\d+){3,}", ln.strip())]
    a = np.array(rows, dtype=np.int64)          # every such line has the same J + 1 fields
    a = a.reshape(len(rows), -1) if rows else np.zeros((0, 4), dtype=np.int64)
    return a[:, :-1], a[:, -1].astype(np.uint8)


