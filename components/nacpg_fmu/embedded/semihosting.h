/* ARM semihosting (the "bkpt 0xAB" calls QEMU answers with -semihosting-config enable=on):
 * console output and exit with a status. On a real board without a debugger attached a
 * semihosting call stops the core (a HardFault); see README.md for what to put in their place. */
#ifndef NACPG_EMBEDDED_SEMIHOSTING_H
#define NACPG_EMBEDDED_SEMIHOSTING_H

/* Write the 0-terminated `text` to the host's console. */
void semihosting_write(const char *text);

/* End the program with `status` (0: success); does not return. */
void semihosting_exit(int status) __attribute__((noreturn));

#endif
