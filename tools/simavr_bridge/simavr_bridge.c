/* simavr_bridge: runs an AVR ELF under libsimavr in lockstep, UART0 over a binary stdin/stdout protocol.
 *
 * The rig (hil/link/simavr.py) drives emulated time explicitly: it queues bytes for
 * the MCU's UART0 receiver and asks the bridge to run to a cycle; the reply carries
 * every byte the firmware transmitted, each stamped with the cycle its UDR write
 * happened. See README.md next to this file for the protocol.
 */
#include <errno.h>
#include <stdarg.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include <avr_uart.h>
#include <sim_avr.h>
#include <sim_elf.h>
#include <sim_irq.h>

#include "pins.h"

#define BRIDGE_VERSION 1
#define EXIT_USAGE 2    /* bad arguments or firmware file: one line on stderr */
#define EXIT_PROTOCOL 3 /* malformed request on stdin */
#define MAX_COUNTED 32  /* --count-calls: most function entry addresses */
#define RUN_CYCLE_LIMIT_NONE (~(avr_cycle_count_t)0) /* avr->run_cycle_limit: only the cycle timers bound a run */

enum mcu_report { MCU_RUNNING = 0, MCU_SLEEPING = 1, MCU_CRASHED = 2, MCU_DONE = 3 };

/* Growable byte buffer used for the RX queue and the reply under construction. */
typedef struct {
  uint8_t *data;
  size_t len, cap, head; /* head: first unconsumed byte (RX queue only) */
} bytebuf_t;

/* One function whose calls --count-calls counts: its entry address (bytes) and totals. */
typedef struct {
  uint32_t addr;
  uint64_t calls;  /* top-level entries (not while another counted function runs) */
  uint64_t cycles; /* cycles from entry to return, summed (interrupts inside included) */
} counted_fn_t;

/* The call profiler: after each instruction (avr_run executes one), did the PC enter a counted
 * function? A call is counted only when no counted function is running, so a routine's own
 * use of another counted routine is part of its cost, not a second call. */
typedef struct {
  int n;
  counted_fn_t fn[MAX_COUNTED];
  uint32_t lo, hi;      /* smallest and largest address: a cheap first test */
  int active;           /* index of the counted function running, -1 if none */
  uint16_t entry_sp;    /* SP right after entry: the function has returned once SP is above it */
  uint64_t entry_cycle;
} call_counter_t;

/* Everything the bridge holds: the simulated MCU and the two byte streams. */
typedef struct {
  avr_t *avr;
  avr_irq_t *uart_in;   /* UART_IRQ_INPUT of UART0 */
  int xoff;             /* the UART's RX FIFO is full: stop feeding */
  bytebuf_t rx_queue;   /* bytes waiting to enter the UART receiver */
  bytebuf_t tx_bytes;   /* bytes transmitted since the last reply */
  uint64_t *tx_cycles;  /* cycle of each of tx_bytes */
  size_t tx_cycles_cap;
  uint64_t last_tx_cycle;
  uint32_t idle_stop;   /* of the run in progress: 0, or cycles of TX silence that end it */
  bytebuf_t reply;
  call_counter_t calls; /* --count-calls; calls.n == 0: off, the run loop does no extra work */
  uint64_t *pc_cycles;  /* --profile: awake cycles per flash word, NULL when off */
  uint64_t pc_sleep;    /* --profile: cycles asleep */
  uint32_t pc_words;
  int per_instruction;  /* --per-instruction, --count-calls, --profile or --irq-off: one instruction per avr_run */
  int irq_off;          /* --irq-off: track the longest stretch run with interrupts disabled (request 'L') */
  int off_on;           /* in such a stretch now */
  uint64_t off_since, off_max;
  uint32_t off_pc, off_max_pc; /* byte address of the stretch's first instruction */
} bridge_t;

/* --irq-off: after each instruction, is the CPU running with SREG.I clear? A stretch runs from the end of
 * the instruction that cleared I (CLI, or an interrupt's entry: 0 cycles in simavr, 5 on the chip) to the
 * end of the one that set it again (SEI, RETI): the longest time an interrupt can wait. A run that slept
 * ends any stretch before the SLEEP and starts one at the wake-up's vector (sleeping is not running
 * with interrupts off). */
