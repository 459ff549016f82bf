/* ATmega2560 board on bare avr-libc: USART0 with interrupt-driven rings, Timer1 as the
 * 32-bit cycle counter, idle sleep until there is work for the app, SRAM painting at boot.
 * Shared by the HIL board (board_hil.cpp: sensors over the link) and boards/robot (drivers on
 * pins): each brings its own board_init (calling avr_board_init), motor output and name. */
#include <avr/interrupt.h>
#include <avr/io.h>
#include <avr/sleep.h>
#include <stddef.h>
#include <util/atomic.h>
#include "board.h"
#include "board_avr.h"

#ifndef BAUD
#define BAUD 500000UL
#endif
#define UBRR_VALUE ((F_CPU / (8UL * (BAUD))) - 1UL)
static_assert(F_CPU % (8UL * (BAUD)) == 0, "BAUD is not exact at F_CPU with U2X: use 250000, 500000 or 1000000");

#define RX_RING 256 /* uint8_t indices wrap by themselves */
#define TX_RING 256

/* both rings in one 256-aligned block (one alignment gap, not two): an index is its byte's address'
 * low byte, so the copy loops step the low byte alone */
static volatile uint8_t uart_rings[RX_RING + TX_RING] __attribute__((aligned(256)));
#define rx_buf (uart_rings)
#define tx_buf (uart_rings + RX_RING)
static volatile uint8_t rx_head, rx_tail;
static volatile uint8_t tx_head, tx_tail;
static volatile uint32_t timer1_overflows;
/* set by an ISR when the app has work: rx_wake_at received bytes waiting, the TX ring drained,
 * or a Timer1 overflow (the app's timers); board_idle sleeps until then, so the app runs neither
 * once per byte sent nor once per byte received */
static volatile uint8_t wake_app;
static volatile uint8_t rx_wake_at = 1; /* board_uart_wake_at: bytes in the ring that wake the app */
#define RX_WAKE_MAX 128                 /* wake at half a ring at the latest, whatever the app asked */

#define STACK_PAINT 0xA5
extern uint8_t __heap_start; /* end of .bss and .noinit (linker): the bottom of the free SRAM */
extern uint8_t __data_start;
extern uint8_t __bss_end;
/* lowest byte of the free SRAM known to be used (RAMEND + 1: none yet); only ever goes down */
static const uint8_t *stack_low_mark = (const uint8_t *)RAMEND + 1;
/* The scan in passes of SCAN_CHUNK bytes, one chunk per Timer1 overflow (4.096 ms), done in
 * board_idle: scan_next is the next byte of the pass in progress (NULL: none). A report starts a
 * pass when none runs; the very first report scans everything at once. */
#define SCAN_CHUNK 128
static const uint8_t *scan_next;
static uint8_t scanned_once;
static volatile uint8_t scan_due; /* set by the Timer1 overflow: one chunk may run */

/* Paint the whole free SRAM, __heap_start up to RAMEND, with STACK_PAINT before anything runs
 * (the standard way): .init1 comes before the stack pointer is set (.init2) and before .data and
 * .bss are set up (.init4), and nothing is on the stack yet. Naked: no prologue, no stack use.
 * .noinit (below __heap_start) keeps the boot counter. */
extern "C" void board_paint_sram(void) __attribute__((naked, used, section(".init1")));
void board_paint_sram(void)
{
    asm volatile("ldi r30, lo8(__heap_start)\n\t"
                 "ldi r31, hi8(__heap_start)\n\t"
                 "ldi r24, %[paint]\n\t"
                 "ldi r25, hi8(%[end])\n\t"
                 "1: st Z+, r24\n\t"
                 "cpi r30, lo8(%[end])\n\t"
                 "cpc r31, r25\n\t"
                 "brne 1b\n\t" ::[paint] "M"(STACK_PAINT), [end] "i"(RAMEND + 1));
}

