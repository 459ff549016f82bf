/* pins: pin-level emulation for simavr_bridge (issue 20). See pins.h and README.md, "Pins".
 *
 * Inputs the rig drives (encoder channels, echo lines) each own one self-rescheduling cycle timer
 * that applies the pin's queued edges at their cycles (simavr's timer pool has 64 slots: never one
 * per edge). Each driven pin is declared externally driven (AVR_IOCTL_IOPORT_SET_EXTERNAL) with its
 * current level, so simavr 1.6 does not re-raise an enabled pull-up over it on a PORT or DDR write.
 * HC-SR04 responders watch their TRIG pin and answer a >= 10 us pulse on its falling edge with an
 * ECHO pulse on their echo input; a BNO055-class slave answers on simavr's TWI; ADC0-7 take
 * millivolts. Everything the firmware does that the rig needs (watched output pins, TRIG pulses,
 * writes to watched registers such as OCRnx, TWI transfers) is logged with its cycle for O.
 */
#include "pins.h"

#include <stdlib.h>
#include <string.h>

#include <avr_adc.h>
#include <avr_extint.h>
#include <avr_ioport.h>
#include <avr_twi.h>
#include <sim_cycle_timers.h>
#include <sim_io.h>
#include <sim_irq.h>

#define MAX_IN 24
#define MAX_OUT 32
#define MAX_RANGER 8
#define MAX_REG 32
#define MAX_IMU_PENDING 16
#define RANGE_TIMEOUT 0xFFFFFFFFu /* the part's ~38 ms pulse when nothing returns */
#define RANGE_SILENT 0xFFFFFFFEu  /* no pulse at all (a dead ranger) */

/* Kinds of logged events (the O reply). */
enum { EV_IN = 1, EV_OUT = 2, EV_TRIG = 3, EV_REG = 4, EV_TWI_READ = 5, EV_TWI_WRITE = 6, EV_ECHO = 7 };
/* Queued operations on a driven input. */
enum { OP_LOW = 0, OP_HIGH = 1, OP_ECHO_ON = 2, OP_ECHO_OFF = 3 };

typedef struct {
  uint64_t cycle;
  uint8_t op;
} pin_op_t;

/* An input the bridge drives. Its level is the rig's level OR any echo pulse in progress
 * (two rangers may share an echo line through diodes). */
typedef struct {
  pins_t *ps;
  avr_irq_t *irq;
  char port;
  uint8_t bit, id;
  pin_op_t *q;
  size_t head, len, cap;
  uint8_t rig_level, echoes, level;
  int armed;
  uint64_t armed_at;
  /* input capture pin (ICPn): latch ICRn at the edge's cycle, not at the cycle simavr got to it */
  uint16_t icr, tccra, tccrb;
} in_pin_t;

typedef struct {
  pins_t *ps;
  uint8_t id, last;
  int seen;
} out_pin_t;

typedef struct {
  pins_t *ps;
  uint8_t id, echo_in, trig_level;
  uint64_t rise;
  uint32_t range_um; /* what the next echo will say; RANGE_TIMEOUT / RANGE_SILENT */
} ranger_t;

/* A watched register: the hook sits in front of the register's own write handler (chained by hand:
 * simavr 1.6's write muxer has only a handful of slots, "Too many shared IO registers"). */
typedef struct {
  pins_t *ps;
  uint8_t id;
  avr_io_write_t prev; /* the handler that was there (the timer's), or NULL: store the byte */
  void *prev_param;
} reg_watch_t;

typedef struct {
  uint64_t cycle;
  uint8_t offset, n;
  uint8_t data[64];
} imu_sample_t;

