/* Test firmware for the bridge's --irq-off: interrupts disabled for exactly 1000 and 300 cycles in turn
 * (cli, a delay loop of that many cycles, sei), enabled for 5000 between. */
#include <avr/interrupt.h>

int main(void)
{
    sei();
    for (;;) {
        __builtin_avr_delay_cycles(5000);
        cli();
        __builtin_avr_delay_cycles(1000);
        sei();
        __builtin_avr_delay_cycles(5000);
        cli();
        __builtin_avr_delay_cycles(300);
        sei();
    }
}