/* survives a reset (not a power cycle): a magic tells stale from random SRAM */
static uint32_t boot_magic __attribute__((section(".noinit")));
static uint32_t boot_counter __attribute__((section(".noinit")));
static const uint32_t BOOT_MAGIC = 0x4D48494CUL; /* "MHIL" */

/* The two UART interrupts by hand: they run once per byte, and avr-gcc's ISR saves r0, r1, RAMPZ
 * and registers these do not need (about 20 cycles a byte each). The rings are 256-aligned, so a
 * byte's address is the ring's high byte and its index (no add), and each saves three registers
 * and SREG. What they do, in C:
 *   RX:   status = UCSR0A; c = UDR0; if (status & (FE0 | DOR0)) return;   (drop; the CRC will tell)
 *         rx_buf[rx_head] = c;  (the slot at the head is never one the app reads)
 *         next = rx_head + 1; if (next != rx_tail) rx_head = next;         (full: dropped)
 *         if ((uint8_t)(next - rx_tail) >= rx_wake_at) wake_app = 1;      (the app's bytes are in)
 *   UDRE: if (tx_head == tx_tail) { UCSR0B &= ~UDRIE0; wake_app = 1; return; }   (room again)
 *         UDR0 = tx_buf[tx_tail]; tx_tail = tx_tail + 1;                       */
#define MH_ISR_ENTER "push r24\n\tin r24, __SREG__\n\tpush r24\n\tpush r30\n\tpush r31\n\t"
#define MH_ISR_LEAVE "pop r31\n\tpop r30\n\tpop r24\n\tout __SREG__, r24\n\tpop r24\n\treti\n\t"

/* the RX-interrupt cost fault (core/fault_inject.h): N x 3 cycles more per received byte */
#ifdef MH_FAULT_RX_ISR_LOOPS
#define MH_STR2(x) #x
#define MH_STR(x) MH_STR2(x)
#define MH_RX_ISR_FAULT "ldi r24, " MH_STR(MH_FAULT_RX_ISR_LOOPS) "\n\t2:\n\tdec r24\n\tbrne 2b\n\t"
#else
#define MH_RX_ISR_FAULT ""
#endif

ISR(USART0_RX_vect, ISR_NAKED)
{
    asm volatile(MH_ISR_ENTER MH_RX_ISR_FAULT
                 "lds r24, %[ucsra]\n\t"
                 "andi r24, %[err]\n\t"
                 "lds r24, %[udr]\n\t" /* read in any case: it clears the interrupt */
                 "brne 3f\n\t"
                 "lds r30, %[head]\n\t"
                 "ldi r31, hi8(%[buf])\n\t"
                 "st Z, r24\n\t"
                 "lds r24, %[tail]\n\t"
                 "inc r30\n\t"
                 "cp r30, r24\n\t"
                 "breq 3f\n\t" /* full: dropped, and half a ring woke the app long ago */
                 "sts %[head], r30\n\t"
                 "sub r30, r24\n\t"
                 "lds r24, %[at]\n\t"
                 "cp r30, r24\n\t"
                 "brlo 3f\n\t"
                 "ldi r24, 1\n\t"
                 "sts %[wake], r24\n\t"
                 "3:\n\t" MH_ISR_LEAVE
                 ::[ucsra] "n"(_SFR_MEM_ADDR(UCSR0A)), [udr] "n"(_SFR_MEM_ADDR(UDR0)),
                 [err] "M"(_BV(FE0) | _BV(DOR0)), [head] "i"(&rx_head), [tail] "i"(&rx_tail), [buf] "i"(rx_buf),
                 [at] "i"(&rx_wake_at), [wake] "i"(&wake_app));
}