static void irq_off_close(bridge_t *br, uint64_t end) {
  if (br->off_on && end - br->off_since > br->off_max) br->off_max = end - br->off_since, br->off_max_pc = br->off_pc;
  br->off_on = 0;
}

static void irq_off_step(bridge_t *br, avr_t *avr, uint64_t c0, int state, int slept) {
  const int off = !avr->sreg[S_I] && state == cpu_Running;
  if (slept) irq_off_close(br, c0);
  if (off && !br->off_on) br->off_on = 1, br->off_since = avr->cycle, br->off_pc = avr->pc;
  if (!off) irq_off_close(br, avr->cycle);
}

static void die_usage(const char *msg, const char *arg) {
  fprintf(stderr, "simavr_bridge: %s%s\n", msg, arg ? arg : "");
  exit(EXIT_USAGE);
}

static void die_protocol(const char *msg, int op) {
  fprintf(stderr, "simavr_bridge: protocol error: %s (opcode 0x%02x)\n", msg, op & 0xff);
  exit(EXIT_PROTOCOL);
}

static void buf_reserve(bytebuf_t *b, size_t extra) {
  if (b->len + extra <= b->cap) return;
  size_t cap = b->cap ? b->cap : 1024;
  while (cap < b->len + extra) cap *= 2;
  b->data = realloc(b->data, cap);
  if (!b->data) {
    fprintf(stderr, "simavr_bridge: out of memory\n");
    exit(1);
  }
  b->cap = cap;
}

static void buf_put(bytebuf_t *b, const void *src, size_t n) {
  buf_reserve(b, n);
  memcpy(b->data + b->len, src, n);
  b->len += n;
}

static void put_u8(bytebuf_t *b, uint8_t v) { buf_put(b, &v, 1); }
static void put_le(bytebuf_t *b, uint64_t v, int nbytes) {
  uint8_t tmp[8];
  for (int i = 0; i < nbytes; i++) tmp[i] = (uint8_t)(v >> (8 * i));
  buf_put(b, tmp, (size_t)nbytes);
}

static uint64_t get_le(const uint8_t *p, int nbytes) {
  uint64_t v = 0;
  for (int i = nbytes - 1; i >= 0; i--) v = (v << 8) | p[i];
  return v;
}

/* Reads exactly n bytes of a request from stdin; EOF mid-request is a protocol error. */
static void read_exact(void *dst, size_t n, int op) {
  if (n && fread(dst, 1, n, stdin) != n) die_protocol("stdin ended inside a request", op);
}

static void flush_reply(bridge_t *br) {
  if (br->reply.len && fwrite(br->reply.data, 1, br->reply.len, stdout) != br->reply.len) exit(1);
  if (fflush(stdout) != 0) exit(1); /* the rig went away */
  br->reply.len = 0;
}

/* pins.c's replies go out through the bridge's reply buffer. */
static void pins_reply(const void *data, size_t n, void *ctx) {
  bridge_t *br = ctx;
  buf_put(&br->reply, data, n);
  flush_reply(br);
}

/* Set once the MCU is up: before that the bridge reports errors itself, in one line. */
static int simavr_log_on;

/* libsimavr's log goes to stderr: stdout carries the protocol. */
static void bridge_logger(avr_t *avr, const int level, const char *fmt, va_list ap) {
  (void)avr;
  if (!simavr_log_on || level > LOG_WARNING) return;
  fputs("simavr: ", stderr);
  vfprintf(stderr, fmt, ap);
}

/* Cycles the CPU spent asleep since power-on (simavr advances 1 + how_long per sleep). */
static uint64_t sleep_cycles;

/* Lockstep: a sleeping CPU jumps to the next timer without waiting in wall-clock time. */
static void lockstep_sleep(avr_t *avr, avr_cycle_count_t how_long) {
  (void)avr;
  sleep_cycles += 1 + how_long;
}

/* Only there to stop a sleeping CPU at the target. It stays armed for the next cycle: when a
 * SLEEP instruction ends exactly on the target, simavr fires due timers first and then sleeps
 * to the next one still pending; returning 0 here made that the next foreign timer (up to
 * 1,000 cycles later with none). Re-armed, the sleep ends 2 cycles past the target. run_to
 * cancels it once the run is over. */
