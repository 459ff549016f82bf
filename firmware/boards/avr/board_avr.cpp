/* ATmega2560 board on bare avr-libc: USART0 with interrupt-driven rings, Timer1 as the
 * 32-bit cycle counter, idle sleep until there is work for the app, stack painting. */
#include <avr/interrupt.h>
#include <avr/io.h>
#include <avr/sleep.h>
#include <util/atomic.h>
#include "board.h"

#ifndef BAUD
#define BAUD 500000UL
#endif
#define UBRR_VALUE ((F_CPU / (8UL * (BAUD))) - 1UL)
static_assert(F_CPU % (8UL * (BAUD)) == 0, "BAUD is not exact at F_CPU with U2X: use 250000, 500000 or 1000000");

#define RX_RING 256 /* uint8_t indices wrap by themselves */
#define TX_RING 256

static volatile uint8_t rx_buf[RX_RING];
static volatile uint8_t rx_head, rx_tail;
static volatile uint8_t tx_buf[TX_RING];
static volatile uint8_t tx_head, tx_tail;
static volatile uint32_t timer1_overflows;
/* set by an ISR when the app has work: a received byte, the TX ring drained, or a Timer1
 * overflow (the app's timers); board_idle sleeps until then, so the app does not run once
 * per byte sent */
static volatile uint8_t wake_app;

static const uint8_t STACK_PAINT = 0xA5;
extern uint8_t __heap_start; /* end of .bss (linker) */
extern uint8_t __data_start;
extern uint8_t __bss_end;
static uint8_t *stack_low_mark;

/* survives a reset (not a power cycle): a magic tells stale from random SRAM */
static uint32_t boot_magic __attribute__((section(".noinit")));
static uint32_t boot_counter __attribute__((section(".noinit")));
static const uint32_t BOOT_MAGIC = 0x4D48494CUL; /* "MHIL" */

ISR(USART0_RX_vect)
{
    const uint8_t status = UCSR0A;
    const uint8_t c = UDR0;
    if (status & (_BV(FE0) | _BV(DOR0))) return; /* framing error / overrun: drop, CRC will tell */
    const uint8_t next = (uint8_t)(rx_head + 1);
    if (next != rx_tail) {
        rx_buf[rx_head] = c;
        rx_head = next;
    }
    wake_app = 1;
}

ISR(USART0_UDRE_vect)
{
    if (tx_head == tx_tail) {
        UCSR0B &= (uint8_t)~_BV(UDRIE0);
        wake_app = 1; /* room again: a waiting PARAM_VALUE list can go on */
        return;
    }
    UDR0 = tx_buf[tx_tail];
    tx_tail = (uint8_t)(tx_tail + 1);
}

ISR(TIMER1_OVF_vect)
{
    ++timer1_overflows;
    wake_app = 1;
}

static void paint_stack(void)
{
    uint8_t here;
    for (uint8_t *p = &__heap_start; p < &here - 32; ++p) *p = STACK_PAINT;
    stack_low_mark = &here - 32;
}

void board_init(void)
{
    cli();
    if (boot_magic == BOOT_MAGIC) ++boot_counter;
    else {
        boot_magic = BOOT_MAGIC;
        boot_counter = 1;
    }
    paint_stack();
    UCSR0A = _BV(U2X0); /* before UBRR: simavr fixes the byte time when UBRR is written */
    UBRR0 = (uint16_t)UBRR_VALUE;
    UCSR0C = _BV(UCSZ01) | _BV(UCSZ00); /* 8N1 */
    UCSR0B = _BV(RXEN0) | _BV(TXEN0) | _BV(RXCIE0);
    TCCR1A = 0;
    TCCR1B = _BV(CS10); /* prescaler 1: one tick per CPU cycle */
    TCNT1 = 0;
    TIMSK1 = _BV(TOIE1);
    set_sleep_mode(SLEEP_MODE_IDLE);
    sei();
}

uint16_t board_uart_available(void) { return (uint8_t)(rx_head - rx_tail); }

uint8_t board_uart_read(uint8_t *out)
{
    if (rx_head == rx_tail) return 0;
    *out = rx_buf[rx_tail];
    rx_tail = (uint8_t)(rx_tail + 1);
    return 1;
}

uint16_t board_uart_tx_free(void) { return (uint16_t)(TX_RING - 1 - (uint8_t)(tx_head - tx_tail)); }

void board_uart_write(const uint8_t *data, uint16_t n)
{
    for (uint16_t i = 0; i < n; ++i) {
        const uint8_t next = (uint8_t)(tx_head + 1);
        while (next == tx_tail) {
            /* ring full: the UDRE interrupt drains it (interrupts are on in the main loop) */
        }
        tx_buf[tx_head] = data[i];
        tx_head = next;
        UCSR0B |= _BV(UDRIE0);
    }
}

uint32_t board_cycles(void)
{
    uint32_t ovf;
    uint16_t t;
    ATOMIC_BLOCK(ATOMIC_RESTORESTATE)
    {
        ovf = timer1_overflows;
        t = TCNT1;
        if ((TIFR1 & _BV(TOV1)) && t < 0x8000u) ++ovf; /* overflow pending, not yet counted */
    }
    return (ovf << 16) | t;
}

uint32_t board_micros(void)
{
    uint32_t ovf;
    uint16_t t;
    ATOMIC_BLOCK(ATOMIC_RESTORESTATE)
    {
        ovf = timer1_overflows;
        t = TCNT1;
        if ((TIFR1 & _BV(TOV1)) && t < 0x8000u) ++ovf;
    }
    /* ovf * 4096 + t / 16 (65536 cycles = 4096 us at 16 MHz), in 16-bit halves: a 32-bit shift by 12
     * is a 12-step loop on the AVR, and this runs on every loop iteration */
    const uint16_t lo = (uint16_t)((uint16_t)ovf << 12) | (uint16_t)(t >> 4);
    const uint16_t hi = (uint16_t)(ovf >> 4);
    return ((uint32_t)hi << 16) | lo;
}

uint32_t board_cycle_hz(void) { return F_CPU; }

void board_motor_out(const float torque[4])
{
    (void)torque; /* HIL: torques go to the rig over the link; no motor driver is wired */
}

void board_idle(void)
{
    /* sleep through TX byte interrupts; return when an ISR flagged work (a received byte,
     * TX ring drained, Timer1 overflow every 4.096 ms) */
    cli();
    while (!wake_app) {
        sleep_enable();
        sei(); /* sei's one-instruction delay: no interrupt slips in before the sleep */
        sleep_cpu();
        sleep_disable();
        cli();
    }
    wake_app = 0;
    sei();
}

uint16_t board_stack_high_water(void)
{
    /* walk down from the last mark while bytes are no longer paint (two in a row end it) */
    uint8_t *p = stack_low_mark;
    while (p > &__heap_start + 1 && !(p[-1] == STACK_PAINT && p[-2] == STACK_PAINT)) --p;
    stack_low_mark = p;
    return (uint16_t)((uint8_t *)RAMEND - p + 1);
}

uint16_t board_sram_static(void) { return (uint16_t)(&__bss_end - &__data_start); }

uint32_t board_boot_count(void) { return boot_counter; }

void board_sensor_time(uint32_t time_us) { (void)time_us; }

uint8_t board_should_exit(void) { return 0; }

const char *board_name(void) { return "avr"; }
