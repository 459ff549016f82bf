/* The board layer: free functions the core calls, one implementation per board chosen at
 * link time (boards/avr, boards/robot, boards/host). No virtual dispatch, no #ifdef in the core. */
#pragma once
#include <stdint.h>

struct SensorSample; /* estimator.h */

/** Bring up clock, UART, timers; called once before anything else. */
void board_init(void);
/** Bytes waiting in the UART receive ring. */
uint16_t board_uart_available(void);
/** Take one received byte into *out; returns 0 when the ring is empty. */
uint8_t board_uart_read(uint8_t *out);
/** Take up to n received bytes into out; returns how many (0 when the ring is empty). */
uint8_t board_uart_read_n(uint8_t *out, uint8_t n);
/** Free space in the transmit path (bytes that can be written without waiting). */
uint16_t board_uart_tx_free(void);
/** Queue n bytes for transmission (waits for room on the AVR, drops on a full host pty). */
void board_uart_write(const uint8_t *data, uint16_t n);
/** Board time in microseconds (wraps after ~71 min). */
uint32_t board_micros(void);
/** 32-bit free-running cycle counter at board_cycle_hz() (16 MHz AVR cycles, host ns). */
uint32_t board_cycles(void);
/** Rate of board_cycles(), Hz. */
uint32_t board_cycle_hz(void);
/** Drive the four wheel motors: torques (N.m) and the signed PWM duties computed from them
 *  (-255..255), wheel order FL, FR, RL, RR. Boards without motor drivers ignore both. */
void board_motor_out(const float torque[4], const int16_t duty[4]);
/** board_read_sensors' result bits. */
enum : uint8_t {
    BOARD_SENSORS_READ = 1,  /* *s and *battery_mv hold the board's own readings */
    BOARD_RANGES_NEW = 2,    /* range_mm holds a new set of the six rangers (65535 = no echo) */
    BOARD_DRIVER_FAULT = 4,  /* a driver reports a fault (stuck encoder, silent ranger, IMU NAK) */
};
/** Sensors read on the board's own pins (boards/robot): overwrite the HIL_SENSOR_FRAME's values
 *  in *s and *battery_mv and return BOARD_* bits; 0 where the sensors come over the link. */
uint8_t board_read_sensors(SensorSample *s, uint16_t *battery_mv, uint16_t range_mm[6]);
/** Sleep until the next interrupt / input / timer tick. */
void board_idle(void);
/** Received bytes the app needs before it can do anything with them: board_idle sleeps through
 *  the receive interrupts until that many are waiting (boards that wake per read ignore it). */
void board_uart_wake_at(uint16_t n);
/** Most stack ever used, bytes (0 where the board cannot tell). */
uint16_t board_stack_high_water(void);
/** Static SRAM (.data + .bss) in bytes; 0 on the host. */
uint16_t board_sram_static(void);
/** Boot counter reported as HEARTBEAT.custom_mode (changes when the MCU resets). */
uint32_t board_boot_count(void);
/** Sensor-frame time seen by the link (host --clock frame follows it; ignored elsewhere). */
void board_sensor_time(uint32_t time_us);
/** Whether the board wants the app to stop (host: SIGTERM/SIGINT/pty closed). */
uint8_t board_should_exit(void);
/** Board name for HIL_FIRMWARE_INFO.board (at most 8 characters). */
const char *board_name(void);