struct pins_t {
  avr_t *avr;
  pins_read_fn read;
  pins_reply_fn reply;
  void *ctx;
  int n_in, n_out, n_ranger, n_reg;
  in_pin_t in[MAX_IN];
  out_pin_t out[MAX_OUT];
  ranger_t ranger[MAX_RANGER];
  reg_watch_t reg[MAX_REG];
  uint8_t ext_mask[26], ext_value[26]; /* per port letter: pins declared externally driven */
  uint32_t echo_delay, timeout_cycles, trig_min, ns_per_cm;
  /* TWI slave */
  int twi_on, twi_nak;
  uint8_t twi_addr, twi_selected, twi_ptr, twi_index;
  avr_irq_t *twi_in;
  uint8_t imu_regs[256];
  imu_sample_t imu_pending[MAX_IMU_PENDING];
  int imu_n;
  /* event log for O */
  uint8_t *log;
  size_t log_len, log_cap;
  uint8_t *scratch;
  size_t scratch_cap;
};

static void log_event(pins_t *ps, uint8_t kind, uint8_t id, uint16_t value) {
  if (ps->log_len + 12 > ps->log_cap) {
    ps->log_cap = ps->log_cap ? 2 * ps->log_cap : 4096;
    ps->log = realloc(ps->log, ps->log_cap);
    if (!ps->log) exit(1);
  }
  uint8_t *p = ps->log + ps->log_len;
  uint64_t c = ps->avr->cycle;
  for (int i = 0; i < 8; i++) p[i] = (uint8_t)(c >> (8 * i));
  p[8] = kind;
  p[9] = id;
  p[10] = (uint8_t)value;
  p[11] = (uint8_t)(value >> 8);
  ps->log_len += 12;
}

static uint64_t le(const uint8_t *p, int n) {
  uint64_t v = 0;
  for (int i = n - 1; i >= 0; i--) v = (v << 8) | p[i];
  return v;
}

static void protocol_error(const char *msg) {
  fprintf(stderr, "simavr_bridge: protocol error: %s\n", msg);
  exit(3);
}

/* ---- driven inputs ----------------------------------------------------------------------- */

static void set_external(pins_t *ps, char port, uint8_t bit, int level) {
  int k = port - 'A';
  ps->ext_mask[k] |= (uint8_t)(1u << bit);
  if (level) ps->ext_value[k] |= (uint8_t)(1u << bit);
  else ps->ext_value[k] &= (uint8_t)~(1u << bit);
  avr_ioport_external_t e = {.name = (unsigned)port, .mask = ps->ext_mask[k], .value = ps->ext_value[k]};
  avr_ioctl(ps->avr, AVR_IOCTL_IOPORT_SET_EXTERNAL(port), &e);
}

/* The Mega's input capture pins: ICP1 D4, ICP3 E7, ICP4 L0, ICP5 L1 (ICRn, TCCRnA, TCCRnB). */
static void icp_lookup(in_pin_t *p) {
  static const struct { char port; uint8_t bit; uint16_t icr, tccra, tccrb; } icp[] = {
      {'D', 4, 0x86, 0x80, 0x81}, {'E', 7, 0x96, 0x90, 0x91}, {'L', 0, 0xA6, 0xA0, 0xA1}, {'L', 1, 0x126, 0x120, 0x121}};
  p->icr = 0;
  for (size_t i = 0; i < sizeof icp / sizeof icp[0]; i++)
    if (icp[i].port == p->port && icp[i].bit == p->bit) p->icr = icp[i].icr, p->tccra = icp[i].tccra, p->tccrb = icp[i].tccrb;
}

/* simavr latches ICRn at the cycle its timer callback runs: one cycle late when the CPU slept to
 * it, up to 4 inside a multi-cycle instruction. The chip latches at the edge: with the timer in
 * normal mode at prescaler 1 (the board's free-running counters), move ICRn back by the lateness. */
