/* Six HC-SR04 rangers fired in two groups of three (group g = rangers g, g + 2, g + 4). Ranger i
 * listens on echo line i / 2, which it shares with one ranger of the other group: line 0 = ICP4,
 * line 1 = ICP5 (input capture, exact to the cycle), line 2 = PB5 (pin change, stamped from
 * Timer1 in PCINT0). A group fires once its echo lines are low, holds TRIG high for TRIG_CYCLES,
 * then listens until LISTEN_CYCLES after the trigger (60 ms, the datasheet's cycle: a ranger is not
 * fired again before its last echo has died away): a 4 m echo (23.3 ms) fits, and so does the part's
 * ~38 ms "nothing came back" pulse, read as 65535. The schedule runs on
 * Timer1's compare B interrupt (Timer1 is the free-running cycle counter; OCR1B only moves). */
#include <avr/interrupt.h>
#include <avr/io.h>
#include <util/atomic.h>
#include "board.h"
#include "params_gen.h"
#include "pins.h"
#include "robot.h"

#define TRIG_CYCLES 192UL               /* 12 us (the part needs >= 10 us) */
#define LISTEN_CYCLES (60UL * 16000UL)  /* 60 ms after the trigger: the HC-SR04's measurement cycle */
#define GAP_CYCLES (2UL * 16000UL)      /* 2 ms between a group's end and the next trigger */
#define RETRY_CYCLES 16000UL            /* an echo line still high: look again in 1 ms */
#define MIN_AHEAD 64UL                  /* compare B is never set closer than this */
/* width (cycles) -> mm with the part's own rule, distance_cm = echo_us / 58 (plant/robot.toml):
 * mm = cycles / 16 * 10 / 58 = cycles * 5 / 464, rounded */
#define CYCLES_TO_MM(c) (((c) * 5UL + 232UL) / 464UL)

extern "C" {
__attribute__((used)) volatile uint16_t robot_range_mm[6];
__attribute__((used)) volatile uint32_t robot_echo_cycles[6];
__attribute__((used)) volatile uint16_t robot_range_sets;
}

enum : uint8_t { ST_WAIT, ST_PULSE, ST_LISTEN };
static volatile uint8_t state, group, listening, fresh;
static volatile uint8_t rose[3], fell[3];
static volatile uint32_t rise_at[3], fall_at[3];
static uint32_t trig_at, due;
static uint32_t set_cycles[6];
static uint8_t set_dead;

static void schedule(uint32_t at, uint32_t now)
{
    if ((int32_t)(at - now) < (int32_t)MIN_AHEAD) at = now + MIN_AHEAD;
    due = at;
    OCR1B = (uint16_t)at; /* matches every 65536 cycles: the interrupt checks `due` */
}

static uint8_t echo_lines_high(void)
{
    return ((ECHO0_PIN >> ECHO0_BIT) & 1) | ((ECHO1_PIN >> ECHO1_BIT) & 1) | ((ECHO2_PIN >> ECHO2_BIT) & 1);
}

/* One edge on echo line k, at cycle t. */
static inline __attribute__((always_inline)) void echo_edge(uint8_t k, uint8_t high, uint32_t t)
{
    if (!listening) return;
    if (high && !rose[k]) {
        rise_at[k] = t;
        rose[k] = 1;
    } else if (!high && rose[k] && !fell[k]) {
        fall_at[k] = t;
        fell[k] = 1;
    }
}

/* Input capture: the capture's cycle as Timer1 counts it, from how long ago Timer4/5 captured
 * (both count every cycle; the reads are a fixed number of cycles apart, which no width sees). */
ISR(TIMER4_CAPT_vect)
{
    const uint16_t icr = ICR4;
    const uint16_t tc = TCNT4;
    const uint32_t now = board_cycles();
    const uint8_t rising = TCCR4B & _BV(ICES4);
    TCCR4B ^= _BV(ICES4); /* the other edge next */
    TIFR4 = _BV(ICF4); /* the chip may flag a capture when ICES changes */
    echo_edge(0, rising, now - (uint16_t)(tc - icr));
}

ISR(TIMER5_CAPT_vect)
{
    const uint16_t icr = ICR5;
    const uint16_t tc = TCNT5;
    const uint32_t now = board_cycles();
    const uint8_t rising = TCCR5B & _BV(ICES5);
    TCCR5B ^= _BV(ICES5);
    TIFR5 = _BV(ICF5); /* the chip may flag a capture when ICES changes */
    echo_edge(1, rising, now - (uint16_t)(tc - icr));
}

void ranger_pcint(uint8_t level, uint32_t cycle) { echo_edge(2, level ? 1 : 0, cycle); }

/* The group's listening time is over: its three widths (0: no fall seen) into the set; the
 * conversion to mm waits for ranger_read (divisions have no place in an interrupt). */