ISR(USART0_UDRE_vect, ISR_NAKED)
{
    asm volatile(MH_ISR_ENTER
                 "lds r30, %[tail]\n\t"
                 "lds r24, %[head]\n\t"
                 "cp r30, r24\n\t"
                 "breq 1f\n\t"
                 "ldi r31, hi8(%[buf])\n\t"
                 "ld r24, Z\n\t"
                 "sts %[udr], r24\n\t"
                 "inc r30\n\t"
                 "sts %[tail], r30\n\t"
                 MH_ISR_LEAVE /* the leave twice: no jump over the drained case */
                 "1: lds r24, %[ucsrb]\n\t"
                 "andi r24, %[no_udrie]\n\t"
                 "sts %[ucsrb], r24\n\t"
                 "ldi r24, 1\n\t"
                 "sts %[wake], r24\n\t"
                 MH_ISR_LEAVE
                 ::[udr] "n"(_SFR_MEM_ADDR(UDR0)), [ucsrb] "n"(_SFR_MEM_ADDR(UCSR0B)),
                 [no_udrie] "M"(0xFF & ~_BV(UDRIE0)), [head] "i"(&tx_head), [tail] "i"(&tx_tail), [buf] "i"(tx_buf),
                 [wake] "i"(&wake_app));
}
#undef MH_ISR_ENTER
#undef MH_ISR_LEAVE

ISR(TIMER1_OVF_vect)
{
    ++timer1_overflows;
    scan_due = 1;
    wake_app = 1;
}

static void scan_chunk(void);

