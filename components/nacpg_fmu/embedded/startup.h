/* What startup.c offers the firmware: the stack it reserved and how much of it was used. */
#ifndef NACPG_EMBEDDED_STARTUP_H
#define NACPG_EMBEDDED_STARTUP_H

#define STACK_PAINT 0x5AA5C33Cu /* the stack's words hold this until something writes them */

/* The bytes of the stack (mps2_an386.ld's STACK_SIZE). */
unsigned long stack_reserved(void);

/* The most stack bytes used since reset: those below the top no longer painted. */
unsigned long stack_high_water(void);

#endif
