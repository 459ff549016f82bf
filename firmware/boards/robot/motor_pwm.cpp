/* PWM to the two L298-class dual drivers: EN pins on OC2A, OC2B, OC0B, OC3A, all 8-bit Fast PWM at
 * prescaler 64 (976.6 Hz; simavr 1.6 has no phase-correct PWM), IN1/IN2 on PORTC. A duty of 0
 * disconnects the compare output (the pin stays low: no 1-tick spike per period as OCR = 0 gives). */
#include <avr/io.h>
#include "pins.h"
#include "robot.h"

static uint8_t magnitude(int16_t d) { return (uint8_t)(d > 255 ? 255 : d < -255 ? 255 : d < 0 ? -d : d); }

void motor_pwm_init(void)
{
    MOTOR_DIR_PORT = 0;
    MOTOR_DIR_DDR = 0xFF;
    MOTOR0_PWM_DDR |= _BV(MOTOR0_PWM_BIT);
    MOTOR1_PWM_DDR |= _BV(MOTOR1_PWM_BIT);
    MOTOR2_PWM_DDR |= _BV(MOTOR2_PWM_BIT);
    MOTOR3_PWM_DDR |= _BV(MOTOR3_PWM_BIT);
    TCCR2A = _BV(WGM21) | _BV(WGM20); /* Fast PWM 8-bit, outputs off */
    TCCR2B = _BV(CS22);               /* Timer2: clk/64 */
    TCCR0A = _BV(WGM01) | _BV(WGM00);
    TCCR0B = _BV(CS01) | _BV(CS00);   /* Timer0: clk/64 */
    TCCR3A = _BV(WGM30);              /* mode 5: Fast PWM 8-bit */
    TCCR3B = _BV(WGM32) | _BV(CS31) | _BV(CS30);
    OCR2A = OCR2B = OCR0B = 0; /* after the modes: simavr warns about OCR writes in normal mode */
    OCR3A = 0;
}

void motor_pwm_set(const int16_t duty[4])
{
    const uint8_t m0 = magnitude(duty[0]), m1 = magnitude(duty[1]), m2 = magnitude(duty[2]),
                  m3 = magnitude(duty[3]);
    OCR2A = m0;
    OCR2B = m1;
    OCR0B = m2;
    OCR3A = m3;
    TCCR2A = (uint8_t)(_BV(WGM21) | _BV(WGM20) | (m0 ? _BV(COM2A1) : 0) | (m1 ? _BV(COM2B1) : 0));
    TCCR0A = (uint8_t)(_BV(WGM01) | _BV(WGM00) | (m2 ? _BV(COM0B1) : 0));
    TCCR3A = (uint8_t)(_BV(WGM30) | (m3 ? _BV(COM3A1) : 0));
    uint8_t dir = 0;
    for (uint8_t w = 0; w < 4; ++w) {
        if (duty[w] > 0) dir |= (uint8_t)(1u << (2 * w));           /* IN1 */
        else if (duty[w] < 0) dir |= (uint8_t)(2u << (2 * w));      /* IN2 */
    }
    MOTOR_DIR_PORT = dir; /* one write: the four bridges change together */
}
