"""C and linker-script text for running generated code bare-metal on qemu's mps2-an385 (Cortex-M3).

No newlib start-up is used: a 16-entry vector table, a reset handler that
zeroes .bss (qemu loads .data straight to its RAM address from the ELF) and
calls ``main``, and semihosting through ``bkpt 0xab``: SYS_WRITE0 (0x04) for
text, SYS_EXIT (0x18) with ADP_Stopped_ApplicationExit (0x20026) for exit
status 0 and ADP_Stopped_RunTimeErrorUnknown (0x20023) for a failure.
``@NAME@`` and ``@...@`` placeholders are filled in by :mod:`firmware_model.toolchain`.
"""

LINKER_SCRIPT = """\
/* mps2-an385: 4 MiB SSRAM1 at 0 (code, read-only data), 4 MiB SSRAM2 at 0x20000000 (data, stack) */
MEMORY
{
    FLASH (rx)  : ORIGIN = 0x00000000, LENGTH = 4M
    RAM   (rwx) : ORIGIN = 0x20000000, LENGTH = 4M
}
ENTRY(Reset_Handler)
SECTIONS
{
    .text : {
        KEEP(*(.vectors))
        *(.text*)
        *(.rodata*)
        . = ALIGN(4);
    } > FLASH
    .ARM.exidx : { *(.ARM.exidx*) } > FLASH
    .data : { *(.data*) . = ALIGN(4); } > RAM
    .bss (NOLOAD) : {
        __bss_start__ = .;
        *(.bss*)
        *(COMMON)
        . = ALIGN(4);
        __bss_end__ = .;
    } > RAM
    end = .;
    __end__ = .;
    __stack_top = ORIGIN(RAM) + LENGTH(RAM);
}
"""

STARTUP = """\
/* bare-metal start-up and semihosting for qemu -M mps2-an385 (Cortex-M3) */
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
    sh_exit(main() != 0);
}

/* what newlib's libm may want when the float IK is linked (never called here) */
int *__errno(void);
static int errno_cell;
int *__errno(void) { return &errno_cell; }
"""

PRINT = """\
void sh_write0(const char *s);
static char *put_long(char *p, long v)
{
    char tmp[24];
    int n = 0;
    unsigned long u = v < 0 ? 0ul - (unsigned long)v : (unsigned long)v;
    if (v < 0) *p++ = '-';
    do { tmp[n++] = (char)('0' + (int)(u % 10ul)); u /= 10ul; } while (u != 0ul);
    while (n > 0) *p++ = tmp[--n];
    return p;
}
"""

GOLDEN_MAIN = """\
/* run every golden vector of @NAME@ on the target; print "t0 t1 t2 status" per vector */
#include <stdint.h>
#include "@NAME@.h"
#include "@NAME@_golden.h"
""" + PRINT + """
int main(void)
{
    unsigned k, failed = 0u;
    char line[96];
    for (k = 0u; k < @UNAME@_GOLDEN_COUNT; k++) {
        int32_t t[3];
        int s = @NAME@_lookup(@NAME@_golden_in[k], t);
        char *p = line;
        p = put_long(p, t[0]); *p++ = ' ';
        p = put_long(p, t[1]); *p++ = ' ';
        p = put_long(p, t[2]); *p++ = ' ';
        p = put_long(p, s); *p++ = '\\n'; *p = 0;
        sh_write0(line);
        if (s != (int)@NAME@_golden_status[k] || t[0] != @NAME@_golden_out[k][0] ||
            t[1] != @NAME@_golden_out[k][1] || t[2] != @NAME@_golden_out[k][2]) failed++;
    }
    {
        char *p = line;
        p = put_long(p, (long)(@UNAME@_GOLDEN_COUNT - failed));
        *p++ = ' '; *p++ = 'p'; *p++ = 'a'; *p++ = 's'; *p++ = 's'; *p++ = 'e'; *p++ = 'd'; *p++ = ',';
        *p++ = ' ';
        p = put_long(p, (long)failed);
        *p++ = ' '; *p++ = 'f'; *p++ = 'a'; *p++ = 'i'; *p++ = 'l'; *p++ = 'e'; *p++ = 'd'; *p++ = '\\n';
        *p = 0;
        sh_write0(line);
    }
    return failed != 0u;
}
"""

# Benchmark: every call of the measured function sits between two marker calls;
# the instruction trace is cut at the markers' entry addresses.
BENCH_MARKERS = """\
__attribute__((noinline)) void bench_begin(void) { __asm__ volatile ("" ::: "memory"); }
__attribute__((noinline)) void bench_end(void) { __asm__ volatile ("" ::: "memory"); }
"""

