/* Host build entry: mecanum_hil_host [--clock monotonic|frame]; serves the link on a pty
 * until SIGTERM/SIGINT or the rig closes the pty, then exits 0. */
#include <stdio.h>
#include <string.h>
#include "app.h"
#include "board.h"
#include "board_host.h"

static int usage(const char *why)
{
    fprintf(stderr, "mecanum_hil_host: %s; usage: mecanum_hil_host [--clock monotonic|frame]\n", why);
    return 2;
}

int main(int argc, char **argv)
{
    HostClock clock = HostClock::Monotonic;
    for (int i = 1; i < argc; ++i) {
        if (strcmp(argv[i], "--clock") == 0 && i + 1 < argc) {
            const char *v = argv[++i];
            if (strcmp(v, "monotonic") == 0) clock = HostClock::Monotonic;
            else if (strcmp(v, "frame") == 0) clock = HostClock::Frame;
            else return usage("unknown --clock value (want monotonic or frame)");
        } else {
            return usage("unknown argument");
        }
    }
    if (host_board_open(clock) != 0) return 1;
    static App app;
    app_setup(app);
    while (!board_should_exit()) app_loop(app);
    return 0;
}
