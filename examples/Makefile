# Example firmware: a fixedpoint_som table on a microcontroller run in qemu, output over semihosting.
#
#   make run                          # builds build/table.npz (fpsom build -n 8), exports it, builds, runs
#   make run KIND=trilinear           # the same with a table of another kind (llm, trilinear, blend, curvature)
#   make run TABLE=my_table.npz       # any table: converged (grid search), learned (exact search + index), any kind
#   make run TARGET=rv32imc           # any target of firmware_model.targets (default cortex-m3)
#
# Needs: the project installed (`pip install -e .` puts `fpsom` on PATH; else give FPSOM=path/to/fpsom),
# the target's cross-compiler with its libgcc and qemu (python -m firmware_model.targets list).  PYTHON
# (for the target's start-up files) is the interpreter of the installed fpsom (its #! line), else python3;
# give PYTHON=... to choose another.  LAYOUT: the image stored, by default bitpacked -- the bytes
# fpsom optimize counts.  Everything goes to $(BUILD).
FPSOM ?= fpsom
HASH := \#
PYTHON ?= $(or $(shell sed -n '1s/^$(HASH)!//p' "$$(command -v $(firstword $(FPSOM)))" 2>/dev/null),python3)
KIND ?= llm
BUILD ?= build
TABLE ?= $(BUILD)/table.npz
LAYOUT ?= bitpacked
TARGET ?= cortex-m3
TARGETS = $(PYTHON) -m firmware_model.targets
CC := $(shell $(TARGETS) get $(TARGET) cc)
CPU ?= $(shell $(TARGETS) get $(TARGET) cflags)
# ARM_SECTION: the header's placement hook; here the image and index go to .rodata.arm_table
CFLAGS ?= $(CPU) -Os -std=c99 -Wall -Wextra -Werror -ffunction-sections -fdata-sections \
          -D'ARM_SECTION=__attribute__((section(".rodata.arm_table")))'
QEMU ?= $(shell $(TARGETS) get $(TARGET) emulator) \
        -chardev stdio,id=sh -semihosting-config enable=on,target=native,chardev=sh

ELF = $(BUILD)/example.elf
GEN = $(BUILD)/gen
SUPPORT = $(BUILD)/support-$(TARGET)
STARTUP := $(SUPPORT)/$(shell $(TARGETS) get $(TARGET) startup)
LDSCRIPT := $(SUPPORT)/$(shell $(TARGETS) get $(TARGET) ldscript)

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

$(LDSCRIPT): $(STARTUP) ;
$(STARTUP):
	$(TARGETS) support $(TARGET) $(SUPPORT)

$(ELF): main.c $(GEN)/arm.c $(GEN)/arm.h $(STARTUP) $(LDSCRIPT)
	$(CC) $(CFLAGS) -I$(GEN) -nostartfiles -nostdlib -Wl,--gc-sections -T $(LDSCRIPT) -o $@ \
	    $(STARTUP) main.c $(GEN)/arm.c -lgcc

run: $(ELF)
	$(QEMU) -kernel $(ELF)

clean:
	rm -rf $(BUILD)
