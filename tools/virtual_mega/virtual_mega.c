/* virtual_mega: an Arduino Mega 2560 under libsimavr, on a pseudo-terminal like /dev/ttyACM0.
 *
 * ATmega2560 at 16 MHz running the stock stk500v2 bootloader from the boot section (the
 * factory fuses: BOOTRST with BOOTSZ=00, reset vector 0x3E000) and whatever a persistent
 * flash image holds; UART0 on a raw pty whose path is printed on stdout. The board resets
 * as a Mega does when the port is opened (inotify IN_OPEN on the slave) and on "reset"
 * over the control socket (the RFC 2217 front turns DTR into it). The UART line is paced
 * at one frame (10 bits for 8N1) per byte time in emulated time, the receiver has the
 * chip's two-byte buffer and overruns (DOR) when the firmware does not read in time, and a
 * client whose line speed differs from the firmware's UBRR gets garbage, as on a real line.
 * Emulated time follows the wall clock (default) or runs free (--free-run).
 * See README.md next to this file.
 */
#define _GNU_SOURCE
#include <errno.h>
#include <fcntl.h>
#include <math.h>
#include <poll.h>
#include <signal.h>
#include <stdarg.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/inotify.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <sys/un.h>
#include <termios.h>
#include <time.h>
#include <unistd.h>

#include <avr_uart.h>
#include <sim_avr.h>
#include <sim_irq.h>

#define EXIT_USAGE 2
#define F_CPU 16000000u
#define FLASH_SIZE (256u * 1024u)
#define BOOT_START 0x3E000u  /* BOOTSZ=00: 4096-word boot section, byte address */
#define SRAM_START 0x200u
#define REG_UCSR0A 0xC0
#define REG_UCSR0B 0xC1
#define REG_UCSR0C 0xC2
#define REG_UBRR0L 0xC4
#define REG_UBRR0H 0xC5
#define REG_MCUSR 0x54
#define MCUSR_EXTRF 0x02
#define RX_HOST_BUF 128   /* the USB bridge's buffer: bytes read from the pty but not yet on the line */
#define TX_QUEUE 4096
#define RX_FIFO_REAL 3    /* two-byte receive buffer plus the shift register */
#define STARTUP_CYCLES (16384u + 65u * (F_CPU / 1000u)) /* SUT=11: 16K CK + 65 ms after reset */
#define BAUD_TOLERANCE 0.04

long port_speed(int fd);

typedef struct {
  uint8_t data[TX_QUEUE];
  uint64_t due[TX_QUEUE];
  size_t head, len;
} txq_t;

/* The whole board: the MCU, its line, the host side and the counters the status file shows. */
typedef struct {
  avr_t *avr;
  avr_uart_t *uart;
  avr_irq_t *uart_in;
  uint64_t cycle_base;   /* emulated cycles before the last avr_reset (which restarts avr->cycle) */
  uint64_t hold_until;   /* the MCU is held in reset (start-up delay) until this cycle */
  int master, slave;     /* pty master, and our own slave fd (keeps the pty and its termios alive) */
  char port[64];
  const char *link, *control, *status, *flash_path;
  int inotify, ctl;
  int clients;           /* opens of the slave by others, minus their closes */
  int realtime;
  uint8_t rxq[RX_HOST_BUF];
  size_t rx_head, rx_len;
  uint64_t rx_next;      /* cycle the next queued byte's start bit begins */
  txq_t tx;
  uint64_t tx_free;      /* cycle the transmit line is idle again */
  uint8_t *flash_saved;  /* what the image file holds */
  uint8_t *flash_seen;   /* flash at the last look (a change restarts the settle time) */
  double flash_changed_at;
  uint8_t sram_save[8192];
  long port_baud;
  uint64_t resets, rx_bytes, tx_bytes, overruns, garbled, tx_dropped, lag_events;
  long logged_port, logged_uart; /* the baud pair last reported as a mismatch */
  const char *last_reset;
  double lag_max_s;
} board_t;

static volatile sig_atomic_t stop_requested;

static void on_signal(int sig) {
  (void)sig;
  stop_requested = 1;
}

