/* Test program for the robot board's drivers (tests/firmware/test_robot_*.py): the robot board
 * (boards/robot + boards/avr/board_avr.cpp) without the core app. A rig pokes a command into
 * t_cmd and bumps t_seq; the loop runs it on its next wake (Timer1 overflow: within 4.1 ms):
 *   1: board_read_sensors into t_enc, t_gyro, t_heading, t_batt, t_range, t_result
 *   2: motor_pwm_set(t_duty) */
#include <avr/io.h>
#include "board.h"
#include "estimator.h"
#include "robot.h"

extern "C" {
__attribute__((used)) volatile uint8_t t_cmd, t_seq, t_done;
__attribute__((used)) volatile int16_t t_duty[4];
__attribute__((used)) volatile int32_t t_enc[4];
__attribute__((used)) volatile int16_t t_gyro, t_heading;
__attribute__((used)) volatile uint16_t t_batt;
__attribute__((used)) volatile uint16_t t_range[6];
__attribute__((used)) volatile uint8_t t_result;
__attribute__((used)) volatile uint32_t t_read_cycles; /* board_read_sensors, cycles */
}

int main(void)
{
    board_init();
    for (;;) {
        if (t_seq != t_done) {
            if (t_cmd == 1) {
                SensorSample s;
                uint16_t mv = 0, r[6];
                const uint32_t t0 = board_cycles();
                const uint8_t res = board_read_sensors(&s, &mv, r);
                t_read_cycles = board_cycles() - t0;
                for (uint8_t i = 0; i < 4; ++i) t_enc[i] = s.enc[i];
                t_gyro = s.gyro_z;
                t_heading = s.heading;
                t_batt = mv;
                if (res & BOARD_RANGES_NEW)
                    for (uint8_t i = 0; i < 6; ++i) t_range[i] = r[i];
                t_result = res;
            } else if (t_cmd == 2) {
                int16_t d[4];
                for (uint8_t i = 0; i < 4; ++i) d[i] = t_duty[i];
                motor_pwm_set(d);
            }
            t_done = t_seq;
        }
        board_idle();
    }
}
