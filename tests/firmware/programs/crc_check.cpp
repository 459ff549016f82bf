/* CRC check firmware: the AVR build's MAVLink CRC (crc_accumulate from core/mavlink_cfg.h, the table
 * of core/crc_table.cpp) beside the generated C's formula, on bytes from the host.
 * Protocol on USART0 (500000 baud, polled): the host sends u8 n then n bytes (n = 0: 256); the
 * firmware answers 'c', u16 CRC (fast), u16 CRC (generated C's formula), u32 cycles (fast), u32
 * cycles (formula), little-endian. Cycles: Timer1 at prescaler 1 around crc_calculate's loop. */
#include <avr/io.h>
#include <stdint.h>
#include "mavlink_cfg.h"

static uint8_t rx(void)
{
    while (!(UCSR0A & _BV(RXC0))) {
    }
    return UDR0;
}

static void tx(uint8_t c)
{
    while (!(UCSR0A & _BV(UDRE0))) {
    }
    UDR0 = c;
}

static void tx_le(uint32_t v, uint8_t n)
{
    for (uint8_t i = 0; i < n; ++i) tx((uint8_t)(v >> (8 * i)));
}

/* the generated C's crc_accumulate (checksum.h without HAVE_CRC_ACCUMULATE) */
static inline void crc_formula(uint8_t data, uint16_t *acc)
{
    uint8_t tmp = data ^ (uint8_t)(*acc & 0xff);
    tmp ^= (tmp << 4);
    *acc = (*acc >> 8) ^ (tmp << 8) ^ (tmp << 3) ^ (tmp >> 4);
}

static uint8_t buf[256];

int main(void)
{
    UCSR0A = _BV(U2X0); /* before UBRR (simavr fixes the byte time when UBRR is written) */
    UBRR0 = 3;          /* 500000 baud at 16 MHz with U2X */
    UCSR0C = _BV(UCSZ01) | _BV(UCSZ00);
    UCSR0B = _BV(RXEN0) | _BV(TXEN0);
    TCCR1A = 0;
    TCCR1B = _BV(CS10);
    const char *ready = "ready\n";
    while (*ready) tx((uint8_t)*ready++);
    for (;;) {
        const uint8_t n8 = rx();
        const uint16_t n = n8 ? n8 : 256;
        for (uint16_t i = 0; i < n; ++i) buf[i] = rx();
        TCNT1 = 0;
        const uint16_t fast = crc_calculate(buf, n);
        const uint16_t t_fast = TCNT1;
        TCNT1 = 0;
        uint16_t formula = X25_INIT_CRC;
        for (uint16_t i = 0; i < n; ++i) crc_formula(buf[i], &formula);
        const uint16_t t_formula = TCNT1;
        tx('c');
        tx_le(fast, 2);
        tx_le(formula, 2);
        tx_le(t_fast, 4);
        tx_le(t_formula, 4);
    }
}
