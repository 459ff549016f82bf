/* The robot board's drivers (the other .cpp files of boards/robot), each in its own file; board_robot.cpp ties them
 * to the core's board interface. State the tests read by symbol is extern "C" and marked used. */
#pragma once
#include <stdint.h>

/* robot_faults bits (the drivers OR them in; board_read_sensors reports and clears them) */
enum : uint8_t {
    ROBOT_FAULT_ENC_STUCK = 1,   /* one channel of an encoder moved 8 times, the other not once */
    ROBOT_FAULT_RANGER_DEAD = 2, /* a ranger's echo line never rose after its trigger */
    ROBOT_FAULT_IMU_NAK = 4,     /* the IMU did not acknowledge (address or data NAK) */
    ROBOT_FAULT_IMU_TIMEOUT = 8, /* an I2C transfer did not complete (bus error, stuck bus) */
};

extern "C" {
extern volatile uint8_t robot_faults;       /* since the last board_read_sensors */
extern volatile uint8_t robot_faults_seen;  /* ever (for a test or a debugger) */

/* encoder.cpp */
extern volatile int32_t robot_enc_count[4]; /* x4 counts, forward (A leads B) counts up */
extern volatile uint16_t robot_enc_lost;    /* transitions where both channels had changed (2 counts lost each) */
extern volatile uint8_t robot_enc_edges[8]; /* edges seen per channel (A0..A3, B0..B3), wraps */
}
void encoder_init(void);
/** Counts now (atomic copy) and ROBOT_FAULT_ENC_STUCK while a wheel's channel has made >= 8 edges
 *  since the other channel's last one. */
uint8_t encoder_read(int32_t out[4]);

/* ranger.cpp */
extern "C" {
extern volatile uint16_t robot_range_mm[6];  /* last set ranger_read returned (65535 = no echo) */
extern volatile uint32_t robot_echo_cycles[6]; /* echo widths of the last set, cycles (0: none) */
extern volatile uint16_t robot_range_sets;   /* complete sets measured (wraps) */
}
void ranger_init(void);
/** Copies the newest complete set into out and returns 1 if it was not returned before. */
uint8_t ranger_read(uint16_t out[6]);
/** An echo width in cycles as range_mm (the part's 58 us per cm; 0 or beyond RANGE_MAX_MM: 65535). */
uint16_t ranger_cycles_to_mm(uint32_t w);
/** PCINT0's share for the rangers: echo line 2 changed to level (nonzero = high), stamped at cycle. */
void ranger_pcint(uint8_t level, uint32_t cycle);

/* imu.cpp (BNO055 class over interrupt-driven TWI) */
struct ImuSample {
    int16_t acc_mg[3];   /* ACC_DATA, mg */
    int16_t gyro_z;      /* GYR_DATA_Z, 16 LSB per deg/s */
    uint16_t heading;    /* EUL_HEADING, 16 LSB per degree, clockwise */
};
extern "C" {
extern volatile uint16_t robot_imu_reads;    /* completed reads (wraps) */
}
void imu_init(void);
/** Start a read of the data registers (no-op while one runs). */
void imu_start_read(void);
/** Wait (sleeping) until the read started is done; 1 with the sample, 0 on NAK/timeout (fault set). */
uint8_t imu_finish_read(ImuSample *out);
/** The part's heading (1/16 deg, clockwise) as the core's binary angle (65536 per turn, ccw). */
int16_t imu_heading_to_binary(uint16_t heading);
/** The part's gyro z (16 LSB per deg/s) in the core's 262.144 LSB per deg/s, clipped to int16. */
int16_t imu_gyro_to_core(int16_t gyro_z);

/* motor_pwm.cpp */
void motor_pwm_init(void);
/** Signed duties -255..255: |duty| to the compare register, the sign to IN1/IN2 (0: both low, PWM off). */
void motor_pwm_set(const int16_t duty[4]);

/* battery.cpp */
void battery_init(void);
void battery_start(void);
/** Wait for the conversion started; the battery in mV through the divider. */
uint16_t battery_finish(void);