static void icp_correct(pins_t *ps, in_pin_t *p, int rising, uint64_t late) {
  uint8_t *d = ps->avr->data;
  uint8_t b = d[p->tccrb], a = d[p->tccra];
  int ices = (b >> 6) & 1, cs = b & 7, wgm = (a & 3) | ((b >> 1) & 0x0c);
  if (!late || cs != 1 || wgm != 0 || ices != rising) return;
  uint16_t icr = (uint16_t)(d[p->icr] | d[p->icr + 1] << 8);
  icr = (uint16_t)(icr - late);
  d[p->icr] = (uint8_t)icr;
  d[p->icr + 1] = (uint8_t)(icr >> 8);
}

static void drive(pins_t *ps, in_pin_t *p, uint64_t due) {
  uint8_t level = p->rig_level || p->echoes;
  if (level == p->level) return;
  p->level = level;
  set_external(ps, p->port, p->bit, level);
  avr_raise_irq(p->irq, level);
  if (p->icr) icp_correct(ps, p, level, ps->avr->cycle - due);
  log_event(ps, EV_IN, p->id, level);
}

static void apply_op(pins_t *ps, in_pin_t *p, const pin_op_t *op) {
  switch (op->op) {
    case OP_LOW: p->rig_level = 0; break;
    case OP_HIGH: p->rig_level = 1; break;
    case OP_ECHO_ON: p->echoes++; break;
    case OP_ECHO_OFF: if (p->echoes) p->echoes--; break;
  }
  drive(ps, p, op->cycle);
}

static avr_cycle_count_t on_pin_due(avr_t *avr, avr_cycle_count_t when, void *param) {
  (void)when;
  in_pin_t *p = param;
  while (p->head < p->len && p->q[p->head].cycle <= avr->cycle) {
    pin_op_t op = p->q[p->head++];
    apply_op(p->ps, p, &op);
  }
  if (p->head == p->len) {
    p->head = p->len = 0;
    p->armed = 0;
    return 0;
  }
  p->armed_at = p->q[p->head].cycle;
  return p->armed_at;
}

/* Queues an operation (kept in cycle order) and (re)arms the pin's one timer if it is now earlier. */
static void schedule(pins_t *ps, in_pin_t *p, uint64_t cycle, uint8_t op) {
  if (p->len == p->cap) {
    if (p->head) { /* compact before growing */
      memmove(p->q, p->q + p->head, (p->len - p->head) * sizeof *p->q);
      p->len -= p->head;
      p->head = 0;
    }
    if (p->len == p->cap) {
      p->cap = p->cap ? 2 * p->cap : 64;
      p->q = realloc(p->q, p->cap * sizeof *p->q);
      if (!p->q) exit(1);
    }
  }
  size_t i = p->len++;
  while (i > p->head && p->q[i - 1].cycle > cycle) {
    p->q[i] = p->q[i - 1];
    i--;
  }
  p->q[i].cycle = cycle;
  p->q[i].op = op;
  uint64_t now = ps->avr->cycle, first = p->q[p->head].cycle;
  if (p->armed && p->armed_at <= first) return;
  if (p->armed) avr_cycle_timer_cancel(ps->avr, on_pin_due, p);
  p->armed = 1;
  p->armed_at = first;
  avr_cycle_timer_register(ps->avr, first > now ? first - now : 0, on_pin_due, p);
}

/* ---- watched outputs, TRIG and registers -------------------------------------------------- */

static void on_out_pin(struct avr_irq_t *irq, uint32_t value, void *param) {
  (void)irq;
  out_pin_t *o = param;
  uint8_t v = value & 1;
  if (o->seen && v == o->last) return;
  o->seen = 1;
  o->last = v;
  log_event(o->ps, EV_OUT, o->id, v);
}

static uint64_t echo_cycles(const pins_t *ps, uint32_t range_um) {
  /* width = range * ns_per_cm: range_um / 10^4 cm * ns_per_cm ns * freq / 10^9 */
  return ((uint64_t)range_um * ps->ns_per_cm * (ps->avr->frequency / 1000u) + 5000000000ull) / 10000000000ull;
}