void avr_board_init(void)
{
    cli();
    if (boot_magic == BOOT_MAGIC) ++boot_counter;
    else {
        boot_magic = BOOT_MAGIC;
        boot_counter = 1;
    }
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

uint8_t board_uart_read_n(uint8_t *out, uint8_t n)
{
    const uint8_t tail = rx_tail;
    const uint8_t avail = (uint8_t)(rx_head - tail);
    if (n > avail) n = avail;
    if (n == 0) return 0;
    /* 8 cycles a byte (gcc's loop took about 15): the ring is 256-aligned, so stepping the low
     * byte of X alone wraps it */
    const volatile uint8_t *src = rx_buf + tail;
    uint8_t left = n;
    asm volatile("1: ld __tmp_reg__, X\n\t"
                 "inc %A[src]\n\t"
                 "st Z+, __tmp_reg__\n\t"
                 "dec %[left]\n\t"
                 "brne 1b\n\t"
                 : [src] "+x"(src), "+z"(out), [left] "+r"(left)
                 :
                 : "memory");
    rx_tail = (uint8_t)(tail + n); /* once: the interrupt sees the room when all are copied */
    return n;
}

void board_uart_wake_at(uint16_t n)
{
    const uint8_t at = n == 0 ? 1 : n > RX_WAKE_MAX ? RX_WAKE_MAX : (uint8_t)n;
    ATOMIC_BLOCK(ATOMIC_RESTORESTATE)
    {
        rx_wake_at = at;
        if ((uint8_t)(rx_head - rx_tail) >= at) wake_app = 1; /* they came before the limit was set */
    }
}

uint16_t board_uart_tx_free(void) { return (uint16_t)(TX_RING - 1 - (uint8_t)(tx_head - tx_tail)); }

void board_uart_write(const uint8_t *data, uint16_t n)
{
    /* as many bytes as there is room for at a time, 8 cycles a byte (gcc's loop took about 20;
     * the ring is 256-aligned like the RX ring), published once, then the UDRE interrupt on */
    while (n != 0) {
        const uint8_t head = tx_head;
        const uint8_t room = (uint8_t)(tx_tail - head - 1);
        if (room == 0) {
            UCSR0B |= _BV(UDRIE0); /* ring full: the UDRE interrupt drains it (interrupts are on here) */
            continue;
        }
        const uint8_t k = n < room ? (uint8_t)n : room;
        volatile uint8_t *dst = tx_buf + head;
        uint8_t left = k;
        asm volatile("1: ld __tmp_reg__, Z+\n\t"
                     "st X, __tmp_reg__\n\t"
                     "inc %A[dst]\n\t"
                     "dec %[left]\n\t"
                     "brne 1b\n\t"
                     : [dst] "+x"(dst), "+z"(data), [left] "+r"(left)
                     :
                     : "memory");
        tx_head = (uint8_t)(head + k);
        n = (uint16_t)(n - k);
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

void board_idle(void)
{
    /* sleep through TX byte interrupts; return when an ISR flagged work (a received byte,
     * TX ring drained, Timer1 overflow every 4.096 ms) */
    if (scan_due) {
        scan_due = 0;
        scan_chunk(); /* interrupts stay on: about 600 cycles */
    }
    /* sleep enabled once around the loop: a byte that does not wake the app costs the check alone */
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

/** The first byte at or after p that is not STACK_PAINT, looking at most n bytes (p + n: none).
 *  8 bytes per loop in assembly (ld + cpse, 4.5 cycles a byte; gcc's C took about 8). */
static const uint8_t *first_unpainted(const uint8_t *p, uint16_t n)
{
    uint16_t blocks = n >> 3;
    if (blocks != 0) {
#define MH_PAINT_CHECK "ld __tmp_reg__, Z+\n\tcpse __tmp_reg__, %[paint]\n\trjmp 2f\n\t"
        asm volatile("1:\n\t" MH_PAINT_CHECK MH_PAINT_CHECK MH_PAINT_CHECK MH_PAINT_CHECK MH_PAINT_CHECK
                     MH_PAINT_CHECK MH_PAINT_CHECK MH_PAINT_CHECK
                     "sbiw %[blocks], 1\n\t"
                     "brne 1b\n\t"
                     "rjmp 3f\n\t"
                     "2: sbiw r30, 1\n\t" /* back onto the byte that differs */
                     "3:\n\t"
                     : "+z"(p), [blocks] "+w"(blocks)
                     : [paint] "r"((uint8_t)STACK_PAINT));
#undef MH_PAINT_CHECK
        if (blocks != 0) return p; /* stopped inside a block */
    }
    for (uint8_t rest = (uint8_t)(n & 7); rest > 0 && *p == STACK_PAINT; --rest) ++p;
    return p;
}

/* One chunk of the pass in progress: from the bottom of the free SRAM up to the first byte that
 * is no longer paint, at most up to the mark (everything above it is known used). */
static void scan_chunk(void)
{
    const uint8_t *p = scan_next;
    if (p == NULL) return;
    const uint16_t left = (uint16_t)(stack_low_mark - p);
    const uint16_t n = left < SCAN_CHUNK ? left : SCAN_CHUNK;
    const uint8_t *q = first_unpainted(p, n);
    if (q < p + n) stack_low_mark = q;      /* found the lowest used byte: the pass is over */
    scan_next = q < p + n || n == left ? NULL : p + n;
}

uint16_t board_stack_high_water(void)
{
    /* Every byte ever written counts, also one alone under a big untouched local array. The scan
     * costs about 4.5 cycles per never-used byte (~27k cycles for the ~6 KB of this build): the
     * first report scans at once, after that passes run in 128-byte chunks, one per Timer1
     * overflow (~600 cycles each; a pass over 6 KB takes ~48 overflows, ~200 ms), and a report
     * returns the mark as it stands. Lag: a byte first used at address a shows once the pass
     * running then (or the next one) has passed a: at most two passes, ~400 ms. */
    const uint8_t *const bottom = &__heap_start;
    if (!scanned_once) {
        scanned_once = 1;
        stack_low_mark = first_unpainted(bottom, (uint16_t)(stack_low_mark - bottom));
    } else if (scan_next == NULL) {
        scan_next = bottom;
    }
    return (uint16_t)((const uint8_t *)RAMEND + 1 - stack_low_mark);
}

uint16_t board_sram_static(void) { return (uint16_t)(&__bss_end - &__data_start); }

uint32_t board_boot_count(void) { return boot_counter; }