static void vsay(const char *fmt, va_list ap) {
  fputs("virtual_mega: ", stderr);
  vfprintf(stderr, fmt, ap);
  fputc('\n', stderr);
}

static void say(const char *fmt, ...) {
  va_list ap;
  va_start(ap, fmt);
  vsay(fmt, ap);
  va_end(ap);
}

/* Bad arguments or files: one line, exit 2. */
static void die(const char *fmt, ...) {
  va_list ap;
  va_start(ap, fmt);
  vsay(fmt, ap);
  va_end(ap);
  exit(EXIT_USAGE);
}

static void quiet_logger(avr_t *avr, const int level, const char *fmt, va_list ap) {
  if (level > LOG_WARNING || (avr && level > avr->log)) return;
  fputs("virtual_mega: simavr: ", stderr);
  vfprintf(stderr, fmt, ap);
}

static double wall_s(void) {
  struct timespec ts;
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return (double)ts.tv_sec + ts.tv_nsec * 1e-9;
}

static uint64_t now_cycles(const board_t *b) { return b->cycle_base + b->avr->cycle; }

/* ------------------------------------------------------------------ the UART line */

/* Bits per frame and cycles per bit from the firmware's USART0 registers. */
static void uart_frame(const board_t *b, uint32_t *cycles_per_bit, uint32_t *bits) {
  const uint8_t *d = b->avr->data;
  uint32_t ubrr = d[REG_UBRR0L] | ((uint32_t)(d[REG_UBRR0H] & 0x0F) << 8);
  *cycles_per_bit = (d[REG_UCSR0A] & 0x02 ? 8u : 16u) * (ubrr + 1u);
  static const uint8_t databits[8] = {5, 6, 7, 8, 8, 8, 8, 9};
  uint8_t ucsz = ((d[REG_UCSR0C] >> 1) & 3) | ((d[REG_UCSR0B] & 0x04) ? 4 : 0);
  *bits = 1u + databits[ucsz] + ((d[REG_UCSR0C] & 0x20) ? 1u : 0u) + ((d[REG_UCSR0C] & 0x08) ? 2u : 1u);
}

static uint64_t byte_cycles(const board_t *b) {
  uint32_t cpb, bits;
  uart_frame(b, &cpb, &bits);
  return (uint64_t)cpb * bits;
}

static long uart_baud(const board_t *b) {
  uint32_t cpb, bits;
  uart_frame(b, &cpb, &bits);
  return (long)(F_CPU / cpb);
}

/* simavr times its RX/TX pumps with 11 bits a frame: give it the real frame length. */
static void fix_uart_timing(board_t *b) {
  uint64_t c = byte_cycles(b);
  if (b->uart->cycles_per_byte != c) b->uart->cycles_per_byte = c;
}

static int baud_mismatch(const board_t *b) {
  if (b->clients <= 0 || b->port_baud <= 0) return 0;
  return fabs((double)b->port_baud / (double)uart_baud(b) - 1.0) > BAUD_TOLERANCE;
}

/* The client's line speed against the firmware's: a real receiver sees garbage beyond ~4 %. */
static int line_garbled(board_t *b) {
  if (!baud_mismatch(b)) return 0;
  long ub = uart_baud(b);
  if (b->logged_port != b->port_baud || b->logged_uart != ub) {
    const uint8_t *d = b->avr->data;
    say("baud mismatch: the port is set to %ld baud, the firmware's UBRR0=%u (U2X0=%d) gives %ld baud: "
        "bytes are garbled both ways", b->port_baud, d[REG_UBRR0L] | ((d[REG_UBRR0H] & 0x0F) << 8),
        (d[REG_UCSR0A] & 0x02) ? 1 : 0, ub);
    b->logged_port = b->port_baud;
    b->logged_uart = ub;
  }
  return 1;
}

/* Bytes in simavr's receive FIFO (its accessors are only defined inside libsimavr). */
static unsigned rx_fifo_count(const avr_uart_t *u) {
  return (unsigned)((u->input.write + uart_fifo_fifo_size) - u->input.read) & (uart_fifo_fifo_size - 1);
}

/* A byte's start bit reaches the receiver: into simavr's FIFO, which then raises RXC one
 * frame later, or lost with DOR set when the chip's buffer and shift register are full. */
