/* Compile-time fault variants for rig self-tests (all off by default), kept in one place:
 *   -DMH_FAULT_SLOW_STEP=N    busy-wait about N board cycles inside every control step
 *   -DMH_FAULT_GAIN_SCALE=k   multiply the feedback gain 1/beta^2 by k
 *   -DMH_FAULT_CHEAP_TRIG     use a crude sin/cos (error up to ~1e-3) instead of sinf/cosf
 *   -DMH_FAULT_STACK_PROBE=N  every control step calls a function with an N-byte local array of
 *                             which only the lowest byte is written (stack high-water tests)
 *   -DMH_FAULT_STEP_REPORT_SCALE=k, -DMH_FAULT_STEP_REPORT_LESS=N   a timing lie: the step's cycles are
 *                             reported (HIL_ACTUATOR.step_cycles, HIL_TELEMETRY) times k, less N
 *   -DMH_FAULT_SLOW_HEADER=N  busy-wait about N cycles per MAVLink header the link parser takes
 *   -DMH_FAULT_RX_ISR_LOOPS=N the AVR board's UART RX interrupt spins N x 3 cycles more (board_avr.cpp)
 *   -DMH_FAULT_DUTY_DEADBAND=N a wheel duty of magnitude <= N counts is sent as 0 (a wider dead band)
 *   -DMH_FAULT_GUARD_NO_STATUS the boundary guard pushes but no longer sets HIL_STATUS_BOUNDARY
 *   -DMH_FAULT_ENC_LOSE_ONE_IN=N the robot board's encoder driver loses one count in N (boards/robot/encoder.cpp)
 * hil check's tests build these (tests/hil/check/test_check_measured.py). */
#pragma once
#include <math.h>
#include <stdint.h>
#include "board.h"
#include "trig.h"

#ifndef MH_FAULT_GAIN_SCALE
#define MH_FAULT_GAIN_SCALE 1.0f
#endif

/** Busy delay of about n 16-MHz cycles on any board. */
static inline void fault_busy(float n)
{
    const uint32_t start = board_cycles();
    const uint32_t ticks = (uint32_t)(n * ((float)board_cycle_hz() / 16.0e6f));
    while ((uint32_t)(board_cycles() - start) < ticks) {
    }
}

/** Busy delay of the slow-step fault: about N 16-MHz cycles on any board (no-op when off). */
static inline void fault_slow_step(void)
{
#ifdef MH_FAULT_SLOW_STEP
    fault_busy((float)(MH_FAULT_SLOW_STEP));
#endif
}

/** The slow-header fault: about N cycles per MAVLink header the parser takes (no-op when off). */
static inline void fault_slow_header(void)
{
#ifdef MH_FAULT_SLOW_HEADER
    fault_busy((float)(MH_FAULT_SLOW_HEADER));
#endif
}

/** The step's cycles as reported: the measured figure, or the timing lie's. */
static inline uint32_t fault_step_report(uint32_t cycles)
{
#if defined(MH_FAULT_STEP_REPORT_SCALE) || defined(MH_FAULT_STEP_REPORT_LESS)
#ifndef MH_FAULT_STEP_REPORT_SCALE
#define MH_FAULT_STEP_REPORT_SCALE 1.0f
#endif
#ifndef MH_FAULT_STEP_REPORT_LESS
#define MH_FAULT_STEP_REPORT_LESS 0
#endif
    const float c = (float)cycles * (MH_FAULT_STEP_REPORT_SCALE) - (float)(MH_FAULT_STEP_REPORT_LESS);
    return c > 0.0f ? (uint32_t)c : 0;
#else
    return cycles;
#endif
}

/** A wheel duty through the dead-band fault (unchanged when off). */
static inline int16_t fault_duty(int16_t d)
{
#ifdef MH_FAULT_DUTY_DEADBAND
    if (d <= (MH_FAULT_DUTY_DEADBAND) && d >= -(MH_FAULT_DUTY_DEADBAND)) return 0;
#endif
    return d;
}

/** The boundary guard's status bit (0 under the guard-status fault). */
static inline uint8_t fault_guard_status(uint8_t bit)
{
#ifdef MH_FAULT_GUARD_NO_STATUS
    (void)bit;
    return 0;
#else
    return bit;
#endif
}

#ifdef MH_FAULT_STACK_PROBE
/** N bytes of stack of which one is written: the lowest (nothing is called below it). */
static inline __attribute__((noinline)) void fault_stack_probe_frame(void)
{
    volatile uint8_t big[MH_FAULT_STACK_PROBE];
    big[0] = 0x5A;
    (void)big;
}
#endif

/** The stack-probe fault's deep call (no-op when off). */
static inline void fault_stack_probe(void)
{
#ifdef MH_FAULT_STACK_PROBE
    fault_stack_probe_frame();
#endif
}

/** sin and cos of one angle: the trig every stage uses (mh_sincos; crude under MH_FAULT_CHEAP_TRIG). */
static inline void fault_sincos(float a, float *s, float *c)
{
#ifdef MH_FAULT_CHEAP_TRIG
    /* range-reduce to [-pi, pi], then a parabola fit (Bhaskara-like, max error ~1e-3) */
    const float two_pi = 6.28318530718f;
    a -= two_pi * floorf((a + 3.14159265359f) / two_pi);
    float ac = a + 1.57079632679f;
    if (ac > 3.14159265359f) ac -= two_pi;
    const float B = 1.27323954474f, C = -0.40528473456f, P = 0.225f;
    float ys = B * a + C * a * fabsf(a);
    float yc = B * ac + C * ac * fabsf(ac);
    *s = P * (ys * fabsf(ys) - ys) + ys;
    *c = P * (yc * fabsf(yc) - yc) + yc;
#else
    mh_sincos(a, s, c);
#endif
}
