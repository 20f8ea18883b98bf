__attribute__((noinline)) void bench_begin(void) { __asm__ volatile ("" ::: "memory"); }
__attribute__((noinline)) void bench_end(void) { __asm__ volatile ("" ::: "memory"); }