static void on_trig_pin(struct avr_irq_t *irq, uint32_t value, void *param) {
  (void)irq;
  ranger_t *r = param;
  pins_t *ps = r->ps;
  uint8_t v = value & 1;
  if (v == r->trig_level) return;
  r->trig_level = v;
  uint64_t now = ps->avr->cycle;
  if (v) {
    r->rise = now;
    return;
  }
  uint64_t width = now - r->rise;
  log_event(ps, EV_TRIG, r->id, width > 0xFFFF ? 0xFFFF : (uint16_t)width);
  if (width < ps->trig_min || r->range_um == RANGE_SILENT) return;
  in_pin_t *e = &ps->in[r->echo_in];
  uint64_t on = now + ps->echo_delay;
  uint64_t len = r->range_um == RANGE_TIMEOUT ? ps->timeout_cycles : echo_cycles(ps, r->range_um);
  schedule(ps, e, on, OP_ECHO_ON);
  schedule(ps, e, on + (len ? len : 1), OP_ECHO_OFF);
  log_event(ps, EV_ECHO, r->id, r->range_um == RANGE_TIMEOUT ? 2 : 1);
}

static void on_reg_write(struct avr_t *avr, avr_io_addr_t addr, uint8_t v, void *param) {
  reg_watch_t *w = param;
  if (w->prev) w->prev(avr, addr, v, w->prev_param);
  else avr_core_watch_write(avr, addr, v);
  log_event(w->ps, EV_REG, w->id, v);
}

/* ---- the TWI slave (BNO055 class) -------------------------------------------------------- */

static void imu_latch_due(pins_t *ps) {
  int keep = 0;
  for (int i = 0; i < ps->imu_n; i++) {
    imu_sample_t *s = &ps->imu_pending[i];
    if (s->cycle <= ps->avr->cycle) memcpy(ps->imu_regs + s->offset, s->data, s->n);
    else ps->imu_pending[keep++] = *s;
  }
  ps->imu_n = keep;
}

/* Messages from simavr's TWI master (TWI_IRQ_OUTPUT): START carries SLA+R/W; WRITE a data byte
 * (the first one after SLA+W sets the register pointer); READ asks for the next byte. The slave
 * answers on TWI_IRQ_INPUT at once (ACK, or the byte for TWDR), as simavr expects. */
static void on_twi(struct avr_irq_t *irq, uint32_t value, void *param) {
  (void)irq;
  pins_t *ps = param;
  avr_twi_msg_irq_t m;
  m.u.v = value;
  uint8_t msg = m.u.twi.msg;
  if (msg & TWI_COND_STOP) ps->twi_selected = 0;
  if (msg & TWI_COND_START) {
    ps->twi_selected = 0;
    if ((m.u.twi.addr >> 1) == ps->twi_addr && !ps->twi_nak) {
      ps->twi_selected = m.u.twi.addr;
      ps->twi_index = 0;
      imu_latch_due(ps);
      avr_raise_irq(ps->twi_in, avr_twi_irq_msg(TWI_COND_ACK, ps->twi_selected, 1));
      if (m.u.twi.addr & 1) log_event(ps, EV_TWI_READ, ps->twi_ptr, 0);
    }
    return;
  }
  if (!ps->twi_selected) return;
  if (msg & TWI_COND_WRITE) {
    avr_raise_irq(ps->twi_in, avr_twi_irq_msg(TWI_COND_ACK, ps->twi_selected, 1));
    if (ps->twi_index++ == 0) ps->twi_ptr = m.u.twi.data;
    else {
      log_event(ps, EV_TWI_WRITE, ps->twi_ptr, m.u.twi.data);
      ps->imu_regs[ps->twi_ptr++] = m.u.twi.data;
    }
  }
  if (msg & TWI_COND_READ) avr_raise_irq(ps->twi_in, avr_twi_irq_msg(TWI_COND_READ, ps->twi_selected, ps->imu_regs[ps->twi_ptr++]));
}

