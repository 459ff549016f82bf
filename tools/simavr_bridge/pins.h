/* pins: pin-level emulation for simavr_bridge (issue 20): input edges at exact cycles, HC-SR04
 * responders, a BNO055-class TWI slave, ADC inputs, and cycle-stamped output/register events.
 * Requests G (configure), E (edges), S (state of the reactive parts), O (collect output events);
 * see README.md, "Pins". */
#ifndef SIMAVR_BRIDGE_PINS_H
#define SIMAVR_BRIDGE_PINS_H

#include <stdint.h>
#include <stdio.h>

#include <sim_avr.h>

typedef struct pins_t pins_t;

/* Reads a request's payload with this (exactly n bytes, or the bridge exits with a protocol error). */
typedef void (*pins_read_fn)(void *dst, size_t n, int op);
/* Appends reply bytes and sends them. */
typedef void (*pins_reply_fn)(const void *data, size_t n, void *ctx);

pins_t *pins_new(avr_t *avr, pins_read_fn read, pins_reply_fn reply, void *ctx);
/* 1 if op is one of the pin requests (and handles it), else 0. */
int pins_request(pins_t *ps, int op);
/* After avr_reset: the MCU's registers are back at their reset values; simavr's strict level
 * triggering of INT0-7 is turned off again and the driven pins are raised to their levels. */
void pins_after_reset(pins_t *ps);

#endif