static avr_cycle_count_t on_target_cycle(avr_t *avr, avr_cycle_count_t when, void *param) {
  (void)when;
  (void)param;
  return avr->cycle + 1;
}

/* A no-op timer: only there to end a run of avr_run_one (see on_uart_xon). */
static avr_cycle_count_t on_feed_due(avr_t *avr, avr_cycle_count_t when, void *param) {
  (void)avr;
  (void)when;
  (void)param;
  return 0;
}

static void on_uart_tx(struct avr_irq_t *irq, uint32_t value, void *param) {
  (void)irq;
  bridge_t *br = param;
  if (br->tx_bytes.len == br->tx_cycles_cap) {
    br->tx_cycles_cap = br->tx_cycles_cap ? 2 * br->tx_cycles_cap : 1024;
    br->tx_cycles = realloc(br->tx_cycles, br->tx_cycles_cap * sizeof *br->tx_cycles);
    if (!br->tx_cycles) exit(1);
  }
  br->tx_cycles[br->tx_bytes.len] = br->avr->cycle;
  put_u8(&br->tx_bytes, (uint8_t)value);
  br->last_tx_cycle = br->avr->cycle;
  if (br->idle_stop) { /* wake a sleeping CPU when the line has been idle long enough */
    avr_cycle_timer_cancel(br->avr, on_target_cycle, &br->idle_stop);
    avr_cycle_timer_register(br->avr, br->idle_stop, on_target_cycle, &br->idle_stop);
  }
}

static void on_uart_xon(struct avr_irq_t *irq, uint32_t value, void *param) {
  (void)irq;
  (void)value;
  bridge_t *br = param;
  br->xoff = 0;
  /* bytes are waiting: a timer due now ends avr_run_one's run after this instruction (later timer
   * registrations in the same instruction keep it the earliest), so run_to feeds them before the
   * next one, exactly where the one-instruction loop did */
  if (br->rx_queue.head < br->rx_queue.len) avr_cycle_timer_register(br->avr, 0, on_feed_due, br);
}

static void on_uart_xoff(struct avr_irq_t *irq, uint32_t value, void *param) {
  (void)irq;
  (void)value;
  ((bridge_t *)param)->xoff = 1;
}

/* Moves queued bytes into the UART receiver, one at a time, until its FIFO is full. */
static void feed_rx(bridge_t *br) {
  bytebuf_t *q = &br->rx_queue;
  while (q->head < q->len && !br->xoff) avr_raise_irq(br->uart_in, q->data[q->head++]);
  if (q->head == q->len) q->head = q->len = 0;
}

static uint8_t mcu_report(const avr_t *avr) {
  switch (avr->state) {
    case cpu_Sleeping: return MCU_SLEEPING;
    case cpu_Crashed: return MCU_CRASHED;
    case cpu_Done: return MCU_DONE;
    default: return MCU_RUNNING;
  }
}

static uint16_t stack_pointer(const avr_t *avr) { return (uint16_t)(avr->data[R_SPL] | avr->data[R_SPH] << 8); }

/* Called after each instruction with the PC before it: counts entries into counted functions. */
static void count_calls_step(call_counter_t *cc, const avr_t *avr, uint32_t prev_pc) {
  if (cc->active >= 0) {
    if (stack_pointer(avr) <= cc->entry_sp) return; /* still inside (or in an interrupt on top of it) */
    cc->fn[cc->active].cycles += avr->cycle - cc->entry_cycle;
    cc->active = -1;
  }
  uint32_t pc = avr->pc;
  if (pc < cc->lo || pc > cc->hi || pc == prev_pc) return;
  if (pc > prev_pc && pc - prev_pc <= 4) return; /* fell through from the previous routine (__subsf3 -> __addsf3) */
  for (int i = 0; i < cc->n; i++) {
    if (cc->fn[i].addr != pc) continue;
    cc->fn[i].calls++;
    cc->active = i;
    cc->entry_sp = stack_pointer(avr);
    cc->entry_cycle = avr->cycle;
    return;
  }
}

/* --profile: an instruction's cycles to its address, less the cycles the CPU slept inside it. */
static void profile_charge(bridge_t *br, uint32_t pc, uint64_t ran, uint64_t slept) {
  if (slept > ran) slept = ran;
  br->pc_sleep += slept;
  if (pc / 2 < br->pc_words) br->pc_cycles[pc / 2] += ran - slept;
}

