/* QEMU's mps2-an386 (Cortex-M4F): code at 0x00000000, data at 0x20000000. The lengths are an
 * STM32F4-class part's (512 KiB flash, 128 KiB RAM), so the link fails if the firmware would not
 * fit one; the board itself has 4 MiB of each. */
MEMORY
{
    FLASH (rx) : ORIGIN = 0x00000000, LENGTH = 512K
    RAM (rwx)  : ORIGIN = 0x20000000, LENGTH = 128K
}

STACK_SIZE = DEFINED(STACK_SIZE) ? STACK_SIZE : 0x1000;

ENTRY(reset_handler)

SECTIONS
{
    .text :
    {
        KEEP(*(.vectors))
        *(.text*)
        *(.rodata*)
        . = ALIGN(4);
    } > FLASH

    .ARM.exidx : { *(.ARM.exidx*) } > FLASH

    .data : ALIGN(8)
    {
        _data_start = .;
        *(.data*)
        . = ALIGN(8);
        _data_end = .;
    } > RAM AT > FLASH
    _data_load = LOADADDR(.data);

    .bss (NOLOAD) : ALIGN(8)
    {
        _bss_start = .;
        *(.bss*)
        *(COMMON)
        . = ALIGN(8);
        _bss_end = .;
    } > RAM

    /* The only stack (MSP: main and the interrupts); no heap: nothing defines end or _end. */
    .stack (NOLOAD) : ALIGN(8)
    {
        _stack_bottom = .;
        . += STACK_SIZE;
        _stack_top = .;
    } > RAM
}
