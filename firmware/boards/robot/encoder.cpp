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

/* The encoder interrupts by hand, as boards/avr's UART ones: avr-gcc's ISR saved 14 registers for
 * these few lines (about 95 cycles an edge; these take about 60). What each does, in C:
 *   ++edges[ch]; now = A << 1 | B (both read from their PIN registers); prev = state[w]; state[w] = now;
 *   d = QDEC[prev << 2 | now]; if (d == LOST) ++lost; else count[w] += d;   (d = 0: nothing)
 * MH_ENC_STEP expects the new state in r25 and the wheel's addresses as operands; uses r24, r30, r31. */
#define MH_ENC_PUSH "push r24\n\tin r24, __SREG__\n\tpush r24\n\tpush r25\n\tpush r30\n\tpush r31\n\t"
#define MH_ENC_POP "pop r31\n\tpop r30\n\tpop r25\n\tpop r24\n\tout __SREG__, r24\n\tpop r24\n\t"
#define MH_ENC_STEP(L)                                                                              \
    "lds r30, %[state]\n\t"                                                                         \
    "sts %[state], r25\n\t"                                                                         \
    "lsl r30\n\tlsl r30\n\tor r30, r25\n\t"                                                         \
    "ldi r31, 0\n\tsubi r30, lo8(-(%[tab]))\n\tsbci r31, hi8(-(%[tab]))\n\t"                        \
    "ld r24, Z\n\t"                                                                                 \
    "tst r24\n\tbreq " L "f\n\t"                                                                    \
    "cpi r24, 2\n\tbreq 7" L "f\n\t"                                                                \
    "ldi r25, 0\n\tsbrc r24, 7\n\tldi r25, 0xFF\n\t"                                                \
    "lds r30, %[cnt]\n\tadd r30, r24\n\tsts %[cnt], r30\n\t" /* lds/sts keep the carry */          \
    "lds r30, %[cnt]+1\n\tadc r30, r25\n\tsts %[cnt]+1, r30\n\t"                                    \
    "lds r30, %[cnt]+2\n\tadc r30, r25\n\tsts %[cnt]+2, r30\n\t"                                    \
    "lds r30, %[cnt]+3\n\tadc r30, r25\n\tsts %[cnt]+3, r30\n\t"                                    \
    "rjmp " L "f\n\t"                                                                               \
    "7" L ": lds r24, %[lost]\n\tsubi r24, 0xFF\n\tsts %[lost], r24\n\t"                             \
    "lds r24, %[lost]+1\n\tsbci r24, 0xFF\n\tsts %[lost]+1, r24\n\t" L ":\n\t"
#define MH_ENC_EDGES "lds r24, %[edges]\n\tinc r24\n\tsts %[edges], r24\n\t"
#define MH_ENC_OPS(w, ch)                                                                          \
    [state] "i"(&enc_state[w]), [tab] "i"(QDEC), [cnt] "i"(&robot_enc_count[w]),                   \
        [lost] "i"(&robot_enc_lost), [edges] "i"(&robot_enc_edges[ch])

