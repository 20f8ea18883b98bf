/* shared by every target's start-up file: the semihosting exit, and what the freestanding
 * programs may need (semihost(op, arg) is the target's own) */
void sh_write0(const char *s) { (void)semihost(0x04, s); }

void sh_exit(int failed)
{
    (void)semihost(0x18, (const void *)(uintptr_t)(failed ? 0x20023u : 0x20026u));
    for (;;) { }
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
