/* Host-only extras of the board layer: clock choice and pty creation. */
#pragma once

/** Board time source: real monotonic time, or the last sensor frame's time_us (lockstep). */
enum class HostClock { Monotonic, Frame };

/** Create the pty, print "PTY <path>", install signal handlers; 0 on success. */
int host_board_open(HostClock clock);
