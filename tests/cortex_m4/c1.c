/* The paper's run C1 on the emulated Cortex-M4F, 5 s in closed loop: the f32 sampled step of
 * the generated C every Ts = 1 ms (physical semantics: x and u measured, u_c held), against
 * this file's own model of the plant and its actuator, integrated in double by RK4 at ten
 * steps a sample. Prints the state every 0.5 s as `# state T X1 X2 U` for the test to
 * compare with the Rust simulation of the f32 controller. */
#include "paper.h"
#include <math.h>
#include <stdio.h>

/* The plant with a = 0.1 and the actuator u' = p1 h(u) u_c - p1 p2 u, gamma = 2. */
static void field(const double z[3], double u_c, double dz[3]) {
    const double x1 = z[0], x2 = z[1], u = z[2];
    const double bound = u > 0.0 ? 0.75 : -0.5;
    const double h = 1.0 - (u / bound) * (u / bound);
    dz[0] = 0.1 * x1 * x1 + x2;
    dz[1] = 0.1 * x1 * x2 - 0.2 * x1 + (1.0 + x1 * x1) * u;
    dz[2] = 100.0 * h * u_c - 100.0 * 0.1 * u;
}

static void rk4(double z[3], double u_c, double dt) {
    double k1[3], k2[3], k3[3], k4[3], w[3];
    int i;
    field(z, u_c, k1);
    for (i = 0; i < 3; ++i) {
        w[i] = z[i] + 0.5 * dt * k1[i];
    }
    field(w, u_c, k2);
    for (i = 0; i < 3; ++i) {
        w[i] = z[i] + 0.5 * dt * k2[i];
    }
    field(w, u_c, k3);
    for (i = 0; i < 3; ++i) {
        w[i] = z[i] + dt * k3[i];
    }
    field(w, u_c, k4);
    for (i = 0; i < 3; ++i) {
        z[i] += dt / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
    }
}

int main(void) {
    const float params[PAPER_PARAM_COUNT] = PAPER_DEFAULT_PARAMS;
    const paper_actuator actuator = { -0.5f, 0.75f, 100.0f, 0.1f };
    const float k[PAPER_GAIN_COUNT] = { 2.0f, 2.0f, 2.0f };
    double z[3] = { 0.0, 0.0, 0.0 };
    long sample;
    int step;
    for (sample = 0; sample < 5000; ++sample) {
        /* t_k = k Ts formed afresh, rounded once to the controller's type. */
        const float t = (float)((double)sample * 1e-3);
        const float x[PAPER_ORDER] = { (float)z[0], (float)z[1] };
        const float s = sinf(t), c = cosf(t);
        const float y_d[PAPER_JET_LEN] = { 0.2f + 0.3f * s, 0.3f * c, -0.3f * s, -0.3f * c };
        paper_sample out;
        const int status = paper_sampled_step(x, (float)z[2], y_d, k, params, &actuator, 1000.0f, &out);
        if (status != PAPER_OK) {
            printf("# refused %ld %d\n", sample, status);
            return 1;
        }
        for (step = 0; step < 10; ++step) {
            rk4(z, (double)out.u_c, 1e-4);
        }
        if ((sample + 1) % 500 == 0) {
            printf("# state %.17g %.17g %.17g %.17g\n", (double)(sample + 1) * 1e-3, z[0], z[1], z[2]);
        }
    }
    return 0;
}
