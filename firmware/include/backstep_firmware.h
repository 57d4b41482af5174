/* backstep-firmware: the paper plant's sampled controller in single precision.
 *
 * Link libbackstep_firmware.a, built by
 *     cargo build -p backstep-firmware --profile firmware --features bare-metal
 * (add --target thumbv7em-none-eabihf for a Cortex-M4F). The controller lives in the
 * library's static storage; there is nothing to allocate or initialise.
 *
 * firmware/tests/c_program.rs checks that this header agrees with the library. */
#ifndef BACKSTEP_FIRMWARE_H
#define BACKSTEP_FIRMWARE_H

#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

/* The codes backstep_control_step returns. */
#define BACKSTEP_OK 0
/* The law refused (the runtime's ControlError). */
#define BACKSTEP_INVALID_PARAMETER 1
#define BACKSTEP_INVALID_GAIN 2
#define BACKSTEP_SINGULAR_INPUT_GAIN 3
#define BACKSTEP_NON_FINITE_SIGNAL 4
#define BACKSTEP_NON_FINITE_STATE 5
#define BACKSTEP_NON_FINITE_REFERENCE 6
#define BACKSTEP_NON_FINITE_COMMAND 7
#define BACKSTEP_SATURATION_REACHED 8
#define BACKSTEP_ACTUATOR_OUT_OF_BOUNDS 9
#define BACKSTEP_INFEASIBLE_REFERENCE 10
#define BACKSTEP_OUTPUT_OUT_OF_BOUNDS 11
/* The call itself was wrong. */
#define BACKSTEP_NULL_POINTER 100
#define BACKSTEP_BUSY 101
#define BACKSTEP_SAMPLE_OUT_OF_ORDER 102
#define BACKSTEP_HORIZON_EXCEEDED 103

/* The sample period Ts in seconds, and the largest sample index. */
#define BACKSTEP_PERIOD 1e-3f
#define BACKSTEP_MAX_SAMPLE 16777216u

/* What one step gives: u is the input to apply until the next sample, strictly inside
 * (u_min, u_max) = (-0.5, 0.75); u_c the command after clamping to |u_c| <= 1000. */
typedef struct backstep_output {
    float u;
    float u_c;
    float u_c_requested;
    uint8_t clamped;
} backstep_output;

/* One sample: state = {x1, x2} at t = sample * BACKSTEP_PERIOD. Sample 0 starts a run
 * from u = 0; every later call must pass the next index. On BACKSTEP_OK the output is
 * written to *out; on any other code *out is left alone. */
int32_t backstep_control_step(const float state[2], uint32_t sample, backstep_output *out);

#ifdef __cplusplus
}
#endif

#endif
