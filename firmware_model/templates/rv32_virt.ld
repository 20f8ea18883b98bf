/* qemu -M virt (RV32), loaded with -bios none: 16 MiB of the RAM at 0x80000000 holds code,
 * read-only data, data and stack; the ELF's segments are loaded in place (no copy) */
MEMORY
{
    RAM (rwx) : ORIGIN = 0x80000000, LENGTH = 16M
}
ENTRY(_start)
SECTIONS
{
    .text : {
        KEEP(*(.text.start))
        *(.text*)
    } > RAM
    .rodata : { *(.rodata*) *(.srodata*) . = ALIGN(4); } > RAM
    .data : {
        *(.data*)
        . = ALIGN(8);
        __global_pointer$$ = . + 0x800;
        *(.sdata*)
        . = ALIGN(4);
    } > RAM
    .bss (NOLOAD) : {
        __bss_start__ = .;
        *(.sbss*)
        *(.bss*)
        *(COMMON)
        . = ALIGN(4);
        __bss_end__ = .;
    } > RAM
    end = .;
    __end__ = .;
    __stack_top = ORIGIN(RAM) + LENGTH(RAM);
}
