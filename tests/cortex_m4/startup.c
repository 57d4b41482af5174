/* The reset handler and vector table of the emulated Cortex-M4F (QEMU's mps2-an386): the FPU
 * enabled before any float instruction, .bss zeroed, newlib's semihosting handles opened,
 * then main, whose status leaves through semihosting's exit. */
#include <stdint.h>
#include <stdlib.h>

extern int main(void);
extern void initialise_monitor_handles(void);
extern uint32_t __bss_start__, __bss_end__, __stack_top;

void reset_handler(void);
void _fini(void);

void reset_handler(void) {
    /* CPACR: full access to CP10 and CP11, the FPU. */
    volatile uint32_t *cpacr = (volatile uint32_t *)0xE000ED88u;
    uint32_t *p;
    *cpacr |= 0xFu << 20;
    __asm__ volatile("dsb\n isb");
    for (p = &__bss_start__; p < &__bss_end__; ++p) {
        *p = 0u;
    }
    initialise_monitor_handles();
    exit(main());
}

/* A fault ends the run with status 3, which the test reports. */
static void fault_handler(void) {
    exit(3);
}

/* newlib's exit runs the finalisers through _fini, which a crt0 would bring; there is none. */
void _fini(void) {}

__attribute__((section(".vectors"), used)) static void (*const vectors[16])(void) = {
    (void (*)(void))(uintptr_t)&__stack_top, reset_handler, fault_handler, fault_handler,
    fault_handler, fault_handler, fault_handler, 0, 0, 0, 0, fault_handler, 0, 0,
    fault_handler, fault_handler,
};
