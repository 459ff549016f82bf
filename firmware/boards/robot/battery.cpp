/* Battery voltage on ADC0 through a divider of 4 (pins.h), AVcc (5.000 V) reference; one conversion per
 * control step, started with the IMU read and waited for with it (13 ADC clocks at clk/128 = 104 us). */
#include <avr/interrupt.h>
#include <avr/io.h>
#include <avr/sleep.h>
#include "pins.h"
#include "robot.h"

static volatile uint16_t adc_value;
static volatile uint8_t adc_done;

ISR(ADC_vect)
{
    adc_value = ADC;
    adc_done = 1;
}

void battery_init(void)
{
    ADMUX = _BV(REFS0) | BATTERY_ADC_CHANNEL;                       /* AVcc, ADC0, right-adjusted */
    ADCSRB = 0;
    DIDR0 = _BV(BATTERY_ADC_CHANNEL);
    ADCSRA = _BV(ADEN) | _BV(ADIE) | _BV(ADPS2) | _BV(ADPS1) | _BV(ADPS0); /* clk/128 = 125 kHz */
}

void battery_start(void)
{
    adc_done = 0;
    ADCSRA |= _BV(ADSC);
}

uint16_t battery_finish(void)
{
    for (;;) {
        cli();
        if (adc_done) break;
        sleep_enable();
        sei();
        sleep_cpu();
        sleep_disable();
    }
    sei();
    /* mV = adc * 5000 * 4 / 1024 */
    return (uint16_t)(((uint32_t)adc_value * (BATTERY_VREF_MV * BATTERY_DIVIDER)) >> 10);
}
