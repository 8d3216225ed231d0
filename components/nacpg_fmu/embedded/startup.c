/* Reset and vector table for a Cortex-M4F (QEMU's mps2-an386; mps2_an386.ld places it at 0):
 * copy .data, zero .bss, paint the stack for its high-water mark, turn the FPU on, run main. */
#include <stdint.h>

#include "startup.h"

extern uint32_t _data_start, _data_end, _data_load, _bss_start, _bss_end, _stack_bottom, _stack_top;

int main(void);

/* An unexpected exception: stop here, where a debugger shows it. */
static void fault_handler(void) {
    for (;;) {
    }
}

/* The firmware's tick; a program without one (libm_probe.c) never enables SysTick. */
void systick_handler(void) __attribute__((weak, alias("fault_handler")));

void reset_handler(void);

/* Cortex-M system exceptions; external interrupts are unused, so the table ends at SysTick. */
__attribute__((section(".vectors"), used)) static void (*const VECTORS[16])(void) = {
    (void (*)(void))&_stack_top, /* initial MSP */
    reset_handler,
    fault_handler, /* NMI */
    fault_handler, /* HardFault */
    fault_handler, /* MemManage */
    fault_handler, /* BusFault */
    fault_handler, /* UsageFault */
    0,
    0,
    0,
    0,
    fault_handler, /* SVCall */
    fault_handler, /* DebugMonitor */
    0,
    fault_handler, /* PendSV */
    systick_handler,
};

#define CPACR (*(volatile uint32_t *)0xE000ED88u)

void reset_handler(void) {
    const uint32_t *load = &_data_load;
    for (uint32_t *word = &_data_start; word < &_data_end; word++) {
        *word = *load++;
    }
    for (uint32_t *word = &_bss_start; word < &_bss_end; word++) {
        *word = 0;
    }
    uint32_t *sp;
    __asm__ volatile("mov %0, sp" : "=r"(sp));
    for (uint32_t *word = &_stack_bottom; word < sp - 16; word++) { /* below this frame */
        *word = STACK_PAINT;
    }
    CPACR |= 0xFu << 20; /* CP10 and CP11: the FPU, full access */
    __asm__ volatile("dsb\n\tisb" ::: "memory");
    main();
    for (;;) {
    }
}

unsigned long stack_reserved(void) { return (unsigned long)((&_stack_top - &_stack_bottom) * sizeof(uint32_t)); }

unsigned long stack_high_water(void) {
    const uint32_t *word = &_stack_bottom;
    while (word < &_stack_top && *word == STACK_PAINT) {
        word++;
    }
    return (unsigned long)((&_stack_top - word) * sizeof(uint32_t));
}
