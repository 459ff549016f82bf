/* The HIL board: the ATmega2560 of board_avr.cpp with no sensor or motor driver wired. Sensors
 * come in HIL_SENSOR_FRAME / HIL_RANGES and torques and duties go back in HIL_ACTUATOR. */
#include "board.h"
#include "board_avr.h"

void board_init(void) { avr_board_init(); }

void board_motor_out(const float torque[4], const int16_t duty[4])
{
    (void)torque; /* HIL: torques and duties go to the rig over the link; no motor driver is wired */
    (void)duty;
}

uint8_t board_read_sensors(SensorSample *s, uint16_t *battery_mv, uint16_t range_mm[6])
{
    (void)s;
    (void)battery_mv;
    (void)range_mm;
    return 0; /* the frame's values stand */
}

void board_sensor_time(uint32_t time_us) { (void)time_us; }

uint8_t board_should_exit(void) { return 0; }

const char *board_name(void) { return "avr"; }