static void imu_reset_regs(pins_t *ps) {
  memset(ps->imu_regs, 0, sizeof ps->imu_regs);
  ps->imu_regs[0x00] = 0xA0; /* CHIP_ID */
  ps->imu_regs[0x01] = 0xFB; /* ACC_ID */
  ps->imu_regs[0x02] = 0x32; /* MAG_ID */
  ps->imu_regs[0x03] = 0x0F; /* GYR_ID */
  /* OPR_MODE (0x3D) powers up as 0x00, CONFIG: the driver selects its fusion mode */
}

/* ---- requests ---------------------------------------------------------------------------- */

static uint8_t *payload(pins_t *ps, int op, size_t *n_out) {
  uint8_t h[2];
  ps->read(h, 2, op);
  size_t n = (size_t)le(h, 2);
  if (n > ps->scratch_cap) {
    ps->scratch = realloc(ps->scratch, n);
    if (!ps->scratch) exit(1);
    ps->scratch_cap = n;
  }
  ps->read(ps->scratch, n, op);
  *n_out = n;
  return ps->scratch;
}

static int port_ok(uint8_t port, uint8_t bit) { return port >= 'A' && port <= 'L' && port != 'I' && bit < 8; }

/* G: u16 len, records: 'i' port bit level (driven input), 'o' port bit (watched output),
 * 'r' port bit echo_input (ranger: TRIG pin, the driven input it echoes on), 'w' u16 addr (watched
 * register), 'p' u32 echo_delay u32 timeout u32 trig_min u32 ns_per_cm (cycles; ranger timing),
 * 't' addr7 (TWI slave). Ids are the order of declaration within each kind. Reply 'g'. */
static void configure(pins_t *ps, int op) {
  size_t n;
  uint8_t *p = payload(ps, op, &n), *end = p + n;
  avr_t *avr = ps->avr;
  while (p < end) {
    uint8_t tag = *p++;
    switch (tag) {
      case 'i': {
        if (end - p < 3 || !port_ok(p[0], p[1]) || ps->n_in == MAX_IN) protocol_error("bad pin input record");
        in_pin_t *in = &ps->in[ps->n_in];
        memset(in, 0, sizeof *in);
        in->ps = ps, in->port = (char)p[0], in->bit = p[1], in->id = (uint8_t)ps->n_in++;
        in->irq = avr_io_getirq(avr, AVR_IOCTL_IOPORT_GETIRQ(in->port), in->bit);
        if (!in->irq) protocol_error("no such port on this MCU");
        icp_lookup(in);
        in->rig_level = p[2] & 1;
        in->level = 0xFF;
        drive(ps, in, avr->cycle);
        p += 3;
        break;
      }
      case 'o': case 'r': {
        int need = tag == 'o' ? 2 : 3;
        if (end - p < need || !port_ok(p[0], p[1])) protocol_error("bad pin output record");
        avr_irq_t *irq = avr_io_getirq(avr, AVR_IOCTL_IOPORT_GETIRQ(p[0]), p[1]);
        if (!irq) protocol_error("no such port on this MCU");
        if (tag == 'o') {
          if (ps->n_out == MAX_OUT) protocol_error("too many watched outputs");
          out_pin_t *o = &ps->out[ps->n_out];
          o->ps = ps, o->id = (uint8_t)ps->n_out++, o->seen = 0;
          avr_irq_register_notify(irq, on_out_pin, o);
        } else {
          if (ps->n_ranger == MAX_RANGER || p[2] >= ps->n_in) protocol_error("bad ranger record (declare its echo input first)");
          ranger_t *r = &ps->ranger[ps->n_ranger];
          memset(r, 0, sizeof *r);
          r->ps = ps, r->id = (uint8_t)ps->n_ranger++, r->echo_in = p[2], r->range_um = RANGE_TIMEOUT;
          avr_irq_register_notify(irq, on_trig_pin, r);
        }
        p += need;
        break;
      }
      case 'w': {
        if (end - p < 2 || ps->n_reg == MAX_REG) protocol_error("bad register record");
        uint16_t addr = (uint16_t)le(p, 2);
        if (addr < 32 || addr > avr->ioend || addr - 32 >= MAX_IOs) protocol_error("watched register outside the I/O space");
        reg_watch_t *w = &ps->reg[ps->n_reg];
        w->ps = ps, w->id = (uint8_t)ps->n_reg++;
        w->prev = avr->io[addr - 32].w.c;
        w->prev_param = avr->io[addr - 32].w.param;
        avr->io[addr - 32].w.c = on_reg_write;
        avr->io[addr - 32].w.param = w;
        p += 2;
        break;
      }
      case 'p':
        if (end - p < 16) protocol_error("bad ranger timing record");
        ps->echo_delay = (uint32_t)le(p, 4), ps->timeout_cycles = (uint32_t)le(p + 4, 4);
        ps->trig_min = (uint32_t)le(p + 8, 4), ps->ns_per_cm = (uint32_t)le(p + 12, 4);
        p += 16;
        break;
      case 't':
        if (end - p < 1) protocol_error("bad TWI record");
        if (!ps->twi_on) {
          avr_irq_register_notify(avr_io_getirq(avr, AVR_IOCTL_TWI_GETIRQ(0), TWI_IRQ_OUTPUT), on_twi, ps);
          ps->twi_in = avr_io_getirq(avr, AVR_IOCTL_TWI_GETIRQ(0), TWI_IRQ_INPUT);
          ps->twi_on = 1;
        }
        ps->twi_addr = p[0] & 0x7F;
        p += 1;
        break;
      default: protocol_error("unknown pin configuration record");
    }
  }
  ps->reply("g", 1, ps->ctx);
}

