/* bare-metal start-up and semihosting for an RV32 core on qemu -M virt (-bios none).
 * Semihosting: the three-instruction sequence slli/ebreak/srai, uncompressed and 16-byte
 * aligned (qemu reads the neighbours of the ebreak); any trap (an illegal instruction, e.g.
 * an FPU instruction on a core without F) ends the run as failed. */
#include <stdint.h>

extern uint32_t __bss_start__, __bss_end__;
int main(void);
void rv_reset(void);
void rv_trap(void);
int rv_semihost(int op, const void *arg);
void sh_write0(const char *s);
void sh_exit(int failed);

__asm__(
    ".section .text.start, \"ax\"\n"
    ".globl _start\n"
    "_start:\n"
    ".option push\n"
    ".option norelax\n"
    "    la gp, __global_pointer$$\n"
    ".option pop\n"
    "    la sp, __stack_top\n"
    "    la t0, rv_trap_entry\n"
    ".option push\n"
    ".option arch, +zicsr\n"
    "    csrw mtvec, t0\n"
    ".option pop\n"
    "    j rv_reset\n"
    ".section .text.rv_semihost, \"ax\"\n"
    ".balign 16\n"
    ".globl rv_semihost\n"
    "rv_semihost:\n"
    ".option push\n"
    ".option norvc\n"
    "    slli x0, x0, 0x1f\n"
    "    ebreak\n"
    "    srai x0, x0, 7\n"
    ".option pop\n"
    "    ret\n"
    ".balign 4\n"
    "rv_trap_entry:\n"
    "    la sp, __stack_top\n"
    "    j rv_trap\n");

void sh_write0(const char *s) { (void)rv_semihost(0x04, s); }

void sh_exit(int failed)
{
    (void)rv_semihost(0x18, (const void *)(uintptr_t)(failed ? 0x20023u : 0x20026u));
    for (;;) { }
}

void rv_trap(void) { sh_exit(1); }

void rv_reset(void)
{
    volatile uint32_t *p;                 /* volatile: not turned into a memset call */
    for (p = &__bss_start__; p < &__bss_end__; p++) *p = 0u;
    sh_exit(main() != 0);
}

/* what a libm may want when the float IK is linked (never called here) */
int *__errno(void);
static int errno_cell;
int *__errno(void) { return &errno_cell; }

/* freestanding C: the compiler may call these for struct and array copies (volatile: never
 * turned back into a call to themselves) */
#include <stddef.h>
void *memcpy(void *dst, const void *src, size_t n);
void *memset(void *dst, int c, size_t n);
__attribute__((weak)) void *memcpy(void *dst, const void *src, size_t n)
{
    volatile unsigned char *d = dst;
    const volatile unsigned char *s = src;
    while (n--) *d++ = *s++;
    return dst;
}
__attribute__((weak)) void *memset(void *dst, int c, size_t n)
{
    volatile unsigned char *d = dst;
    while (n--) *d++ = (unsigned char)c;
    return dst;
}
