/* bare-metal start-up and semihosting for a Cortex-M on qemu (mps2-an385/an386, microbit);
 * a core with an FPU (__ARM_FP) has it enabled before main */
#include <stdint.h>

extern uint32_t __bss_start__, __bss_end__, __stack_top;
int main(void);
void Reset_Handler(void);
void sh_write0(const char *s);
void sh_exit(int failed);

static void Default_Handler(void) { sh_exit(1); }

__attribute__((section(".vectors"), used))
void (*const vector_table[16])(void) = {
    (void (*)(void))&__stack_top, Reset_Handler, Default_Handler, Default_Handler,
    Default_Handler, Default_Handler, Default_Handler, 0, 0, 0, 0,
    Default_Handler, Default_Handler, 0, Default_Handler, Default_Handler,
};

static int semihost(int op, const void *arg)
{
    register int r0 __asm__("r0") = op;
    register const void *r1 __asm__("r1") = arg;
    __asm__ volatile ("bkpt 0xab" : "+r"(r0) : "r"(r1) : "memory");
    return r0;
}

void sh_write0(const char *s) { (void)semihost(0x04, s); }

void sh_exit(int failed)
{
    (void)semihost(0x18, (const void *)(uintptr_t)(failed ? 0x20023u : 0x20026u));
    for (;;) { }
}

void Reset_Handler(void)
{
    volatile uint32_t *p;                 /* volatile: not turned into a memset call */
    for (p = &__bss_start__; p < &__bss_end__; p++) *p = 0u;
#if defined(__ARM_FP)
    *(volatile uint32_t *)0xE000ED88u |= 0xFu << 20;   /* CPACR: CP10, CP11 full access */
    __asm__ volatile ("dsb\n\tisb" ::: "memory");
#endif
    sh_exit(main() != 0);
}

/* what newlib's libm may want when the float IK is linked (never called here) */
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
