/* Entry point of the bare avr-libc build (the Arduino sketch has its own setup/loop). */
#include "app.h"

int main(void)
{
    static App app; /* one instance, in .bss, owned by main */
    app_setup(app);
    for (;;) app_loop(app);
}
