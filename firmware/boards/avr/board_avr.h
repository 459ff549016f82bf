/* What boards/avr/board_avr.cpp shares with the other ATmega2560 boards (boards/robot). */
#pragma once

/** USART0 at BAUD (U2X, 8N1, interrupt-driven rings), Timer1 free-running at prescaler 1 (the
 *  cycle counter, overflow interrupt), idle sleep mode; leaves interrupts enabled. */
void avr_board_init(void);
