# Example firmware: a fixedpoint_som table on a microcontroller run in qemu, output over semihosting.
#
#   make run                          # builds build/table.npz (fpsom build -n 8), exports it, builds, runs
#   make run TABLE=my_table.npz       # any table: converged (grid search) or learned (exact search + index)
#   make run TARGET=rv32imc           # any target of firmware_model.targets (default cortex-m3)
#
# Needs: fpsom (the project installed, or PYTHON able to import it), the target's cross-compiler with its
# libgcc and qemu (python -m firmware_model.targets list).  Everything goes to $(BUILD).
PYTHON ?= python3
FPSOM ?= $(PYTHON) -m cli.main
BUILD ?= build
TABLE ?= $(BUILD)/table.npz
LAYOUT ?= native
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
	mkdir -p $(BUILD)
	$(FPSOM) build -n 8 -o $@

$(GEN)/arm.c $(GEN)/arm.h: $(TABLE)
	$(FPSOM) export-c $(TABLE) -o $(GEN) --name arm --layout $(LAYOUT) --golden 8

$(STARTUP) $(LDSCRIPT):
	$(TARGETS) support $(TARGET) $(SUPPORT)

$(ELF): main.c $(GEN)/arm.c $(GEN)/arm.h $(STARTUP) $(LDSCRIPT)
	$(CC) $(CFLAGS) -I$(GEN) -nostartfiles -nostdlib -Wl,--gc-sections -T $(LDSCRIPT) -o $@ \
	    $(STARTUP) main.c $(GEN)/arm.c -lgcc

run: $(ELF)
	$(QEMU) -kernel $(ELF)

clean:
	rm -rf $(BUILD)