static void finish_group(void)
{
    listening = 0;
    TIMSK4 &= (uint8_t)~_BV(ICIE4);
    TIMSK5 &= (uint8_t)~_BV(ICIE5);
    for (uint8_t k = 0; k < 3; ++k) {
        const uint8_t r = (uint8_t)(group + 2 * k);
        if (!rose[k]) set_dead = 1; /* the part always answers, with a long pulse if nothing came back */
        set_cycles[r] = rose[k] && fell[k] ? fall_at[k] - rise_at[k] : 0;
    }
    if (group == 1) { /* both groups measured: publish the set */
        for (uint8_t i = 0; i < 6; ++i) robot_echo_cycles[i] = set_cycles[i];
        ++robot_range_sets;
        fresh = 1;
        if (set_dead) {
            robot_faults |= ROBOT_FAULT_RANGER_DEAD;
            robot_faults_seen |= ROBOT_FAULT_RANGER_DEAD;
        }
        set_dead = 0;
    }
    group ^= 1;
}

ISR(TIMER1_COMPB_vect)
{
    const uint32_t now = board_cycles();
    if ((int32_t)(now - due) < 0) { /* an earlier match of the same low 16 bits, or a stale flag */
        OCR1B = (uint16_t)due;
        return;
    }
    const uint8_t mask = (uint8_t)((_BV(0) | _BV(2) | _BV(4)) << group) << RANGER_TRIG_BIT0;
    switch (state) {
    case ST_WAIT:
        if (echo_lines_high()) { /* the other group's long pulse is still on a shared line */
            schedule(now + RETRY_CYCLES, now);
            return;
        }
        RANGER_TRIG_PORT |= mask;
        trig_at = now;
        state = ST_PULSE;
        schedule(now + TRIG_CYCLES, now);
        return;
    case ST_PULSE:
        for (uint8_t k = 0; k < 3; ++k) rose[k] = fell[k] = 0;
        TCCR4B |= _BV(ICES4); /* rising first */
        TCCR5B |= _BV(ICES5);
        TIFR4 = _BV(ICF4);    /* the chip may flag a capture when ICES changes: drop it */
        TIFR5 = _BV(ICF5);
        TIMSK4 |= _BV(ICIE4);
        TIMSK5 |= _BV(ICIE5);
        listening = 1;        /* armed before TRIG falls: an echo can never come first */
        RANGER_TRIG_PORT &= (uint8_t)~mask;
        state = ST_LISTEN;
        schedule(trig_at + LISTEN_CYCLES, now);
        return;
    default:
        finish_group();
        state = ST_WAIT;
        schedule(now + GAP_CYCLES, now);
        return;
    }
}

void ranger_init(void)
{
    RANGER_TRIG_PORT &= (uint8_t)~(0x3F << RANGER_TRIG_BIT0);
    RANGER_TRIG_DDR |= (uint8_t)(0x3F << RANGER_TRIG_BIT0);
    for (uint8_t i = 0; i < 6; ++i) robot_range_mm[i] = (uint16_t)MH_RANGE_NO_ECHO;
    /* echo inputs, no pull-up (the part drives its echo line) */
    DDRL &= (uint8_t)~(_BV(ECHO0_BIT) | _BV(ECHO1_BIT));
    PORTL &= (uint8_t)~(_BV(ECHO0_BIT) | _BV(ECHO1_BIT));
    DDRB &= (uint8_t)~_BV(ECHO2_BIT);
    /* Timer4/5: normal mode, every cycle, capture on ICP4/ICP5 */
    TCCR4A = 0;
    TCCR4B = _BV(CS40) | _BV(ICES4);
    TCCR5A = 0;
    TCCR5B = _BV(CS50) | _BV(ICES5);
    ATOMIC_BLOCK(ATOMIC_RESTORESTATE)
    {
        const uint32_t now = board_cycles();
        state = ST_WAIT;
        group = 0;
        schedule(now + GAP_CYCLES, now);
        TIMSK1 |= _BV(OCIE1B); /* never TIFR1: simavr 1.6 clears all of Timer1's flags on a write */
    }
}

uint16_t ranger_cycles_to_mm(uint32_t w)
{
    if (w == 0) return (uint16_t)MH_RANGE_NO_ECHO;
    const uint32_t m = CYCLES_TO_MM(w);
    if (m > MH_RANGE_MAX_MM) return (uint16_t)MH_RANGE_NO_ECHO;
    return (uint16_t)(m < MH_RANGE_MIN_MM ? MH_RANGE_MIN_MM : m);
}

uint8_t ranger_read(uint16_t out[6])
{
    uint32_t w[6];
    ATOMIC_BLOCK(ATOMIC_RESTORESTATE)
    {
        if (!fresh) return 0;
        fresh = 0;
        for (uint8_t i = 0; i < 6; ++i) w[i] = robot_echo_cycles[i];
    }
    for (uint8_t i = 0; i < 6; ++i) robot_range_mm[i] = out[i] = ranger_cycles_to_mm(w[i]);
    return 1;
}