static void deliver_rx(board_t *b) {
  avr_t *avr = b->avr;
  uint8_t v = b->rxq[b->rx_head];
  b->rx_head = (b->rx_head + 1) % RX_HOST_BUF;
  b->rx_len--;
  b->rx_next += byte_cycles(b);
  if (!(avr->data[REG_UCSR0B] & 0x10)) return; /* receiver off (in reset, or not yet set up) */
  b->rx_bytes++;
  if (rx_fifo_count(b->uart) >= RX_FIFO_REAL) {
    b->overruns++;
    avr_regbit_setto(avr, b->uart->dor, 1);
    return;
  }
  uint32_t value = v;
  if (line_garbled(b)) {
    b->garbled++;
    value = (uint8_t)(v ^ 0x5A) | UART_INPUT_FE;
  }
  avr_raise_irq(b->uart_in, value);
}

/* UDR0 is double-buffered on the chip: UDRE0 rises again as soon as the byte moves into the
 * shift register, so a firmware can keep the line busy back to back. simavr 1.6 raises it
 * only when the line is idle (a gap of the firmware's reaction time after every frame). */
static avr_cycle_count_t udre_on_shift(avr_t *avr, avr_cycle_count_t when, void *param) {
  (void)when;
  board_t *b = param;
  if (b->uart->udrc.vector && (avr->data[REG_UCSR0B] & 0x08)) avr_raise_interrupt(avr, &b->uart->udrc);
  return 0;
}

static void on_uart_tx(struct avr_irq_t *irq, uint32_t value, void *param) {
  (void)irq;
  board_t *b = param;
  uint64_t now = now_cycles(b);
  uint64_t start = b->tx_free > now ? b->tx_free : now;
  b->tx_free = start + byte_cycles(b);
  /* half a bit after the byte enters the shift register (after simavr's own pump at `start`) */
  uint32_t cpb, bits;
  uart_frame(b, &cpb, &bits);
  avr_cycle_timer_cancel(b->avr, udre_on_shift, b);
  avr_cycle_timer_register(b->avr, start - now + cpb / 2u, udre_on_shift, b);
  if (b->tx.len == TX_QUEUE) {
    b->tx_dropped++;
    return;
  }
  size_t i = (b->tx.head + b->tx.len) % TX_QUEUE;
  b->tx.data[i] = (uint8_t)value;
  b->tx.due[i] = b->tx_free;
  b->tx.len++;
  b->tx_bytes++;
}

/* Bytes whose stop bit has passed go to the host, if a client has the port open. */
static void flush_tx(board_t *b) {
  uint64_t now = now_cycles(b);
  uint8_t out[TX_QUEUE];
  size_t n = 0;
  int garble = b->tx.len && line_garbled(b);
  while (b->tx.len && b->tx.due[b->tx.head] <= now) {
    uint8_t v = b->tx.data[b->tx.head];
    out[n++] = garble ? (uint8_t)(v ^ 0x5A) : v;
    b->tx.head = (b->tx.head + 1) % TX_QUEUE;
    b->tx.len--;
  }
  if (garble) b->garbled += n;
  if (!n || b->master < 0) return;
  if (b->clients <= 0) { /* nobody has the port open: the USB bridge drops it */
    b->tx_dropped += n;
    return;
  }
  ssize_t w = write(b->master, out, n);
  if (w < (ssize_t)n) b->tx_dropped += n - (w > 0 ? (size_t)w : 0);
}

/* ------------------------------------------------------------------ reset and flash */

static void board_reset(board_t *b, const char *why) {
  avr_t *avr = b->avr;
  uint64_t now = now_cycles(b);
  size_t n = (size_t)avr->ramend + 1u - SRAM_START;
  if (n > sizeof b->sram_save) n = sizeof b->sram_save;
  memcpy(b->sram_save, avr->data + SRAM_START, n); /* SRAM survives a reset (not a power cycle) */
  avr_reset(avr);
  memcpy(avr->data + SRAM_START, b->sram_save, n);
  avr->pc = BOOT_START;
  avr->data[REG_MCUSR] |= MCUSR_EXTRF;
  b->cycle_base = now - avr->cycle;
  b->hold_until = now + STARTUP_CYCLES;
  b->rx_head = b->rx_len = 0; /* bytes on the line into a resetting MCU are lost */
  b->tx.head = b->tx.len = 0;
  b->tx_free = now;
  b->resets++;
  b->last_reset = why;
  say("reset (%s)", why);
}

