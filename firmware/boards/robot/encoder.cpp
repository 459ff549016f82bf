/* Four quadrature encoders, x4 decoding in small interrupts: A channels on INT2-INT5 (any edge),
 * B channels on PCINT0..3. Each interrupt reads both channels of its wheel and steps a 2-bit state
 * machine (state = A << 1 | B): a change of one channel is one count, of both at once (an edge
 * missed) is counted in robot_enc_lost and moves nothing. */
#include <avr/interrupt.h>
#include <avr/io.h>
#include <util/atomic.h>
#include "board.h"
#include "pins.h"
#include "robot.h"

extern "C" {
__attribute__((used)) volatile int32_t robot_enc_count[4];
__attribute__((used)) volatile uint16_t robot_enc_lost;
__attribute__((used)) volatile uint8_t robot_enc_edges[8];
}
static volatile uint8_t enc_state[4];
static volatile uint8_t pcint_last; /* PINB at the last PCINT0 */
static uint8_t edges_seen[8];       /* robot_enc_edges at the last encoder_read */

#define LOST 2
/* [prev << 2 | now]: forward is 00 -> 10 -> 11 -> 01 -> 00 (A leads B) */
static const int8_t QDEC[16] = {0, -1, 1, LOST, 1, 0, LOST, -1, -1, LOST, 0, 1, LOST, 1, -1, 0};

/* Set the external interrupts to any-edge before anything else runs (.init3, before .data/.bss
 * are set up): the reset default is low-level triggering, which simavr 1.6 services with a cycle
 * timer every cycle while the pin is low, even masked (see PINMAP.md). */
extern "C" void robot_extint_edge_mode(void) __attribute__((naked, used, section(".init3")));
void robot_extint_edge_mode(void)
{
    EICRA = _BV(ISC20) | _BV(ISC30); /* INT2, INT3: any edge */
    EICRB = _BV(ISC40) | _BV(ISC50); /* INT4, INT5: any edge */
}

static inline __attribute__((always_inline)) void step(uint8_t w, uint8_t now)
{
    const uint8_t prev = enc_state[w];
    enc_state[w] = now;
    const int8_t d = QDEC[(uint8_t)(prev << 2) | now];
    if (d == LOST) ++robot_enc_lost;
    else if (d != 0) robot_enc_count[w] += d;
}

#define ENC_STATE(w, pa, pb) \
    (uint8_t)((((pa) >> ENC##w##_A_BIT) & 1) << 1 | (((pb) >> ENC##w##_B_BIT) & 1))

ISR(INT2_vect)
{
    ++robot_enc_edges[0];
    step(0, ENC_STATE(0, ENC0_A_PIN, ENC0_B_PIN));
}
ISR(INT3_vect)
{
    ++robot_enc_edges[1];
    step(1, ENC_STATE(1, ENC1_A_PIN, ENC1_B_PIN));
}
ISR(INT4_vect)
{
    ++robot_enc_edges[2];
    step(2, ENC_STATE(2, ENC2_A_PIN, ENC2_B_PIN));
}
ISR(INT5_vect)
{
    ++robot_enc_edges[3];
    step(3, ENC_STATE(3, ENC3_A_PIN, ENC3_B_PIN));
}

void encoder_pcint(uint8_t pins, uint8_t changed)
{
    const uint8_t pd = PIND, pe = PINE;
    if (changed & _BV(ENC0_B_BIT)) {
        ++robot_enc_edges[4];
        step(0, ENC_STATE(0, pd, pins));
    }
    if (changed & _BV(ENC1_B_BIT)) {
        ++robot_enc_edges[5];
        step(1, ENC_STATE(1, pd, pins));
    }
    if (changed & _BV(ENC2_B_BIT)) {
        ++robot_enc_edges[6];
        step(2, ENC_STATE(2, pe, pins));
    }
    if (changed & _BV(ENC3_B_BIT)) {
        ++robot_enc_edges[7];
        step(3, ENC_STATE(3, pe, pins));
    }
}

/* PCINT0 serves the B channels and echo line 2 (PB5): the echo is stamped first, on a path of
 * the same length for both of its edges, so its width carries no decoding time. */
ISR(PCINT0_vect)
{
    const uint8_t pins = PINB;
    const uint8_t changed = (uint8_t)(pins ^ pcint_last);
    pcint_last = pins;
    if (changed & _BV(ECHO2_BIT)) ranger_pcint(pins & _BV(ECHO2_BIT), board_cycles());
    if (changed & ENC_B_MASK) encoder_pcint(pins, changed);
}

void encoder_init(void)
{
    /* inputs with pull-ups (open-collector Hall outputs); written once here, never again (simavr
     * re-raises pulled-up inputs on any later write of the port unless the rig declares them
     * externally driven) */
    DDRD &= (uint8_t)~(_BV(ENC0_A_BIT) | _BV(ENC1_A_BIT));
    PORTD |= _BV(ENC0_A_BIT) | _BV(ENC1_A_BIT);
    DDRE &= (uint8_t)~(_BV(ENC2_A_BIT) | _BV(ENC3_A_BIT));
    PORTE |= _BV(ENC2_A_BIT) | _BV(ENC3_A_BIT);
    DDRB &= (uint8_t)~ENC_B_MASK;
    PORTB |= ENC_B_MASK;
    ATOMIC_BLOCK(ATOMIC_RESTORESTATE)
    {
        const uint8_t pd = PIND, pe = PINE, pb = PINB;
        enc_state[0] = ENC_STATE(0, pd, pb);
        enc_state[1] = ENC_STATE(1, pd, pb);
        enc_state[2] = ENC_STATE(2, pe, pb);
        enc_state[3] = ENC_STATE(3, pe, pb);
        pcint_last = pb;
        EICRA = _BV(ISC20) | _BV(ISC30);
        EICRB = _BV(ISC40) | _BV(ISC50);
        EIFR = _BV(INTF2) | _BV(INTF3) | _BV(INTF4) | _BV(INTF5);
        EIMSK |= _BV(INT2) | _BV(INT3) | _BV(INT4) | _BV(INT5);
        PCMSK0 |= ENC_B_MASK | _BV(ECHO2_BIT);
        PCIFR = _BV(PCIF0);
        PCICR |= _BV(PCIE0);
    }
}

uint8_t encoder_read(int32_t out[4])
{
    uint8_t edges[8];
    ATOMIC_BLOCK(ATOMIC_RESTORESTATE)
    {
        for (uint8_t w = 0; w < 4; ++w) out[w] = robot_enc_count[w];
        for (uint8_t c = 0; c < 8; ++c) edges[c] = robot_enc_edges[c];
    }
    uint8_t fault = 0;
    for (uint8_t w = 0; w < 4; ++w) {
        const uint8_t a = (uint8_t)(edges[w] - edges_seen[w]);
        const uint8_t b = (uint8_t)(edges[w + 4] - edges_seen[w + 4]);
        if ((a >= 4 && b == 0) || (b >= 4 && a == 0)) fault = ROBOT_FAULT_ENC_STUCK;
    }
    for (uint8_t c = 0; c < 8; ++c) edges_seen[c] = edges[c];
    return fault;
}