static int mcu_stopped(const avr_t *avr) { return avr->state == cpu_Crashed || avr->state == cpu_Done; }

/* simavr lands a sleeping CPU one cycle past the timer it slept to and runs that timer there.
 * When the last run ended on the bridge's own timer and a firmware timer falls due exactly on
 * the cycle reached, resuming would run it a cycle early (at its own cycle, not one past it).
 * Take that cycle of sleep first, as an unbroken sleep would: where runs end then changes no
 * emulated cycle. (A timer due before the cycle reached means the sleep ended on it: nothing to do.) */
static void resume_split_sleep(bridge_t *br) {
  avr_t *avr = br->avr;
  const avr_cycle_timer_slot_t *next = avr->cycle_timers.timer; /* earliest first */
  if (avr->state != cpu_Sleeping || !next || next->when != avr->cycle) return;
  avr->cycle++;
  sleep_cycles++;
  if (br->pc_cycles) br->pc_sleep++;
}

/* Runs to `target` (or until the MCU stops, or until the line has been idle for idle_stop
 * cycles after at least one TX byte when idle_stop > 0). */
static void run_to(bridge_t *br, uint64_t target, uint32_t idle_stop) {
  avr_t *avr = br->avr;
  if (mcu_stopped(avr) || avr->cycle >= target) return;
  if (br->rx_queue.len && !br->xoff) feed_rx(br); /* bytes queued since the last run go in at its end */
  resume_split_sleep(br);
  /* simavr 1.6's avr_run_one runs on by itself while the CPU is running, no interrupt is pending
   * or waiting (interrupt_state 0: SEI, a raised vector, SLEEP all end it) and the next cycle timer
   * is not yet due (run_cycle_count: set by avr_cycle_timer_process and by every timer register
   * and cancel), each instruction stopping exactly where avr_callback_run_raw would have processed
   * timers and interrupts; avr_cycle_timer_reset caps it at 1 (one instruction per avr_run).
   * The target and idle stops are cycle timers, and XON with bytes queued ends the run (on_uart_xon):
   * every instruction, timer and interrupt happens at the cycle the one-instruction loop gave. */
  avr->run_cycle_limit = br->per_instruction ? 1 : RUN_CYCLE_LIMIT_NONE;
  br->idle_stop = idle_stop;
  avr_cycle_timer_register(avr, target - avr->cycle, on_target_cycle, br);
  while (avr->cycle < target) {
    if (br->rx_queue.len && !br->xoff) feed_rx(br);
    uint32_t prev_pc = avr->pc;
    uint64_t prev_cycle = 0, prev_sleep = 0;
    if (br->pc_cycles) prev_cycle = avr->cycle, prev_sleep = sleep_cycles; /* --profile only */
    const uint64_t c_start = avr->cycle, s_start = sleep_cycles;
    int state = avr_run(avr); /* to the next timer or interrupt (one instruction if per_instruction) */
    if (br->irq_off) irq_off_step(br, avr, c_start, state, sleep_cycles != s_start);
    if (br->calls.n) count_calls_step(&br->calls, avr, prev_pc);
    if (br->pc_cycles) profile_charge(br, prev_pc, avr->cycle - prev_cycle, sleep_cycles - prev_sleep);
    if (state == cpu_Done || state == cpu_Crashed) break;
    if (idle_stop && br->tx_bytes.len && avr->cycle - br->last_tx_cycle >= idle_stop) break;
  }
  avr_cycle_timer_cancel(avr, on_target_cycle, br);
  avr_cycle_timer_cancel(avr, on_target_cycle, &br->idle_stop);
  br->idle_stop = 0;
}

static void reply_run(bridge_t *br) {
  bytebuf_t *r = &br->reply;
  size_t n = br->tx_bytes.len;
  put_u8(r, 'r');
  put_le(r, br->avr->cycle, 8);
  put_u8(r, mcu_report(br->avr));
  put_le(r, br->rx_queue.len - br->rx_queue.head, 4);
  put_le(r, sleep_cycles, 8);
  put_le(r, n, 4);
  buf_put(r, br->tx_bytes.data, n);
  buf_reserve(r, 8 * n);
  for (size_t i = 0; i < n; i++) put_le(r, br->tx_cycles[i], 8);
  br->tx_bytes.len = 0;
  flush_reply(br);
}