/* E: u16 len, records of u64 cycle, u8 input id, u8 level: edges for the driven inputs. No reply. */
static void edges(pins_t *ps, int op) {
  size_t n;
  uint8_t *p = payload(ps, op, &n);
  if (n % 10) protocol_error("edge records are 10 bytes");
  for (size_t i = 0; i < n; i += 10) {
    uint8_t id = p[i + 8];
    if (id >= ps->n_in) protocol_error("edge for an undeclared input");
    schedule(ps, &ps->in[id], le(p + i, 8), p[i + 9] ? OP_HIGH : OP_LOW);
  }
}

/* S: u16 len, records: 'r' id u32 range_um (the next echo; 0xFFFFFFFF the timeout pulse,
 * 0xFFFFFFFE none), 'i' u64 latch cycle, u8 register offset, u8 n, n bytes (an IMU sample, visible
 * from the first transfer that starts at or after its cycle), 'a' channel u16 mV (ADC0-7), 'n' u8
 * (1: the IMU NAKs its address). No reply. */
static void state(pins_t *ps, int op) {
  size_t n;
  uint8_t *p = payload(ps, op, &n), *end = p + n;
  while (p < end) {
    uint8_t tag = *p++;
    switch (tag) {
      case 'r':
        if (end - p < 5 || p[0] >= ps->n_ranger) protocol_error("bad range record");
        ps->ranger[p[0]].range_um = (uint32_t)le(p + 1, 4);
        p += 5;
        break;
      case 'i': {
        if (end - p < 10 || end - p < 10 + p[9] || p[9] > 64 || p[8] + p[9] > 256) protocol_error("bad IMU record");
        if (ps->imu_n == MAX_IMU_PENDING && ps->imu_pending[1].cycle <= ps->avr->cycle) {
          /* no transfer since (an IMU that NAKs): the oldest is superseded by a newer one already due */
          memmove(ps->imu_pending, ps->imu_pending + 1, (MAX_IMU_PENDING - 1) * sizeof *ps->imu_pending);
          ps->imu_n--;
        }
        if (ps->imu_n == MAX_IMU_PENDING) protocol_error("more than 16 IMU samples pending");
        imu_sample_t *s = &ps->imu_pending[ps->imu_n++];
        s->cycle = le(p, 8), s->offset = p[8], s->n = p[9];
        memcpy(s->data, p + 10, s->n);
        p += 10 + s->n;
        break;
      }
      case 'a': {
        if (end - p < 3) protocol_error("bad ADC record");
        if (p[0] > 7) protocol_error("ADC channel above 7 (simavr 1.6 reads only ADC0-7)");
        avr_raise_irq(avr_io_getirq(ps->avr, AVR_IOCTL_ADC_GETIRQ, ADC_IRQ_ADC0 + p[0]), (uint32_t)le(p + 1, 2));
        p += 3;
        break;
      }
      case 'n':
        if (end - p < 1) protocol_error("bad NAK record");
        ps->twi_nak = p[0] & 1;
        p += 1;
        break;
      default: protocol_error("unknown pin state record");
    }
  }
}

