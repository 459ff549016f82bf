/* POSIX host board: the link is a pseudo-terminal, time is CLOCK_MONOTONIC or follows the
 * sensor frames (--clock frame), the cycle counter counts nanoseconds. */
#include <errno.h>
#include <fcntl.h>
#include <poll.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <termios.h>
#include <time.h>
#include <unistd.h>
#include "board.h"
#include "board_host.h"

namespace {

/** Everything the host board keeps: one instance, file-local (a process is one board). */
struct HostBoard {
    int fd = -1;
    HostClock clock = HostClock::Monotonic;
    uint64_t start_ns = 0;
    uint32_t frame_time_us = 0;
    uint8_t rx[4096];
    size_t rx_len = 0, rx_pos = 0;
    bool slave_seen_open = false;
    bool hung_up = false;
    unsigned long tx_dropped = 0;
    uint32_t boot_id = 0; /* 0 until first asked */
};

HostBoard g_board;
volatile sig_atomic_t g_stop = 0;

uint64_t now_ns()
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (uint64_t)ts.tv_sec * 1000000000ull + (uint64_t)ts.tv_nsec;
}

void on_signal(int) { g_stop = 1; }

/** Pull whatever the pty holds into the buffer; notes the rig closing its end. */
void fill_rx(int timeout_ms)
{
    if (g_board.rx_pos < g_board.rx_len) return;
    g_board.rx_pos = g_board.rx_len = 0;
    struct pollfd pfd = {g_board.fd, POLLIN, 0};
    const int r = poll(&pfd, 1, timeout_ms);
    if (r < 0) return; /* EINTR from a signal: the loop checks board_should_exit */
    if (r == 0) {
        g_board.slave_seen_open = true; /* no HUP: someone holds the slave open */
        return;
    }
    if (pfd.revents & POLLIN) {
        const ssize_t n = read(g_board.fd, g_board.rx, sizeof g_board.rx);
        if (n > 0) {
            g_board.rx_len = (size_t)n;
            g_board.slave_seen_open = true;
            return;
        }
        if (n < 0 && errno != EIO && errno != EAGAIN && errno != EINTR) g_board.hung_up = true;
    }
    if (pfd.revents & (POLLHUP | POLLERR)) {
        if (g_board.slave_seen_open) g_board.hung_up = true;
        else {
            struct timespec ts = {0, 5 * 1000 * 1000};
            nanosleep(&ts, nullptr); /* nobody has opened the slave yet: wait for the rig */
        }
    }
}

} // namespace

int host_board_open(HostClock clock)
{
    g_board.clock = clock;
    g_board.start_ns = now_ns();
    const int fd = posix_openpt(O_RDWR | O_NOCTTY);
    if (fd < 0 || grantpt(fd) != 0 || unlockpt(fd) != 0) {
        fprintf(stderr, "mecanum_hil_host: cannot create a pseudo-terminal (%s); check /dev/pts is mounted\n",
                strerror(errno));
        return -1;
    }
    struct termios tio;
    if (tcgetattr(fd, &tio) == 0) {
        cfmakeraw(&tio);
        tcsetattr(fd, TCSANOW, &tio);
    }
    fcntl(fd, F_SETFL, fcntl(fd, F_GETFL) | O_NONBLOCK);
    g_board.fd = fd;
    struct sigaction sa;
    memset(&sa, 0, sizeof sa);
    sa.sa_handler = on_signal;
    sigaction(SIGTERM, &sa, nullptr);
    sigaction(SIGINT, &sa, nullptr);
    signal(SIGPIPE, SIG_IGN);
    printf("PTY %s\n", ptsname(fd));
    fflush(stdout);
    return 0;
}

void board_init(void) {}

uint16_t board_uart_available(void)
{
    fill_rx(0);
    const size_t n = g_board.rx_len - g_board.rx_pos;
    return (uint16_t)(n > 65535 ? 65535 : n);
}

uint8_t board_uart_read(uint8_t *out)
{
    fill_rx(0);
    if (g_board.rx_pos >= g_board.rx_len) return 0;
    *out = g_board.rx[g_board.rx_pos++];
    return 1;
}

uint16_t board_uart_tx_free(void) { return 1024; }

void board_uart_write(const uint8_t *data, uint16_t n)
{
    size_t done = 0;
    int spins = 0;
    while (done < n) {
        const ssize_t w = write(g_board.fd, data + done, n - done);
        if (w > 0) {
            done += (size_t)w;
            continue;
        }
        if (w < 0 && (errno == EAGAIN || errno == EINTR) && ++spins < 100) {
            struct pollfd pfd = {g_board.fd, POLLOUT, 0};
            poll(&pfd, 1, 1);
            continue;
        }
        ++g_board.tx_dropped; /* rig not reading (or gone): drop rather than stall the loop */
        return;
    }
}

uint32_t board_micros(void)
{
    if (g_board.clock == HostClock::Frame) return g_board.frame_time_us;
    return (uint32_t)((now_ns() - g_board.start_ns) / 1000u);
}

uint32_t board_cycles(void) { return (uint32_t)(now_ns() - g_board.start_ns); }

uint32_t board_cycle_hz(void) { return 1000000000UL; }

void board_motor_out(const float torque[4], const int16_t duty[4])
{
    (void)torque;
    (void)duty;
}

uint8_t board_read_sensors(SensorSample *s, uint16_t *battery_mv, uint16_t range_mm[6])
{
    (void)s;
    (void)battery_mv;
    (void)range_mm;
    return 0; /* sensors come in HIL_SENSOR_FRAME */
}

void board_idle(void)
{
    /* monotonic: wake at least every 1 ms for heartbeat and failsafe timers;
     * frame: board time only moves with frames, so block until input (100 ms to see signals) */
    fill_rx(g_board.clock == HostClock::Frame ? 100 : 1);
}

uint8_t board_uart_read_n(uint8_t *out, uint8_t n)
{
    uint8_t got = 0;
    while (got < n && board_uart_read(out + got)) ++got;
    return got;
}

void board_uart_wake_at(uint16_t n) { (void)n; /* fill_rx returns whatever the pty has */ }

uint16_t board_stack_high_water(void) { return 0; }

uint16_t board_sram_static(void) { return 0; }

/** The host's boot id: a hash of the process id and the wall-clock start time (ns), fixed for the
 *  life of the process and different for every start in practice (never 0), so the rig sees a
 *  restart of the host build as a change of HEARTBEAT.custom_mode as it does a board reset. */
uint32_t board_boot_count(void)
{
    if (g_board.boot_id == 0) {
        struct timespec ts;
        clock_gettime(CLOCK_REALTIME, &ts);
        uint64_t z = ((uint64_t)ts.tv_sec * 1000000000ULL + (uint64_t)ts.tv_nsec) ^ ((uint64_t)getpid() << 40);
        z += 0x9E3779B97F4A7C15ULL; /* splitmix64 finaliser */
        z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ULL;
        z = (z ^ (z >> 27)) * 0x94D049BB133111EBULL;
        z ^= z >> 31;
        const uint32_t id = (uint32_t)(z ^ (z >> 32));
        g_board.boot_id = id != 0 ? id : 1;
    }
    return g_board.boot_id;
}

void board_sensor_time(uint32_t time_us) { g_board.frame_time_us = time_us; }

uint8_t board_should_exit(void) { return (g_stop || g_board.hung_up) ? 1 : 0; }

const char *board_name(void) { return "host"; }