static void write_file_atomic(const char *path, const void *data, size_t n) {
  char tmp[4096];
  snprintf(tmp, sizeof tmp, "%s.tmp%d", path, (int)getpid());
  FILE *f = fopen(tmp, "wb");
  if (!f) {
    say("cannot write %s: %s", tmp, strerror(errno));
    return;
  }
  size_t w = fwrite(data, 1, n, f);
  if (fclose(f) != 0 || w != n || rename(tmp, path) != 0) {
    say("cannot write %s: %s", path, strerror(errno));
    unlink(tmp);
  }
}

/* Intel HEX data records into `flash`, each within [lo, hi); returns the bytes loaded or -1.
 * (libsimavr's reader prints a complaint about the start-address record every Arduino HEX has.) */
static long load_ihex(const char *path, uint8_t *flash, uint32_t lo, uint32_t hi) {
  FILE *f = fopen(path, "r");
  if (!f) return -1;
  char line[600];
  uint32_t base = 0;
  long total = 0;
  while (fgets(line, sizeof line, f)) {
    if (line[0] != ':') continue;
    uint8_t rec[260];
    size_t n = 0;
    for (const char *p = line + 1; n < sizeof rec && p[0] && p[1] && p[0] != '\r' && p[0] != '\n'; p += 2) {
      unsigned v;
      if (sscanf(p, "%2x", &v) != 1) break;
      rec[n++] = (uint8_t)v;
    }
    if (n < 5 || n != (size_t)rec[0] + 5u) continue;
    uint32_t addr = base + ((uint32_t)rec[1] << 8 | rec[2]);
    if (rec[3] == 0) {
      if (addr < lo || addr + rec[0] > hi) {
        fclose(f);
        return -1;
      }
      memcpy(flash + addr, rec + 4, rec[0]);
      total += rec[0];
    } else if (rec[3] == 1) break;
    else if (rec[3] == 2) base = ((uint32_t)rec[4] << 8 | rec[5]) << 4;
    else if (rec[3] == 4) base = ((uint32_t)rec[4] << 8 | rec[5]) << 16;
  }
  fclose(f);
  return total;
}

static void load_flash(board_t *b, const char *bootloader) {
  avr_t *avr = b->avr;
  memset(avr->flash, 0xFF, FLASH_SIZE);
  b->flash_saved = malloc(FLASH_SIZE);
  b->flash_seen = malloc(FLASH_SIZE);
  if (!b->flash_saved || !b->flash_seen) die("out of memory");
  FILE *f = fopen(b->flash_path, "rb");
  if (f) {
    struct stat st;
    if (fstat(fileno(f), &st) != 0 || st.st_size != (off_t)FLASH_SIZE)
      die("%s is not a flash image (%u bytes expected): delete it or pass another --flash", b->flash_path,
          FLASH_SIZE);
    if (fread(avr->flash, 1, FLASH_SIZE, f) != FLASH_SIZE) die("cannot read %s", b->flash_path);
    fclose(f);
  } else if (errno != ENOENT) {
    die("cannot open %s: %s", b->flash_path, strerror(errno));
  }
  if (load_ihex(bootloader, avr->flash, BOOT_START, FLASH_SIZE) <= 0)
    die("cannot read the bootloader %s, or it has code outside the boot section (install arduino-core-avr: "
        "tools/setup.sh)", bootloader);
  memcpy(b->flash_saved, avr->flash, FLASH_SIZE);
  memcpy(b->flash_seen, avr->flash, FLASH_SIZE);
  if (!f) write_file_atomic(b->flash_path, avr->flash, FLASH_SIZE);
}

/* Writes the image back once the flash has not changed for a moment (a programming run
 * writes page after page), or at once when `now` is set (exit). */