/* O: reply 'o', u32 n, n x (u64 cycle, u8 kind, u8 id, u16 value) since the last O. */
static void collect(pins_t *ps) {
  uint32_t n = (uint32_t)(ps->log_len / 12);
  size_t total = 5 + ps->log_len;
  if (total > ps->scratch_cap) {
    ps->scratch = realloc(ps->scratch, total);
    if (!ps->scratch) exit(1);
    ps->scratch_cap = total;
  }
  ps->scratch[0] = 'o';
  for (int i = 0; i < 4; i++) ps->scratch[1 + i] = (uint8_t)(n >> (8 * i));
  memcpy(ps->scratch + 5, ps->log, ps->log_len);
  ps->reply(ps->scratch, total, ps->ctx);
  ps->log_len = 0;
}

int pins_request(pins_t *ps, int op) {
  switch (op) {
    case 'G': configure(ps, op); return 1;
    case 'E': edges(ps, op); return 1;
    case 'S': state(ps, op); return 1;
    case 'O': collect(ps); return 1;
    default: return 0;
  }
}

/* simavr 1.6 resets every INT to strict level triggering: with ISCn = 00 (the reset default) it then
 * fires a timer every cycle while the pin is low, even when the INT is masked. */
static void loosen_level_trigger(avr_t *avr) {
  for (uint8_t i = 0; i < 8; i++) avr_extint_set_strict_lvl_trig(avr, i, 0);
}

void pins_after_reset(pins_t *ps) {
  loosen_level_trigger(ps->avr);
  for (int i = 0; i < ps->n_in; i++) { /* the port registers are back at 0: raise the levels again */
    in_pin_t *p = &ps->in[i];
    set_external(ps, p->port, p->bit, p->level);
    avr_raise_irq(p->irq, p->level);
  }
  ps->twi_selected = 0;
}

pins_t *pins_new(avr_t *avr, pins_read_fn read, pins_reply_fn reply, void *ctx) {
  pins_t *ps = calloc(1, sizeof *ps);
  if (!ps) exit(1);
  ps->avr = avr, ps->read = read, ps->reply = reply, ps->ctx = ctx;
  uint32_t f = avr->frequency;
  ps->echo_delay = (uint32_t)((uint64_t)f * 460 / 1000000); /* ~460 us: the module's 8-cycle 40 kHz burst and set-up */
  ps->timeout_cycles = (uint32_t)((uint64_t)f * 38 / 1000);                 /* ~38 ms */
  ps->trig_min = f / 100000u;                                                /* 10 us */
  ps->ns_per_cm = 58300;
  if (!avr->vcc) avr->vcc = 5000;
  if (!avr->avcc) avr->avcc = 5000;
  if (!avr->aref) avr->aref = 5000;
  imu_reset_regs(ps);
  loosen_level_trigger(avr);
  return ps;
}