BENCH_LOOKUP_MAIN = """\
#include <stdint.h>
#include "@NAME@.h"
#include "bench_inputs.h"
void bench_begin(void);
void bench_end(void);
volatile int32_t bench_sink;

int main(void)
{
    unsigned k;
    int32_t t[3];
    bench_begin(); bench_end();           /* empty pair: the markers' own cost */
    for (k = 0u; k < BENCH_COUNT; k++) {
        int s;
        bench_begin();
        s = @NAME@_lookup(bench_in[k], t);
        bench_end();
        bench_sink = t[0] + t[1] + t[2] + s;
    }
    return 0;
}
"""

FLOAT_IK = """\
/* Closed-form inverse kinematics of the PUMA 560 wrist centre in floating point: the text of
 * fixedpoint_som._kin_kernels.ik_scalar (arm = @ARM@, elbow = @ELBOW@), for REAL = double or float. */
#include <math.h>
#ifndef REAL
#define REAL double
#endif
#ifdef USE_FLOAT
#define SQRT sqrtf
#define ATAN2 atan2f
#define ACOS acosf
#define SIN sinf
#define COS cosf
#define FLOOR floorf
#else
#define SQRT sqrt
#define ATAN2 atan2
#define ACOS acos
#define SIN sin
#define COS cos
#define FLOOR floor
#endif
static const REAL D1 = (REAL)@D1@, A2 = (REAL)@A2@, D3 = (REAL)@D3@, A3 = (REAL)@A3@, D4 = (REAL)@D4@;
static const REAL QLIM[3][2] = {{(REAL)@Q00@, (REAL)@Q01@}, {(REAL)@Q10@, (REAL)@Q11@}, {(REAL)@Q20@, (REAL)@Q21@}};
static const REAL TWO_PI = (REAL)6.283185307179586;

static REAL wrap_into(REAL t, REAL lo, REAL hi)
{
    REAL mid = (REAL)0.5 * (lo + hi);
    t = t - TWO_PI * FLOOR((t - mid) / TWO_PI + (REAL)0.5);
    if (t < lo && t + TWO_PI <= hi) t += TWO_PI;
    else if (t > hi && t - TWO_PI >= lo) t -= TWO_PI;
    return t;
}

int ik_float(const REAL p[3], REAL th[3])
{
    REAL x = p[0], y = p[1], z = p[2];
    REAL rr2 = x * x + y * y - D3 * D3, r, t1, t2, t3, h, L, beta, k, phi;
    if (rr2 < (REAL)0) return 1;
    r = (REAL)@ARM@ * SQRT(rr2);
    t1 = ATAN2(y, x) - ATAN2(-D3, r);
    h = z - D1;
    L = SQRT(A3 * A3 + D4 * D4);
    beta = ATAN2(D4, A3);
    k = (r * r + h * h - A2 * A2 - L * L) / ((REAL)2 * A2 * L);
    if (k > (REAL)1 || k < (REAL)-1) return 1;
    phi = (REAL)(-(@ELBOW@) * (@ARM@)) * ACOS(k);
    t3 = phi - beta;
    t2 = ATAN2(h, r) - ATAN2(L * SIN(phi), A2 + L * COS(phi));
    th[0] = wrap_into(t1, QLIM[0][0], QLIM[0][1]);
    th[1] = wrap_into(t2, QLIM[1][0], QLIM[1][1]);
    th[2] = wrap_into(t3, QLIM[2][0], QLIM[2][1]);
    return 0;
}
"""

BENCH_FLOAT_MAIN = """\
#include <stdint.h>
#include "bench_inputs.h"
#ifndef REAL
#define REAL double
#endif
int ik_float(const REAL p[3], REAL th[3]);
void bench_begin(void);
void bench_end(void);
void sh_write0(const char *s);
volatile REAL bench_sink;
""" + PRINT + """
int main(void)
{
    unsigned k;
    REAL th[3];
    bench_begin(); bench_end();
    for (k = 0u; k < BENCH_COUNT; k++) {
        int s;
        bench_begin();
        s = ik_float(bench_m[k], th);
        bench_end();
        bench_sink = th[0] + th[1] + th[2] + (REAL)s;
        {   /* micro-radians, so the host can check the target's answer */
            char line[96], *q = line;
            int i;
            for (i = 0; i < 3; i++) {
                REAL v = th[i] * (REAL)1e6;
                q = put_long(q, (long)(v < 0 ? v - (REAL)0.5 : v + (REAL)0.5));
                *q++ = i < 2 ? ' ' : '\\n';
            }
            *q = 0;
            sh_write0(line);
        }
    }
    return 0;
}
"""