static void save_flash(board_t *b, int now) {
  const uint8_t *flash = b->avr->flash;
  if (memcmp(flash, b->flash_seen, FLASH_SIZE) != 0) {
    memcpy(b->flash_seen, flash, FLASH_SIZE);
    b->flash_changed_at = wall_s();
  }
  if (memcmp(b->flash_seen, b->flash_saved, FLASH_SIZE) == 0) return;
  if (!now && wall_s() - b->flash_changed_at < 0.3) return;
  size_t changed = 0;
  for (size_t i = 0; i < FLASH_SIZE; i++) changed += b->flash_seen[i] != b->flash_saved[i];
  write_file_atomic(b->flash_path, b->flash_seen, FLASH_SIZE);
  memcpy(b->flash_saved, b->flash_seen, FLASH_SIZE);
  say("flash image %s written (%zu bytes changed)", b->flash_path, changed);
}

/* ------------------------------------------------------------------ status */

static const char *mode_name(const board_t *b) {
  if (b->avr->state == cpu_Crashed) return "crashed";
  if (now_cycles(b) < b->hold_until) return "reset";
  return b->avr->pc >= BOOT_START ? "bootloader" : "application";
}

static void write_status(board_t *b, const char *state) {
  if (!b->status) return;
  const uint8_t *d = b->avr->data;
  char buf[2048];
  int n = snprintf(buf, sizeof buf,
                   "{\"pid\": %d, \"state\": \"%s\", \"port\": \"%s\", \"link\": \"%s\", \"control\": \"%s\", "
                   "\"flash\": \"%s\", \"realtime\": %s, \"mcu\": \"atmega2560\", \"f_cpu\": %u, "
                   "\"mode\": \"%s\", \"cycle\": %llu, \"resets\": %llu, \"last_reset\": \"%s\", "
                   "\"clients\": %d, \"uart_baud\": %ld, \"ubrr0\": %u, \"u2x0\": %d, \"port_baud\": %ld, "
                   "\"baud_mismatch\": %s, \"rx_bytes\": %llu, \"tx_bytes\": %llu, \"rx_overruns\": %llu, "
                   "\"garbled\": %llu, \"tx_dropped\": %llu, \"lag_events\": %llu, \"lag_max_ms\": %.3f}\n",
                   (int)getpid(), state, b->port, b->link ? b->link : "", b->control ? b->control : "",
                   b->flash_path, b->realtime ? "true" : "false", F_CPU, mode_name(b),
                   (unsigned long long)now_cycles(b), (unsigned long long)b->resets,
                   b->last_reset ? b->last_reset : "", b->clients, uart_baud(b),
                   d[REG_UBRR0L] | ((d[REG_UBRR0H] & 0x0F) << 8), (d[REG_UCSR0A] & 0x02) ? 1 : 0, b->port_baud,
                   baud_mismatch(b) ? "true" : "false",
                   (unsigned long long)b->rx_bytes, (unsigned long long)b->tx_bytes,
                   (unsigned long long)b->overruns, (unsigned long long)b->garbled,
                   (unsigned long long)b->tx_dropped, (unsigned long long)b->lag_events, b->lag_max_s * 1e3);
  write_file_atomic(b->status, buf, (size_t)n);
}

/* ------------------------------------------------------------------ host side */

static void open_pty(board_t *b) {
  b->master = posix_openpt(O_RDWR | O_NOCTTY | O_NONBLOCK | O_CLOEXEC);
  if (b->master < 0 || grantpt(b->master) || unlockpt(b->master) || ptsname_r(b->master, b->port, sizeof b->port))
    die("cannot create a pseudo-terminal: %s", strerror(errno));
  b->slave = open(b->port, O_RDWR | O_NOCTTY | O_NONBLOCK | O_CLOEXEC);
  if (b->slave < 0) die("cannot open %s: %s", b->port, strerror(errno));
  struct termios t;
  tcgetattr(b->slave, &t);
  cfmakeraw(&t);
  cfsetspeed(&t, B115200);
  tcsetattr(b->slave, TCSANOW, &t);
  /* only after our own open: every open from now on is a client's */
  b->inotify = inotify_init1(IN_NONBLOCK | IN_CLOEXEC);
  if (b->inotify < 0 || inotify_add_watch(b->inotify, b->port, IN_OPEN | IN_CLOSE) < 0)
    die("cannot watch %s with inotify: %s", b->port, strerror(errno));
  if (b->link) {
    struct stat st;
    if (lstat(b->link, &st) == 0) {
      if (!S_ISLNK(st.st_mode)) die("--link %s exists and is not a symlink: pick another path", b->link);
      unlink(b->link);
    }
    if (symlink(b->port, b->link) != 0) die("cannot create the symlink %s: %s", b->link, strerror(errno));
  }
}

