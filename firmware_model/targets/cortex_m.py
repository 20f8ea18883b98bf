"""Arm Cortex-M targets: M0 (ARMv6-M), M3 (ARMv7-M), M4F (ARMv7E-M + single-precision FPU).

arm-none-eabi-gcc (Debian gcc-arm-none-eabi, libnewlib-arm-none-eabi), qemu-system-arm:

* Cortex-M0 on ``-M microbit`` (nRF51822: a Cortex-M0; qemu's mps2 boards take no M0):
  no FPU, no divide, no 32x32->64 multiply (a 64-bit product is a libgcc call);
* Cortex-M3 on ``-M mps2-an385``: hardware divide, UMULL, soft float;
* Cortex-M4F on ``-M mps2-an386`` (a Cortex-M4 with FPv4-SP): ``-mfloat-abi=hard
  -mfpu=fpv4-sp-d16``, the float entry in hardware single precision, double in software.

Semihosting (``bkpt 0xab``) for output and the exit status; the start-up file enables the
FPU before ``main`` on a core that has one.
"""
from __future__ import annotations

from . import Target, register

_ARM = dict(prefix="arm-none-eabi-", linker_script="arm.ld.in", startup="arm_startup.c.in",
            libc_flags=("--specs=nano.specs", "--specs=nosys.specs"))

_MPS2 = {"flash_origin": "0x00000000", "flash_length": "4M", "flash_note": "4 MiB SSRAM1",
         "ram_origin": "0x20000000", "ram_length": "4M", "ram_note": "4 MiB SSRAM2"}

CORTEX_M0 = register(Target(
    name="cortex-m0", title="Arm Cortex-M0 (ARMv6-M)",
    cflags=("-mcpu=cortex-m0", "-mthumb", "-mfloat-abi=soft"), float_abi="soft (no FPU)", hard_float=False,
    native_int_bits=(8, 16, 32), divide=False, mul64=False,
    linker_values={**_MPS2, "machine": "qemu -M microbit (nRF51822)", "flash_length": "256K",
                   "flash_note": "256 KiB flash", "ram_length": "16K", "ram_note": "16 KiB SRAM"},
    placement="code and tables in flash at 0x0 (256 KiB), data and stack in SRAM at 0x20000000 (16 KiB)",
    emulator=("qemu-system-arm", "-M", "microbit", "-nographic", "-monitor", "none", "-serial", "none"),
    board="qemu microbit (nRF51822, Cortex-M0)", **_ARM))


def _mps2(name: str, title: str, cflags: tuple, float_abi: str, hard_float: bool, machine: str, cpu: str,
          board: str) -> Target:
    """A Cortex-M3/M4 core on one of qemu's mps2 boards (hardware divide and UMULL, 4 MiB + 4 MiB)."""
    return register(Target(
        name=name, title=title, cflags=cflags, float_abi=float_abi, hard_float=hard_float,
        native_int_bits=(8, 16, 32), divide=True, mul64=True,
        linker_values={**_MPS2, "machine": f"qemu -M {machine}"},
        placement="code and tables at 0x0 (4 MiB SSRAM1, the flash of the board), data and stack at 0x20000000",
        emulator=("qemu-system-arm", "-M", machine, "-cpu", cpu, "-nographic", "-monitor", "none",
                  "-serial", "none"),
        board=board, **_ARM))


CORTEX_M3 = _mps2("cortex-m3", "Arm Cortex-M3 (ARMv7-M)", ("-mcpu=cortex-m3", "-mthumb", "-mfloat-abi=soft"),
                  "soft (no FPU)", False, "mps2-an385", "cortex-m3", "qemu mps2-an385 (Cortex-M3)")

CORTEX_M4F = _mps2("cortex-m4f", "Arm Cortex-M4F (ARMv7E-M, FPv4-SP)",
                   ("-mcpu=cortex-m4", "-mthumb", "-mfloat-abi=hard", "-mfpu=fpv4-sp-d16"),
                   "hard, single precision (fpv4-sp-d16); double in software", True, "mps2-an386", "cortex-m4",
                   "qemu mps2-an386 (Cortex-M4F)")
