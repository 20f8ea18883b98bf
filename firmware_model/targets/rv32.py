"""RISC-V rv32imc (no FPU): the ESP32-C3 / GD32VF103 / CH32V class of microcontroller.

riscv64-unknown-elf-gcc (Debian gcc-riscv64-unknown-elf, picolibc-riscv64-unknown-elf)
with ``-march=rv32imc -mabi=ilp32``; qemu-system-riscv32 (Debian qemu-system-misc)
``-M virt -bios none`` with a core that has no A, F or D extension, so an FPU instruction
traps (and the run fails).  The toolchain has no rv32imc multilib; gcc's multilib reuse
links libgcc (integer and soft-float helpers) from rv32im, a subset of rv32imc.  Semihosting (``slli/ebreak/srai``) for output and the exit status.
"""
from __future__ import annotations

from . import Target, register

RV32IMC = register(Target(
    name="rv32imc", title="RISC-V rv32imc (no FPU)", prefix="riscv64-unknown-elf-",
    cflags=("-march=rv32imc", "-mabi=ilp32", "--specs=picolibc.specs"), float_abi="soft (no FPU, ilp32)", hard_float=False,
    native_int_bits=(8, 16, 32), divide=True, mul64=True,
    linker_script="rv32_virt.ld", linker_values={}, startup="rv32_startup.c.in",
    placement="code, tables, data and stack in RAM at 0x80000000 (16 MiB), loaded in place",
    emulator=("qemu-system-riscv32", "-M", "virt", "-cpu", "rv32,a=off,f=off,d=off", "-bios", "none",
              "-nographic", "-monitor", "none", "-serial", "none"),
    board="qemu virt (RV32, no A/F/D)", libc_flags=()))