static void open_control(board_t *b) {
  if (!b->control) return;
  struct sockaddr_un a = {.sun_family = AF_UNIX};
  if (strlen(b->control) >= sizeof a.sun_path) die("--control path %s is too long", b->control);
  strcpy(a.sun_path, b->control);
  unlink(b->control);
  b->ctl = socket(AF_UNIX, SOCK_DGRAM | SOCK_NONBLOCK | SOCK_CLOEXEC, 0);
  if (b->ctl < 0 || bind(b->ctl, (struct sockaddr *)&a, sizeof a) != 0)
    die("cannot bind the control socket %s: %s", b->control, strerror(errno));
}

static void unplug(board_t *b) {
  if (b->master >= 0) close(b->master);
  if (b->slave >= 0) close(b->slave);
  b->master = b->slave = -1;
}

/* Port opens and closes by clients: an open resets the board, as DTR does on a Mega. */
static void service_inotify(board_t *b) {
  char buf[4096] __attribute__((aligned(__alignof__(struct inotify_event))));
  ssize_t n;
  while ((n = read(b->inotify, buf, sizeof buf)) > 0) {
    for (char *p = buf; p < buf + n;) {
      struct inotify_event *ev = (struct inotify_event *)p;
      if (ev->mask & IN_OPEN) {
        b->clients++;
        if (b->slave >= 0) tcflush(b->slave, TCIFLUSH); /* stale bytes from before the open */
        board_reset(b, "port opened");
      }
      if (ev->mask & (IN_CLOSE_WRITE | IN_CLOSE_NOWRITE)) b->clients = b->clients > 0 ? b->clients - 1 : 0;
      p += sizeof *ev + ev->len;
    }
  }
}

static int service_control(board_t *b) {
  char cmd[64];
  ssize_t n;
  int quit = 0;
  while (b->ctl >= 0 && (n = recv(b->ctl, cmd, sizeof cmd - 1, 0)) > 0) {
    cmd[n] = 0;
    cmd[strcspn(cmd, "\r\n")] = 0;
    if (!strcmp(cmd, "reset")) board_reset(b, "reset button");
    else if (!strcmp(cmd, "dtr")) board_reset(b, "DTR");
    else if (!strcmp(cmd, "unplug")) {
      say("unplugged: the port %s is gone", b->port);
      quit = 2;
    } else if (!strcmp(cmd, "quit")) quit = 1;
    else say("unknown control command '%s' (reset, dtr, unplug, quit)", cmd);
  }
  return quit;
}

/* Reads host bytes into the bridge buffer while it has room (the rest waits in the pty). */
static void service_pty(board_t *b) {
  if (b->master < 0) return;
  while (b->rx_len < RX_HOST_BUF) {
    uint8_t buf[RX_HOST_BUF];
    size_t room = RX_HOST_BUF - b->rx_len;
    ssize_t n = read(b->master, buf, room);
    if (n <= 0) break;
    uint64_t now = now_cycles(b);
    if (b->rx_len == 0 && b->rx_next < now) b->rx_next = now;
    for (ssize_t i = 0; i < n; i++) {
      b->rxq[(b->rx_head + b->rx_len) % RX_HOST_BUF] = buf[i];
      b->rx_len++;
    }
  }
}

/* ------------------------------------------------------------------ running */

static avr_cycle_count_t on_target(avr_t *avr, avr_cycle_count_t when, void *param) {
  (void)avr;
  (void)when;
  (void)param;
  return 0;
}

static void idle_sleep(avr_t *avr, avr_cycle_count_t how_long) {
  (void)avr;
  (void)how_long;
}