/* Reply `c`: u16 n, then per counted function u32 address, u64 calls, u64 cycles (since power-on). */
static void reply_counts(bridge_t *br) {
  bytebuf_t *r = &br->reply;
  put_u8(r, 'c');
  put_le(r, (uint64_t)br->calls.n, 2);
  for (int i = 0; i < br->calls.n; i++) {
    put_le(r, br->calls.fn[i].addr, 4);
    put_le(r, br->calls.fn[i].calls, 8);
    put_le(r, br->calls.fn[i].cycles, 8);
  }
  flush_reply(br);
}

/* --count-calls ADDR[,ADDR...]: flash byte addresses (as avr-nm prints them), hex with 0x or decimal. */
static void parse_count_calls(call_counter_t *cc, const char *list) {
  const char *s = list;
  cc->active = -1;
  while (*s) {
    char *end;
    errno = 0;
    unsigned long v = strtoul(s, &end, 0);
    if (errno || end == s || (*end && *end != ',') || v > 0x3ffffUL) {
      fprintf(stderr, "simavr_bridge: bad --count-calls '%s' (expected flash byte addresses, e.g. 0x6256,0x67c8)\n",
              list);
      exit(EXIT_USAGE);
    }
    if (cc->n == MAX_COUNTED) {
      fprintf(stderr, "simavr_bridge: --count-calls takes at most %d addresses\n", MAX_COUNTED);
      exit(EXIT_USAGE);
    }
    cc->fn[cc->n++].addr = (uint32_t)v;
    s = *end ? end + 1 : end;
  }
  if (!cc->n) die_usage("--count-calls needs at least one address", NULL);
  cc->lo = cc->hi = cc->fn[0].addr;
  for (int i = 1; i < cc->n; i++) {
    if (cc->fn[i].addr < cc->lo) cc->lo = cc->fn[i].addr;
    if (cc->fn[i].addr > cc->hi) cc->hi = cc->fn[i].addr;
  }
}

static void check_elf_header(const char *path) {
  FILE *f = fopen(path, "rb");
  if (!f) {
    fprintf(stderr, "simavr_bridge: cannot open firmware %s: %s (build it first, e.g. make)\n", path,
            strerror(errno));
    exit(EXIT_USAGE);
  }
  uint8_t h[20];
  size_t n = fread(h, 1, sizeof h, f);
  fclose(f);
  if (n < sizeof h || memcmp(h, "\177ELF", 4) != 0) {
    fprintf(stderr, "simavr_bridge: %s is not an ELF file (pass the .elf the AVR build produces)\n", path);
    exit(EXIT_USAGE);
  }
  unsigned machine = h[5] == 2 ? (unsigned)(h[18] << 8 | h[19]) : (unsigned)(h[18] | h[19] << 8);
  if (machine != 83 /* EM_AVR */) {
    fprintf(stderr, "simavr_bridge: %s is an ELF for machine %u, not AVR (pass the AVR build's .elf)\n", path,
            machine);
    exit(EXIT_USAGE);
  }
}

static unsigned long parse_number(const char *s, const char *what) {
  char *end;
  errno = 0;
  unsigned long v = strtoul(s, &end, 0);
  if (errno || *end || !*s || v == 0) {
    fprintf(stderr, "simavr_bridge: bad %s '%s' (expected a positive integer)\n", what, s);
    exit(EXIT_USAGE);
  }
  return v;
}

#ifndef SIMAVR_LIB
#define SIMAVR_LIB "(not stated by the build)" /* the Makefile says which libsimavr it linked */
#endif

static const char usage[] =
    "usage: simavr_bridge [--mcu atmega2560] [--freq 16000000] [--baud 500000] [--count-calls ADDR[,ADDR...]]\n"
    "                     [--profile OUT.txt] [--per-instruction] [--irq-off] [--version] FILE.elf";

