/* Fuzz board layer: RX from the fuzz input, TX into a buffer the harness parses, board time
 * advanced by bytes read and by idle calls (no clock, no I/O, fully deterministic). */
#include <stdlib.h>
#include <string.h>
#include "board.h"
#include "board_fuzz.h"

namespace {

/** The one fuzz board of the process (a process fuzzes one board at a time). */
struct FuzzBoard {
    const uint8_t *rx = nullptr;
    size_t rx_len = 0, rx_pos = 0;
    uint8_t *tx = nullptr;
    size_t tx_len = 0;
    uint32_t time_us = 0;
    uint32_t idles = 0;
};

FuzzBoard g_fuzz;

} // namespace

void fuzz_board_reset(const uint8_t *data, size_t n)
{
    if (g_fuzz.tx == nullptr) g_fuzz.tx = static_cast<uint8_t *>(malloc(FUZZ_TX_CAPACITY));
    g_fuzz.rx = data;
    g_fuzz.rx_len = n;
    g_fuzz.rx_pos = 0;
    g_fuzz.tx_len = 0;
    g_fuzz.time_us = 0;
    g_fuzz.idles = 0;
}

size_t fuzz_board_rx_left(void) { return g_fuzz.rx_len - g_fuzz.rx_pos; }

size_t fuzz_board_rx_consumed(void) { return g_fuzz.rx_pos; }

const uint8_t *fuzz_board_tx(size_t *n)
{
    *n = g_fuzz.tx_len;
    return g_fuzz.tx;
}

uint32_t fuzz_board_idles(void) { return g_fuzz.idles; }

void board_init(void) {}

uint16_t board_uart_available(void)
{
    const size_t n = fuzz_board_rx_left();
    return (uint16_t)(n > 256 ? 256 : n); /* the AVR's RX ring holds 256 bytes */
}

uint8_t board_uart_read(uint8_t *out)
{
    if (g_fuzz.rx_pos >= g_fuzz.rx_len) return 0;
    *out = g_fuzz.rx[g_fuzz.rx_pos++];
    g_fuzz.time_us += FUZZ_US_PER_BYTE;
    return 1;
}

uint16_t board_uart_tx_free(void) { return 256; }

void board_uart_write(const uint8_t *data, uint16_t n)
{
    if (g_fuzz.tx_len + n > FUZZ_TX_CAPACITY) abort(); /* harness bound: a runaway writer */
    memcpy(g_fuzz.tx + g_fuzz.tx_len, data, n);
    g_fuzz.tx_len += n;
}

uint32_t board_micros(void) { return g_fuzz.time_us; }

uint32_t board_cycles(void) { return g_fuzz.time_us * 16u; }

uint32_t board_cycle_hz(void) { return 16000000UL; }

void board_motor_out(const float torque[4], const int16_t duty[4])
{
    (void)torque;
    (void)duty;
}

uint8_t board_read_sensors(SensorSample *s, uint16_t *battery_mv, uint16_t range_mm[6])
{
    (void)s;
    (void)battery_mv;
    (void)range_mm;
    return 0; /* sensors come in HIL_SENSOR_FRAME */
}

void board_idle(void)
{
    g_fuzz.time_us += FUZZ_US_PER_IDLE;
    ++g_fuzz.idles;
}

uint8_t board_uart_read_n(uint8_t *out, uint8_t n)
{
    uint8_t got = 0;
    while (got < n && board_uart_read(out + got)) ++got;
    return got;
}

void board_uart_wake_at(uint16_t n) { (void)n; }

uint16_t board_stack_high_water(void) { return 0; }

uint16_t board_sram_static(void) { return 0; }

uint32_t board_boot_count(void) { return 1; }

void board_sensor_time(uint32_t time_us) { (void)time_us; }

uint8_t board_should_exit(void) { return 0; }

const char *board_name(void) { return "fuzz"; }