/* Runs the MCU to the absolute cycle `target`, putting each queued byte on the line at its time. */
static void run_to(board_t *b, uint64_t target) {
  avr_t *avr = b->avr;
  while (now_cycles(b) < target) {
    uint64_t now = now_cycles(b);
    if (now < b->hold_until || avr->state == cpu_Crashed || avr->state == cpu_Done) {
      uint64_t to = b->hold_until > now && b->hold_until < target ? b->hold_until : target;
      b->cycle_base += to - now; /* held in reset, or stopped: time passes, nothing runs */
      if (b->rx_len && b->rx_next < to) { /* bytes into a chip in reset are lost */
        while (b->rx_len && b->rx_next < to) {
          b->rx_head = (b->rx_head + 1) % RX_HOST_BUF;
          b->rx_len--;
          b->rx_next += byte_cycles(b);
        }
      }
      continue;
    }
    uint64_t next = target;
    if (b->rx_len && b->rx_next < next) next = b->rx_next > now ? b->rx_next : now;
    if (next > now) {
      avr_cycle_timer_register(avr, next - now, on_target, b);
      while (now_cycles(b) < next) {
        int state = avr_run(avr);
        if (state == cpu_Crashed || state == cpu_Done) {
          say("the MCU stopped at pc 0x%05x (%s): reset it or flash a working image", avr->pc,
              state == cpu_Crashed ? "crashed" : "done");
          break;
        }
      }
      avr_cycle_timer_cancel(avr, on_target, b);
    }
    fix_uart_timing(b);
    if (b->rx_len && b->rx_next <= now_cycles(b)) deliver_rx(b);
  }
}

#ifndef SIMAVR_LIB
#define SIMAVR_LIB "(not stated by the build)" /* the Makefile says which libsimavr it linked */
#endif

static const char usage[] =
    "usage: virtual_mega --flash IMAGE [--bootloader HEX] [--free-run] [--link PATH] [--control SOCKET]\n"
    "                    [--status FILE] [--version]\n"
    "An Arduino Mega 2560 under simavr on a pseudo-terminal; prints 'port /dev/pts/N' when ready.\n";

