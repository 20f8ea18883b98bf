# Example firmware: a fixedpoint_som table on a Cortex-M3, run in qemu (mps2-an385), output over semihosting.
#
#   make run                          # builds build/table.npz (fpsom build -n 8), exports it, builds, runs
#   make run KIND=trilinear           # the same with a table of another kind (llm, trilinear, blend, curvature)
#   make run TABLE=my_table.npz       # any table: converged (grid search), learned (exact search + index), any kind
#
# Needs: the project installed (`pip install -e .` puts `fpsom` on PATH; else give FPSOM=path/to/fpsom),
# arm-none-eabi-gcc with newlib's libgcc, qemu-system-arm.  PYTHON (for the qemu start-up files) is the
# interpreter of the installed fpsom (its #! line), else python3; give PYTHON=... to choose another.
# LAYOUT: the image stored, by default bitpacked -- the bytes fpsom optimize counts.  Everything goes to $(BUILD).
FPSOM ?= fpsom
HASH := \#
PYTHON ?= $(or $(shell sed -n '1s/^$(HASH)!//p' "$$(command -v $(firstword $(FPSOM)))" 2>/dev/null),python3)
KIND ?= llm
BUILD ?= build
TABLE ?= $(BUILD)/table.npz
LAYOUT ?= bitpacked
CC = arm-none-eabi-gcc
CPU ?= -mcpu=cortex-m3 -mthumb
# ARM_SECTION: the header's placement hook; here the image and index go to .rodata.arm_table
CFLAGS ?= $(CPU) -Os -std=c99 -Wall -Wextra -Werror -ffunction-sections -fdata-sections \
          -D'ARM_SECTION=__attribute__((section(".rodata.arm_table")))'
QEMU ?= qemu-system-arm -M mps2-an385 -cpu cortex-m3 -nographic -monitor none -serial none \
        -chardev stdio,id=sh -semihosting-config enable=on,target=native,chardev=sh

ELF = $(BUILD)/example.elf
GEN = $(BUILD)/gen
SUPPORT = $(BUILD)/support

.PHONY: all run clean
all: $(ELF)

$(BUILD)/table.npz:
	@command -v $(firstword $(FPSOM)) >/dev/null || { echo "examples: no $(FPSOM) on PATH: install the project \
(pip install -e .) or give FPSOM=path/to/fpsom PYTHON=path/to/python" >&2; exit 2; }
	mkdir -p $(BUILD)
	$(FPSOM) build -n 8 --kind $(KIND) -o $@

$(GEN)/arm.h: $(GEN)/arm.c ;
$(GEN)/arm.c: $(TABLE)
	$(FPSOM) export-c $(TABLE) -o $(GEN) --name arm --layout $(LAYOUT) --golden 8

$(SUPPORT)/m3.ld: $(SUPPORT)/m3_startup.c ;
$(SUPPORT)/m3_startup.c:
	$(PYTHON) -c "from firmware_model.toolchain import m3_support; m3_support('$(SUPPORT)')"

$(ELF): main.c $(GEN)/arm.c $(GEN)/arm.h $(SUPPORT)/m3_startup.c $(SUPPORT)/m3.ld
	$(CC) $(CFLAGS) -I$(GEN) -nostartfiles -nostdlib -Wl,--gc-sections -T $(SUPPORT)/m3.ld -o $@ \
	    $(SUPPORT)/m3_startup.c main.c $(GEN)/arm.c -lgcc

run: $(ELF)
	$(QEMU) -kernel $(ELF)

clean:
	rm -rf $(BUILD)
