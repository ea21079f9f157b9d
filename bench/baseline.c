/* A plain C loop of the fixed step of crates/larvamech (semi-implicit Euler with the friction
 * table and the stick rule of docs/model.md §2 and §4), as a baseline for bench/run.sh. It does
 * less than the library: no energy ledger, no movement counts, no rest or divergence test.
 *
 * The workloads are the criterion benches of crates/larvamech/benches/step.rs:
 *   plain   - the 11-node frictionless ring (zeta = 0.01, head pushed back by 2), 20000 steps;
 *   driven  - the 11-node ring with the paper's friction (gamma = 0.9, gamma_fb = 0.4,
 *             gamma_ks = 0.1), zeta = 0.1, driven on the tail by F cos(w t), F = 1, w = 1,
 *             with cos evaluated at every step, 20000 steps;
 *   batch   - 512 driven bodies, zeta from 0 to 0.5 and w from 0.5 to 1.5, stepped together
 *             with the bodies as the inner loop (structure of arrays, which the compiler
 *             vectorises; cos is called per body and step), 20000 steps.
 * Prints one JSON object: ns per step (best of five) and node-steps per second.
 * Built by bench/run.sh with the system cc -O3 -march=native. */
#include <math.h>
#include <stdio.h>
#include <time.h>

#define N 11
#define STEPS 20000
#define DT 1e-3

static double now(void) {
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return ts.tv_sec + 1e-9 * ts.tv_nsec;
}

typedef struct {
    double two_zeta, fs, bs, fk, bk; /* 2 zeta; static limits gfb*g, g; kinetic gfb*gks*g, gks*g */
    int friction;
    double amplitude, omega;
    int driven; /* node driven, or -1 */
} Body;

/* Runs STEPS steps of body b from the head pushed back by 2; returns a value of the final state
 * so that the compiler keeps the work. */
static double run(const Body *b) {
    double x[N] = {0}, v[N] = {0}, t[N];
    x[N - 1] = -2.0;
    for (long n = 0; n < STEPS; n++) {
        double time = n * DT;
        for (int j = 0; j < N; j++) {
            int k = j + 1 == N ? 0 : j + 1;
            t[j] = (x[k] - x[j]) + b->two_zeta * (v[k] - v[j]);
        }
        double drive = b->driven >= 0 ? b->amplitude * cos(b->omega * time) : 0.0;
        for (int i = 0; i < N; i++) {
            double f = t[i] - t[i == 0 ? N - 1 : i - 1];
            if (i == b->driven) f += drive;
            double a;
            if (v[i] > 0.0 || (v[i] == 0.0 && f > b->fs)) a = f - b->fk;
            else if (v[i] < 0.0 || (v[i] == 0.0 && f < -b->bs)) a = f + b->bk;
            else a = 0.0;
            double raw = v[i] + DT * a;
            if (b->friction && ((v[i] > 0.0 && !(raw > 0.0)) || (v[i] < 0.0 && raw >= 0.0))) raw = 0.0;
            v[i] = raw;
            x[i] += DT * raw;
        }
    }
    double s = 0.0;
    for (int i = 0; i < N; i++) s += x[i] + v[i];
    return s;
}

#define B 512
static double bx[N][B], bv[N][B], bt[N][B], bdrive[B], bzeta2[B], bomega[B];

/* The batch workload: every body one step at a time, bodies innermost. */
static double run_batch(void) {
    const double g = 0.9, gfb = 0.4, gks = 0.1;
    const double fs = gfb * g, bs = g, fk = gfb * gks * g, bk = gks * g;
    for (int i = 0; i < N; i++)
        for (int k = 0; k < B; k++) bx[i][k] = i == N - 1 ? -2.0 : 0.0, bv[i][k] = 0.0;
    for (long n = 0; n < STEPS; n++) {
        double time = n * DT;
        for (int k = 0; k < B; k++) bdrive[k] = cos(bomega[k] * time);
        for (int j = 0; j < N; j++) {
            int q = j + 1 == N ? 0 : j + 1;
            for (int k = 0; k < B; k++)
                bt[j][k] = (bx[q][k] - bx[j][k]) + bzeta2[k] * (bv[q][k] - bv[j][k]);
        }
        for (int i = 0; i < N; i++) {
            int p = i == 0 ? N - 1 : i - 1;
            for (int k = 0; k < B; k++) {
                double f = bt[i][k] - bt[p][k] + (i == 0 ? bdrive[k] : 0.0);
                double v = bv[i][k];
                int fwd = v > 0.0 || (v == 0.0 && f > fs);
                int back = !fwd && (v < 0.0 || (v == 0.0 && f < -bs));
                double a = fwd ? f - fk : back ? f + bk : 0.0;
                double raw = v + DT * a;
                int stop = (v > 0.0 && !(raw > 0.0)) || (v < 0.0 && raw >= 0.0);
                raw = stop ? 0.0 : raw;
                bv[i][k] = raw;
                bx[i][k] += DT * raw;
            }
        }
    }
    double s = 0.0;
    for (int i = 0; i < N; i++)
        for (int k = 0; k < B; k++) s += bx[i][k] + bv[i][k];
    return s;
}

static Body frictionless(void) {
    Body b = {2 * 0.01, 0, 0, 0, 0, 0, 0, 0, -1};
    return b;
}

static Body driven(double zeta, double omega) {
    double g = 0.9, gfb = 0.4, gks = 0.1;
    Body b = {2 * zeta, gfb * g, g, gfb * gks * g, gks * g, 1, 1.0, omega, 0};
    return b;
}

int main(void) {
    volatile double sink = 0.0;
    double best_plain = 1e30, best_driven = 1e30, best_batch = 1e30;
    Body plain = frictionless(), one = driven(0.1, 1.0);
    for (int k = 0; k < B; k++) bzeta2[k] = 2 * 0.5 * k / (B - 1.0), bomega[k] = 0.5 + k / (B - 1.0);
    for (int r = 0; r < 5; r++) {
        double t0 = now();
        for (int rep = 0; rep < 20; rep++) sink += run(&plain);
        double t1 = now();
        for (int rep = 0; rep < 20; rep++) sink += run(&one);
        double t2 = now();
        sink += run_batch();
        double t3 = now();
        if ((t1 - t0) / 20 < best_plain) best_plain = (t1 - t0) / 20;
        if ((t2 - t1) / 20 < best_driven) best_driven = (t2 - t1) / 20;
        if (t3 - t2 < best_batch) best_batch = t3 - t2;
    }
    printf("{\"plain_ns_per_step\": %.4f, \"driven_ns_per_step\": %.4f, "
           "\"batch_driven_node_steps_per_second\": %.6e, \"sink\": %g}\n",
           1e9 * best_plain / STEPS, 1e9 * best_driven / STEPS,
           (double)B * STEPS * N / best_batch, (double)sink);
    return 0;
}
