/* Latencies of the AVX2 instructions on the compact step's chain, on this machine: each
 * benchmark is a loop of one instruction (or pair) whose every copy depends on the one before,
 * so its time per copy is the instruction's latency. The clock is measured first the same way,
 * with a dependent chain of scalar adds (one cycle each), and every latency is printed in those
 * cycles as well as in ns: in a VM the clock moves with the load, so the cycles are the number
 * to compare. Built and run by bench/latency.sh (x86-64 with AVX2, GCC or Clang). */
#include <stdio.h>
#include <time.h>
#define N 200000000L
static double now(){struct timespec t;clock_gettime(CLOCK_MONOTONIC,&t);return t.tv_sec+t.tv_nsec*1e-9;}
#define BENCH(name, body) { long n=N; double a=now(); __asm__ volatile("vxorpd %%ymm0,%%ymm0,%%ymm0\n vxorpd %%ymm1,%%ymm1,%%ymm1\n vpcmpeqd %%ymm2,%%ymm2,%%ymm2\n 1:\n" body body body body "sub $1, %0\n jnz 1b" : "+r"(n) :: "xmm0","xmm1","xmm2","xmm3"); double t=now()-a; printf("%-28s %.2f ns/op  %.2f cycles\n", name, t/N/4*1e9, t/N/4*1e9*ghz);}
/* The clock, from a dependent chain of scalar adds (one cycle each). */
static double clock_ghz(void){ long n=N; double a=now(); __asm__ volatile("1: add $1,%%rax\n add $1,%%rax\n add $1,%%rax\n add $1,%%rax\n sub $1,%0\n jnz 1b":"+r"(n)::"rax"); return 4.0*N/(now()-a)/1e9; }
int main(){
 /* A CPU that has been idle runs its first chain at a lower clock: one untimed round first,
  * then the clock before and after the benchmarks (a large difference means the clock moved
  * during the run, and the cycles below are not to be trusted). */
 clock_ghz();
 double ghz = clock_ghz();
 printf("clock %.3f GHz\n", ghz);
 BENCH("vpermilpd var", "vpermilpd %%ymm2,%%ymm0,%%ymm0\n")
 BENCH("vaddpd", "vaddpd %%ymm1,%%ymm0,%%ymm0\n")
 BENCH("vmulpd", "vmulpd %%ymm1,%%ymm0,%%ymm0\n")
 BENCH("vperm2f128", "vperm2f128 $0x21,%%ymm1,%%ymm0,%%ymm0\n")
 BENCH("vshufpd", "vshufpd $5,%%ymm1,%%ymm0,%%ymm0\n")
 BENCH("vpermpd imm", "vpermpd $0x90,%%ymm0,%%ymm0\n")
 BENCH("vpermps idx", "vpermps %%ymm0,%%ymm1,%%ymm0\n")
 BENCH("vblendpd imm", "vblendpd $1,%%ymm1,%%ymm0,%%ymm0\n")
 BENCH("vblendvpd", "vblendvpd %%ymm2,%%ymm1,%%ymm0,%%ymm0\n")
 BENCH("vblendvpd(mask chain)", "vblendvpd %%ymm0,%%ymm1,%%ymm2,%%ymm0\n")
 BENCH("vmaxpd", "vmaxpd %%ymm1,%%ymm0,%%ymm0\n")
 BENCH("vandnpd", "vandnpd %%ymm1,%%ymm0,%%ymm0\n")
 BENCH("vcmpltpd+vandpd", "vcmpltpd %%ymm1,%%ymm0,%%ymm3\n vandpd %%ymm3,%%ymm0,%%ymm0\n")
 BENCH("vandpd", "vandpd %%ymm1,%%ymm0,%%ymm0\n")
 BENCH("vbroadcastsd", "vbroadcastsd %%xmm0,%%ymm0\n")
 BENCH("vpermilpd imm", "vpermilpd $5,%%ymm0,%%ymm0\n")
 BENCH("vunpcklpd", "vunpcklpd %%ymm1,%%ymm0,%%ymm0\n")
 BENCH("store+load ymm", "vmovupd %%ymm0,-64(%%rsp)\n vmovupd -64(%%rsp),%%ymm0\n")
 BENCH("vinsertf128", "vinsertf128 $1,%%xmm0,%%ymm1,%%ymm0\n")
 BENCH("vpermpd+vaddpd", "vpermpd $0x90,%%ymm0,%%ymm0\n vaddpd %%ymm1,%%ymm0,%%ymm0\n")
 BENCH("vperm2f128+vaddpd", "vperm2f128 $0x21,%%ymm1,%%ymm0,%%ymm0\n vaddpd %%ymm1,%%ymm0,%%ymm0\n")
 BENCH("vshufpd+vaddpd", "vshufpd $5,%%ymm1,%%ymm0,%%ymm0\n vaddpd %%ymm1,%%ymm0,%%ymm0\n")
 BENCH("vblendpd+vaddpd", "vblendpd $1,%%ymm1,%%ymm0,%%ymm0\n vaddpd %%ymm1,%%ymm0,%%ymm0\n")
 BENCH("vpermps+vaddpd", "vpermps %%ymm0,%%ymm2,%%ymm0\n vaddpd %%ymm1,%%ymm0,%%ymm0\n")
 BENCH("vandpd+vaddpd", "vandpd %%ymm2,%%ymm0,%%ymm0\n vaddpd %%ymm1,%%ymm0,%%ymm0\n")
 BENCH("vblendvpd+vaddpd", "vblendvpd %%ymm2,%%ymm1,%%ymm0,%%ymm0\n vaddpd %%ymm1,%%ymm0,%%ymm0\n")
 printf("clock after %.3f GHz\n", clock_ghz());
}