/* --profile: at exit, one line per flash byte address that ran ("0x%05x cycles"), after "sleep N". */
static void write_profile(const bridge_t *br, const char *path) {
  FILE *f = fopen(path, "w");
  if (!f) {
    fprintf(stderr, "simavr_bridge: cannot write the profile %s\n", path);
    return;
  }
  fprintf(f, "sleep %llu\n", (unsigned long long)br->pc_sleep);
  for (uint32_t w = 0; w < br->pc_words; w++)
    if (br->pc_cycles[w]) fprintf(f, "0x%05x %llu\n", (unsigned)(w * 2), (unsigned long long)br->pc_cycles[w]);
  fclose(f);
}

int main(int argc, char **argv) {
  const char *mcu = "atmega2560", *path = NULL, *count_calls = NULL, *profile = NULL;
  unsigned long freq = 16000000, baud = 500000;
  int per_instruction = 0, irq_off = 0;
  for (int i = 1; i < argc; i++) {
    if (!strcmp(argv[i], "--mcu") && i + 1 < argc) mcu = argv[++i];
    else if (!strcmp(argv[i], "--freq") && i + 1 < argc) freq = parse_number(argv[++i], "--freq");
    else if (!strcmp(argv[i], "--baud") && i + 1 < argc) baud = parse_number(argv[++i], "--baud");
    else if (!strcmp(argv[i], "--count-calls") && i + 1 < argc) count_calls = argv[++i];
    else if (!strcmp(argv[i], "--profile") && i + 1 < argc) profile = argv[++i];
    else if (!strcmp(argv[i], "--per-instruction")) per_instruction = 1;
    else if (!strcmp(argv[i], "--irq-off")) irq_off = 1;
    else if (!strcmp(argv[i], "--version")) {
      puts("simavr_bridge: libsimavr " SIMAVR_LIB);
      return 0;
    } else if (!strcmp(argv[i], "-h") || !strcmp(argv[i], "--help")) {
      puts(usage);
      return 0;
    } else if (argv[i][0] == '-' || path) die_usage("unexpected argument ", argv[i]);
    else path = argv[i];
  }
  if (!path) die_usage(usage, NULL);

  avr_global_logger_set(bridge_logger);
  check_elf_header(path);
  elf_firmware_t fw;
  memset(&fw, 0, sizeof fw);
  if (elf_read_firmware(path, &fw) != 0) die_usage("libsimavr could not load the ELF ", path);
  if (fw.mmcu[0] && strcmp(fw.mmcu, mcu) != 0) {
    fprintf(stderr, "simavr_bridge: %s was built for %s, not %s (pass --mcu %s or rebuild)\n", path, fw.mmcu, mcu,
            fw.mmcu);
    return EXIT_USAGE;
  }
  avr_t *avr = avr_make_mcu_by_name(mcu);
  if (!avr) {
    fprintf(stderr, "simavr_bridge: unknown MCU '%s' for libsimavr (try --mcu atmega2560)\n", mcu);
    return EXIT_USAGE;
  }
  avr_init(avr);
  if (fw.flashsize > avr->flashend + 1u) {
    fprintf(stderr, "simavr_bridge: %s has %u bytes of code, more than the %s's flash (%u)\n", path,
            (unsigned)fw.flashsize, mcu, (unsigned)avr->flashend + 1u);
    return EXIT_USAGE;
  }
  fw.frequency = (uint32_t)freq; /* the firmware carries no AVR_MCU section: set it here */
  avr_load_firmware(avr, &fw);
  avr->frequency = (uint32_t)freq;
  avr->sleep = lockstep_sleep;
  avr->log = LOG_WARNING;
  simavr_log_on = 1;

  static bridge_t br;
  br.avr = avr;
  br.calls.active = -1;
  br.irq_off = irq_off;
  br.per_instruction = per_instruction || count_calls || profile || irq_off; /* their hooks look after every instruction */
  if (count_calls) parse_count_calls(&br.calls, count_calls);
  if (profile) {
    br.pc_words = (avr->flashend + 1u) / 2u;
    br.pc_cycles = calloc(br.pc_words, sizeof *br.pc_cycles);
    if (!br.pc_cycles) die_usage("no memory for --profile", NULL);
  }
  uint32_t flags = 0;
  avr_ioctl(avr, AVR_IOCTL_UART_GET_FLAGS('0'), &flags);
  flags &= ~(uint32_t)(AVR_UART_FLAG_STDIO | AVR_UART_FLAG_POLL_SLEEP);
  avr_ioctl(avr, AVR_IOCTL_UART_SET_FLAGS('0'), &flags);
  br.uart_in = avr_io_getirq(avr, AVR_IOCTL_UART_GETIRQ('0'), UART_IRQ_INPUT);
  avr_irq_register_notify(avr_io_getirq(avr, AVR_IOCTL_UART_GETIRQ('0'), UART_IRQ_OUTPUT), on_uart_tx, &br);
  avr_irq_register_notify(avr_io_getirq(avr, AVR_IOCTL_UART_GETIRQ('0'), UART_IRQ_OUT_XON), on_uart_xon, &br);
  avr_irq_register_notify(avr_io_getirq(avr, AVR_IOCTL_UART_GETIRQ('0'), UART_IRQ_OUT_XOFF), on_uart_xoff, &br);

  pins_t *pins = pins_new(avr, read_exact, pins_reply, &br);

  static char outbuf[1 << 16];
  setvbuf(stdout, outbuf, _IOFBF, sizeof outbuf);

  /* hello: magic, version, ramend, frequency, baud, nominal cycles per UART byte (11 bits) */
  bytebuf_t *r = &br.reply;
  buf_put(r, "SBRG", 4);
  put_le(r, BRIDGE_VERSION, 2);
  put_le(r, avr->ramend, 2);
  put_le(r, freq, 4);
  put_le(r, baud, 4);
  put_le(r, (uint64_t)(freq * 11u + baud / 2) / baud, 4);
  flush_reply(&br);

  for (;;) {
    int op = getchar();
    if (op == EOF || op == 'Q') break;
    uint8_t hdr[12];
    switch (op) {
      case 'I': { /* u16 n, n bytes: queue for the MCU's receiver */
        read_exact(hdr, 2, op);
        size_t n = (size_t)get_le(hdr, 2);
        buf_reserve(&br.rx_queue, n);
        read_exact(br.rx_queue.data + br.rx_queue.len, n, op);
        br.rx_queue.len += n;
        break;
      }
      case 'R': { /* u64 target cycle, u32 idle_stop cycles (0: run to target) */
        read_exact(hdr, 12, op);
        run_to(&br, get_le(hdr, 8), (uint32_t)get_le(hdr + 8, 4));
        reply_run(&br);
        break;
      }
      case 'X': /* reset the MCU; pending RX is dropped (the UART is off after reset) */
        avr_reset(avr);
        br.rx_queue.head = br.rx_queue.len = 0;
        br.xoff = 0;
        br.calls.active = -1;
        pins_after_reset(pins);
        put_u8(r, 'x');
        put_le(r, avr->cycle, 8);
        flush_reply(&br);
        break;
      case 'P': { /* u16 addr, u16 n: read n bytes of the data space (registers, I/O, SRAM) */
        read_exact(hdr, 4, op);
        uint32_t addr = (uint32_t)get_le(hdr, 2), n = (uint32_t)get_le(hdr + 2, 2);
        if (addr + n > avr->ramend + 1u) die_protocol("peek beyond RAMEND", op);
        put_u8(r, 'p');
        put_le(r, n, 2);
        buf_put(r, avr->data + addr, n);
        flush_reply(&br);
        break;
      }
      case 'W': { /* u16 addr, u16 n, n bytes: write SRAM (e.g. paint the stack), no reply */
        read_exact(hdr, 4, op);
        uint32_t addr = (uint32_t)get_le(hdr, 2), n = (uint32_t)get_le(hdr + 2, 2);
        if (addr <= avr->ioend || addr + n > avr->ramend + 1u) die_protocol("poke outside SRAM", op);
        read_exact(avr->data + addr, n, op);
        break;
      }
      case 'L': /* --irq-off: longest interrupts-off stretch since the last 'L' (0 without it), then reset */
        put_u8(&br.reply, 'l');
        put_le(&br.reply, br.off_max, 8);
        put_le(&br.reply, br.off_max_pc, 4);
        flush_reply(&br);
        br.off_max = 0, br.off_max_pc = 0;
        break;
      case 'C': /* call counts of --count-calls (n = 0 without it) */
        reply_counts(&br);
        break;
      default:
        if (!pins_request(pins, op)) die_protocol("unknown request", op); /* G E S O: pins.c */
    }
  }
  if (profile) write_profile(&br, profile);
  avr_terminate(avr);
  return 0;
}
