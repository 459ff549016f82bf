// mecanum-hil controller firmware as an Arduino sketch (board: Arduino Mega 2560).
// The sources live in firmware/core and firmware/boards/avr; `make -C firmware sketch` copies
// them, with the generated headers, into build/sketch/mecanum_hil/src/ next to this file, and
// arduino-cli builds that folder. Do not use Serial here: the board layer owns USART0 and
// its interrupts (Arduino's HardwareSerial is not linked in). Timer0 stays Arduino's.
#include "src/app.h"

static App app;  // all firmware state, in .bss

void setup() { app_setup(app); }

void loop() { app_loop(app); }