/* A edge of wheel w: both channels from their pins */
#define MH_ENC_A_ISR(vect, w)                                                                      \
    ISR(vect, ISR_NAKED)                                                                            \
    {                                                                                               \
        asm volatile(MH_ENC_PUSH MH_ENC_EDGES                                                       \
                     "ldi r25, 0\n\tsbic %[pina], %[abit]\n\tldi r25, 2\n\t"                        \
                     "sbic %[pinb], %[bbit]\n\tori r25, 1\n\t" MH_ENC_STEP("1") MH_ENC_POP "reti\n\t" \
                     ::MH_ENC_OPS(w, w),                                                            \
                     [pina] "I"(_SFR_IO_ADDR(ENC##w##_A_PIN)), [abit] "I"(ENC##w##_A_BIT),          \
                     [pinb] "I"(_SFR_IO_ADDR(ENC##w##_B_PIN)), [bbit] "I"(ENC##w##_B_BIT));          \
    }
MH_ENC_A_ISR(INT2_vect, 0)
MH_ENC_A_ISR(INT3_vect, 1)
MH_ENC_A_ISR(INT4_vect, 2)
MH_ENC_A_ISR(INT5_vect, 3)

/* Echo line 2 changed (the slow path of PCINT0, a few times per ping): stamped first thing. */
extern "C" __attribute__((used, noinline)) void robot_echo2_edge(uint8_t level)
{
    ranger_pcint(level, board_cycles());
}

/* PCINT0 serves the B channels and echo line 2 (PB5). The echo is checked first, on a path of the same
 * length for both of its edges, so its stamp carries no decoding time; then each B channel that
 * changed steps its wheel (r23 = PINB at entry, r22 = the bits that changed since the last PCINT0). */
#define MH_ENC_B(w, L)                                                                             \
    "sbrs r22, %[b" #w "]\n\trjmp 6" L "f\n\t" MH_ENC_EDGES                                         \
    "ldi r25, 0\n\tsbic %[pina" #w "], %[abit" #w "]\n\tldi r25, 2\n\t"                              \
    "sbrc r23, %[b" #w "]\n\tori r25, 1\n\t" MH_ENC_STEP(L) "6" L ":\n\t"

ISR(PCINT0_vect, ISR_NAKED)
{
    asm volatile(MH_ENC_PUSH "push r22\n\tpush r23\n\t"
                 "in r23, %[pinb]\n\t"
                 "lds r22, %[last]\n\t"
                 "sts %[last], r23\n\t"
                 "eor r22, r23\n\t"
                 "sbrs r22, %[echo]\n\t"
                 "rjmp 5f\n\t"
                 /* slow path: a C call, so every call-clobbered register is saved */
                 "push r0\n\tpush r1\n\tpush r18\n\tpush r19\n\tpush r20\n\tpush r21\n\t"
                 "push r26\n\tpush r27\n\tpush r22\n\tpush r23\n\t"
                 "clr r1\n\t"
                 "mov r24, r23\n\tandi r24, %[echo_mask]\n\t"
                 "call robot_echo2_edge\n\t"
                 "pop r23\n\tpop r22\n\tpop r27\n\tpop r26\n\t"
                 "pop r21\n\tpop r20\n\tpop r19\n\tpop r18\n\tpop r1\n\tpop r0\n\t"
                 "5:\n\t"
                 ::[pinb] "I"(_SFR_IO_ADDR(PINB)), [last] "i"(&pcint_last), [echo] "I"(ECHO2_BIT),
                 [echo_mask] "M"(_BV(ECHO2_BIT)));
    asm volatile(MH_ENC_B(0, "1")::MH_ENC_OPS(0, 4), [b0] "I"(ENC0_B_BIT),
                 [pina0] "I"(_SFR_IO_ADDR(ENC0_A_PIN)), [abit0] "I"(ENC0_A_BIT));
    asm volatile(MH_ENC_B(1, "2")::MH_ENC_OPS(1, 5), [b1] "I"(ENC1_B_BIT),
                 [pina1] "I"(_SFR_IO_ADDR(ENC1_A_PIN)), [abit1] "I"(ENC1_A_BIT));
    asm volatile(MH_ENC_B(2, "3")::MH_ENC_OPS(2, 6), [b2] "I"(ENC2_B_BIT),
                 [pina2] "I"(_SFR_IO_ADDR(ENC2_A_PIN)), [abit2] "I"(ENC2_A_BIT));
    asm volatile(MH_ENC_B(3, "4")::MH_ENC_OPS(3, 7), [b3] "I"(ENC3_B_BIT),
                 [pina3] "I"(_SFR_IO_ADDR(ENC3_A_PIN)), [abit3] "I"(ENC3_A_BIT));
    asm volatile("pop r23\n\tpop r22\n\t" MH_ENC_POP "reti\n\t");
}
#undef MH_ENC_PUSH
#undef MH_ENC_POP
#undef MH_ENC_STEP
#undef MH_ENC_EDGES
#undef MH_ENC_OPS
#undef MH_ENC_A_ISR
#undef MH_ENC_B

#define ENC_STATE(w, pa, pb) \
    (uint8_t)((((pa) >> ENC##w##_A_BIT) & 1) << 1 | (((pb) >> ENC##w##_B_BIT) & 1))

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

/* A channel that moved STUCK_EDGES times while the other did not move at all (over any number of
 * periods: a slow wheel makes few edges per period) is stuck: in quadrature the two alternate. */
#define STUCK_EDGES 8
static uint8_t alone[8]; /* edges of channel c since the last edge of its wheel's other channel */

uint8_t encoder_read(int32_t out[4])
{
    uint8_t edges[8];
    ATOMIC_BLOCK(ATOMIC_RESTORESTATE)
    {
        for (uint8_t w = 0; w < 4; ++w) out[w] = robot_enc_count[w];
        for (uint8_t c = 0; c < 8; ++c) edges[c] = robot_enc_edges[c];
    }
#ifdef MH_FAULT_ENC_LOSE_ONE_IN /* a driver that loses one count in N (core/fault_inject.h's list) */
    for (uint8_t w = 0; w < 4; ++w) out[w] -= out[w] / (MH_FAULT_ENC_LOSE_ONE_IN);
#endif
    uint8_t fault = 0;
    for (uint8_t w = 0; w < 4; ++w) {
        const uint8_t a = (uint8_t)(edges[w] - edges_seen[w]);
        const uint8_t b = (uint8_t)(edges[w + 4] - edges_seen[w + 4]);
        if (a != 0 && b != 0) alone[w] = alone[w + 4] = 0;
        else if (a != 0) alone[w] = (uint8_t)(alone[w] + a > 250 ? 250 : alone[w] + a), alone[w + 4] = 0;
        else if (b != 0) alone[w + 4] = (uint8_t)(alone[w + 4] + b > 250 ? 250 : alone[w + 4] + b), alone[w] = 0;
        if (alone[w] >= STUCK_EDGES || alone[w + 4] >= STUCK_EDGES) fault = ROBOT_FAULT_ENC_STUCK;
    }
    for (uint8_t c = 0; c < 8; ++c) edges_seen[c] = edges[c];
    return fault;
}
