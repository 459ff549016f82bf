/* The robot board: the ATmega2560 of boards/avr (UART, Timer1 cycle counter, idle) with the
 * robot's own sensors and motor drivers on its pins (encoder.cpp, ranger.cpp, imu.cpp,
 * motor_pwm.cpp, battery.cpp; pin map in pinmap.toml and PINMAP.md). Each control step reads the
 * encoders, IMU and battery here instead of taking the HIL_SENSOR_FRAME's values. */
#include <avr/io.h>
#include <util/atomic.h>
#include "board.h"
#include "board_avr.h"
#include "estimator.h"
#include "robot.h"

extern "C" {
__attribute__((used)) volatile uint8_t robot_faults;
__attribute__((used)) volatile uint8_t robot_faults_seen;
}
static ImuSample imu_last;

void board_init(void)
{
    avr_board_init();
    encoder_init();
    motor_pwm_init();
    battery_init();
    ranger_init();
    imu_init();
}

void board_motor_out(const float torque[4], const int16_t duty[4])
{
    (void)torque; /* the drivers take duties; the torques still go to the rig in HIL_ACTUATOR */
    motor_pwm_set(duty);
}

uint8_t board_read_sensors(SensorSample *s, uint16_t *battery_mv, uint16_t range_mm[6])
{
    imu_start_read();
    battery_start();
    uint8_t faults = encoder_read(s->enc);
    if (imu_finish_read(&imu_last) == 0) { /* keep the last good sample; robot_faults says why */
    }
    s->gyro_z = imu_gyro_to_core(imu_last.gyro_z);
    s->heading = imu_heading_to_binary(imu_last.heading);
    *battery_mv = battery_finish();
    uint8_t out = BOARD_SENSORS_READ;
    if (ranger_read(range_mm)) out |= BOARD_RANGES_NEW;
    ATOMIC_BLOCK(ATOMIC_RESTORESTATE)
    {
        faults |= robot_faults;
        robot_faults = 0;
    }
    robot_faults_seen |= faults;
    if (faults) out |= BOARD_DRIVER_FAULT;
    return out;
}

void board_sensor_time(uint32_t time_us) { (void)time_us; }

uint8_t board_should_exit(void) { return 0; }

const char *board_name(void) { return "robot"; }