int main(int argc, char **argv) {
  static board_t b;
  const char *bootloader = DEFAULT_BOOTLOADER;
  b.realtime = 1;
  b.master = b.slave = b.ctl = -1;
  for (int i = 1; i < argc; i++) {
    if (!strcmp(argv[i], "--flash") && i + 1 < argc) b.flash_path = argv[++i];
    else if (!strcmp(argv[i], "--bootloader") && i + 1 < argc) bootloader = argv[++i];
    else if (!strcmp(argv[i], "--link") && i + 1 < argc) b.link = argv[++i];
    else if (!strcmp(argv[i], "--control") && i + 1 < argc) b.control = argv[++i];
    else if (!strcmp(argv[i], "--status") && i + 1 < argc) b.status = argv[++i];
    else if (!strcmp(argv[i], "--free-run")) b.realtime = 0;
    else if (!strcmp(argv[i], "--version")) {
      puts("virtual_mega: libsimavr " SIMAVR_LIB);
      return 0;
    } else if (!strcmp(argv[i], "-h") || !strcmp(argv[i], "--help")) {
      fputs(usage, stdout);
      return 0;
    } else die("unexpected argument %s (see --help)", argv[i]);
  }
  if (!b.flash_path) die("--flash IMAGE is required (it is created when missing)");
  if (!bootloader[0]) die("no bootloader: pass --bootloader stk500boot_v2_mega2560.hex (arduino-core-avr)");

  avr_global_logger_set(quiet_logger);
  b.avr = avr_make_mcu_by_name("atmega2560");
  if (!b.avr) die("libsimavr has no atmega2560");
  avr_init(b.avr);
  b.avr->frequency = F_CPU;
  b.avr->log = LOG_WARNING;
  b.avr->sleep = idle_sleep;
  b.avr->codeend = FLASH_SIZE - 1;
  b.avr->reset_pc = BOOT_START; /* BOOTRST programmed: reset jumps to the boot section */
  b.avr->pc = BOOT_START;
  load_flash(&b, bootloader);
  for (avr_io_t *io = b.avr->io_port; io; io = io->next)
    if (!strcmp(io->kind, "uart") && ((avr_uart_t *)io)->name == '0') b.uart = (avr_uart_t *)io;
  if (!b.uart) die("libsimavr's atmega2560 has no UART0");
  uint32_t flags = 0;
  avr_ioctl(b.avr, AVR_IOCTL_UART_GET_FLAGS('0'), &flags);
  flags &= ~(uint32_t)(AVR_UART_FLAG_STDIO | AVR_UART_FLAG_POLL_SLEEP);
  avr_ioctl(b.avr, AVR_IOCTL_UART_SET_FLAGS('0'), &flags);
  b.uart_in = avr_io_getirq(b.avr, AVR_IOCTL_UART_GETIRQ('0'), UART_IRQ_INPUT);
  avr_irq_register_notify(avr_io_getirq(b.avr, AVR_IOCTL_UART_GETIRQ('0'), UART_IRQ_OUTPUT), on_uart_tx, &b);
  b.hold_until = STARTUP_CYCLES;

  open_pty(&b);
  open_control(&b);
  signal(SIGTERM, on_signal);
  signal(SIGINT, on_signal);
  signal(SIGHUP, on_signal);
  signal(SIGPIPE, SIG_IGN);
  write_status(&b, "running");
  printf("port %s\n", b.port);
  fflush(stdout);
  say("Arduino Mega 2560 on %s%s%s (%s)", b.port, b.link ? " -> " : "", b.link ? b.link : "",
      b.realtime ? "real time" : "free-running");

  const uint64_t slice = F_CPU / 1000u; /* service the host side every 1 ms of emulated time */
  double t0 = wall_s(), last_status = t0, last_speed = 0;
  uint64_t c0 = now_cycles(&b);
  int quit = 0;
  while (!quit && !stop_requested) {
    struct pollfd fds[3] = {{b.inotify, POLLIN, 0}, {b.ctl, POLLIN, 0}, {b.master, 0, 0}};
    if (b.rx_len < RX_HOST_BUF) fds[2].events = POLLIN; /* a full bridge buffer leaves the rest in the pty */
    int timeout_ms = 0;
    uint64_t target = now_cycles(&b) + slice;
    if (b.realtime) {
      double wall = wall_s();
      uint64_t due = c0 + (uint64_t)((wall - t0) * F_CPU);
      if (due > now_cycles(&b) + F_CPU / 10u) { /* more than 100 ms behind: drop the debt */
        double lag = (double)(due - now_cycles(&b)) / F_CPU;
        if (lag > b.lag_max_s) b.lag_max_s = lag;
        b.lag_events++;
        c0 = now_cycles(&b);
        t0 = wall;
        due = c0;
      }
      /* less than half a slice to do: wait for the host or the clock instead of chasing the wall */
      if (due < now_cycles(&b) + slice / 2) timeout_ms = b.clients > 0 || b.tx.len || b.rx_len ? 1 : 5;
    }
    poll(fds, b.master >= 0 ? 3 : 2, timeout_ms);
    if (b.realtime) {
      uint64_t due = c0 + (uint64_t)((wall_s() - t0) * F_CPU);
      target = due < now_cycles(&b) + slice ? due : now_cycles(&b) + slice;
    }
    if (fds[0].revents) service_inotify(&b);
    if (fds[1].revents) quit = service_control(&b);
    if (fds[2].revents & POLLIN) service_pty(&b);
    double wall = wall_s();
    if (wall - last_speed >= 0.02 && b.slave >= 0) { /* the client's line settings, as pyserial set them */
      last_speed = wall;
      b.port_baud = port_speed(b.slave);
    }
    if (target > now_cycles(&b)) run_to(&b, target);
    flush_tx(&b);
    if (wall - last_status >= 0.2) {
      last_status = wall;
      save_flash(&b, 0);
      write_status(&b, "running");
    }
  }
  save_flash(&b, 1);
  unplug(&b);
  if (b.link) unlink(b.link);
  if (b.control) unlink(b.control);
  write_status(&b, quit == 2 ? "unplugged" : "stopped");
  say("stopped");
  return 0;
}
