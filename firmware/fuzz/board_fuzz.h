/* Fuzz board: the board API over an in-memory byte feed (UART RX) and a capture buffer
 * (UART TX), with deterministic board time, so one fuzz input is one reproducible session. */
#pragma once
#include <stddef.h>
#include <stdint.h>

/** Bytes of TX the fuzz board keeps per input (more is a harness error, not a firmware one). */
static const size_t FUZZ_TX_CAPACITY = 1u << 20;
/** Board time that one received byte takes (10 bits at 500000 baud). */
static const uint32_t FUZZ_US_PER_BYTE = 20;
/** Board time that one board_idle() call lets pass (a control period at 100 Hz). */
static const uint32_t FUZZ_US_PER_IDLE = 10000;

/** Start a new session: RX is data[0..n), TX is emptied, time and cycles restart at 0. */
void fuzz_board_reset(const uint8_t *data, size_t n);
/** RX bytes not yet read by the firmware. */
size_t fuzz_board_rx_left(void);
/** Total bytes read from RX so far. */
size_t fuzz_board_rx_consumed(void);
/** Everything the firmware wrote to the UART since the reset; *n gets the length. */
const uint8_t *fuzz_board_tx(size_t *n);
/** Number of board_idle() calls since the reset. */
uint32_t fuzz_board_idles(void);
