/* Runs the paper's C1 for a few seconds: the library's controller against a model of the
 * plant integrated here in double precision (classical RK4, ten steps per sample), with the
 * input held between samples. Prints one line per 100 samples and a summary line; exits 0
 * only if every step succeeded and u stayed strictly inside (u_min, u_max). */
#include <math.h>
#include <stddef.h>
#include <stdio.h>
#include <stdlib.h>
#include "backstep_firmware.h"

static const double a = 0.1;

static void rate(const double x[2], double u, double dx[2]) {
    dx[0] = a * x[0] * x[0] + x[1];
    dx[1] = 0.1 * x[0] * x[1] - 0.2 * x[0] + (1.0 + x[0] * x[0]) * u;
}

static void rk4(double x[2], double u, double h) {
    double k1[2], k2[2], k3[2], k4[2], y[2];
    rate(x, u, k1);
    for (int i = 0; i < 2; i++) y[i] = x[i] + 0.5 * h * k1[i];
    rate(y, u, k2);
    for (int i = 0; i < 2; i++) y[i] = x[i] + 0.5 * h * k2[i];
    rate(y, u, k3);
    for (int i = 0; i < 2; i++) y[i] = x[i] + h * k3[i];
    rate(y, u, k4);
    for (int i = 0; i < 2; i++) x[i] += h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
}

int main(int argc, char **argv) {
    unsigned samples = argc > 1 ? (unsigned)strtoul(argv[1], 0, 10) : 5000u;
    double x[2] = {0.0, 0.0};
    double u_lowest = 0.0, u_highest = 0.0, error = 0.0;
    unsigned clamped = 0;
    /* The layout the Rust side checks against its own. */
    printf("layout size %u u %u u_c %u u_c_requested %u clamped %u\n", (unsigned)sizeof(backstep_output),
           (unsigned)offsetof(backstep_output, u), (unsigned)offsetof(backstep_output, u_c),
           (unsigned)offsetof(backstep_output, u_c_requested), (unsigned)offsetof(backstep_output, clamped));
    /* A null pointer is refused, not dereferenced. */
    if (backstep_control_step(0, 0, 0) != BACKSTEP_NULL_POINTER) return 2;
    for (unsigned k = 0; k < samples; k++) {
        float state[2] = {(float)x[0], (float)x[1]};
        backstep_output out;
        int32_t code = backstep_control_step(state, k, &out);
        if (code != BACKSTEP_OK) {
            printf("refused at sample %u: code %d\n", k, (int)code);
            return 3;
        }
        if (!(out.u > -0.5f && out.u < 0.75f)) {
            printf("u = %.9g outside (-0.5, 0.75) at sample %u\n", out.u, k);
            return 4;
        }
        if (out.u < u_lowest) u_lowest = out.u;
        if (out.u > u_highest) u_highest = out.u;
        clamped += out.clamped;
        double t = k * 1e-3;
        error = x[0] - (0.2 + 0.3 * sin(t));
        if (k % 100 == 0) printf("row t %.3f x1 %.9f x2 %.9f u %.9f u_c %.9g\n", t, x[0], x[1], out.u, out.u_c);
        for (int i = 0; i < 10; i++) rk4(x, out.u, 1e-4);
    }
    /* Skipping a sample is refused. */
    {
        float state[2] = {(float)x[0], (float)x[1]};
        backstep_output out;
        if (backstep_control_step(state, samples + 1, &out) != BACKSTEP_SAMPLE_OUT_OF_ORDER) return 5;
    }
    printf("summary samples %u u_lowest %.9g u_highest %.9g clamped %u final_error %.9g\n",
           samples, u_lowest, u_highest, clamped, fabs(error));
    return 0;
}
