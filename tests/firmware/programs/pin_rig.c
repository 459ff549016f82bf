/* A small pin-level rig for the robot board's driver tests (tests/firmware/test_robot_*.py): runs an
 * AVR ELF under libsimavr 1.6 and takes line commands on stdin, answering on stdout.
 *   ev CYCLE PORT BIT V     input pin PORT.BIT (e.g. B 0) to V at exactly CYCLE (queued, sorted)
 *   ranger I DELAY WIDTH    ranger I answers each TRIG fall: its echo line high DELAY cycles later,
 *                           for WIDTH cycles (WIDTH 0: never answers)
 *   imu_reg REG HEX         IMU (0x28) registers from REG, bytes in hex;  imu_nak 0|1
 *   adc CH MV               ADC channel CH input in mV (AVcc = 5000 mV)
 *   poke ADDR HEX           data-space bytes;  peek ADDR N -> "peek HEX"
 *   run CYCLE               run until the cycle is reached -> "at CYCLE SLEPT"
 *   stats                   -> "stats AWAKE MAX_CLI MAX_CLI_PC": cycles awake, and the longest stretch of
 *                           cycles run with interrupts disabled (ISR bodies included) and where it began
 *   stats_reset             start both figures again
 * Events printed while running: "trig I RISE FALL", "twi S ADDR" / "twi W BYTE" / "twi R BYTE" /
 * "twi P" (start, written, read, stop), "echo LINE V CYCLE".
 * A test fixture, not the rig: the bridge's pin side lives in tools/simavr_bridge. */
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include "avr_adc.h"
#include "avr_extint.h"
#include "avr_ioport.h"
#include "avr_twi.h"
#include "sim_avr.h"
#include "sim_elf.h"
#include "sim_irq.h"
#include "sim_cycle_timers.h"

typedef struct { uint64_t cycle; char port; uint8_t bit, value; } ev_t;
static ev_t evs[1 << 20];
static size_t n_ev, next_ev;
static avr_t *avr;
static uint64_t slept;
static const char ECHO_PORT[3] = {'L', 'L', 'B'};
static const uint8_t ECHO_BIT[3] = {0, 1, 5};
static uint64_t ranger_delay[6], ranger_width[6], trig_rise[6];
static uint8_t imu_regs[256], imu_ptr, imu_nak, imu_sel, imu_first;
static avr_irq_t *twi_irq;

static void lockstep_sleep(avr_t *a, avr_cycle_count_t how_long) { (void)a; slept += 1 + how_long; }

static void set_pin(char port, uint8_t bit, uint8_t v)
{
    avr_raise_irq(avr_io_getirq(avr, AVR_IOCTL_IOPORT_GETIRQ(port), bit), v);
}

static avr_cycle_count_t on_event(avr_t *a, avr_cycle_count_t when, void *param);

static void arm(void)
{
    avr_cycle_timer_cancel(avr, on_event, NULL);
    if (next_ev < n_ev) {
        uint64_t at = evs[next_ev].cycle;
        avr_cycle_timer_register(avr, at > avr->cycle ? at - avr->cycle : 0, on_event, NULL);
    }
}

static avr_cycle_count_t on_event(avr_t *a, avr_cycle_count_t when, void *param)
{
    (void)when;
    (void)param;
    while (next_ev < n_ev && evs[next_ev].cycle <= a->cycle) {
        ev_t *e = &evs[next_ev++];
        set_pin(e->port, e->bit, e->value);
        for (int k = 0; k < 3; ++k)
            if (e->port == ECHO_PORT[k] && e->bit == ECHO_BIT[k])
                printf("echo %d %u %llu\n", k, e->value, (unsigned long long)a->cycle);
    }
    return next_ev < n_ev ? evs[next_ev].cycle : 0;
}

static void insert(uint64_t cycle, char port, uint8_t bit, uint8_t v)
{
    size_t i = n_ev++;
    while (i > next_ev && evs[i - 1].cycle > cycle) {
        evs[i] = evs[i - 1];
        --i;
    }
    evs[i] = (ev_t){cycle, port, bit, v};
}

static void on_trig(avr_irq_t *irq, uint32_t value, void *param)
{
    const int i = (int)(intptr_t)param;
    if (value && !irq->value) trig_rise[i] = avr->cycle;
    if (!value && irq->value) {
        printf("trig %d %llu %llu\n", i, (unsigned long long)trig_rise[i], (unsigned long long)avr->cycle);
        if (ranger_width[i]) {
            const int k = i / 2;
            insert(avr->cycle + ranger_delay[i], ECHO_PORT[k], ECHO_BIT[k], 1);
            insert(avr->cycle + ranger_delay[i] + ranger_width[i], ECHO_PORT[k], ECHO_BIT[k], 0);
            arm();
        }
    }
}

static void on_twi(avr_irq_t *irq, uint32_t value, void *param)
{
    (void)irq;
    (void)param;
    avr_twi_msg_irq_t v;
    v.u.v = value;
    if (v.u.twi.msg & TWI_COND_STOP) {
        if (imu_sel) printf("twi P\n");
        imu_sel = 0;
    }
    if (v.u.twi.msg & TWI_COND_START) {
        imu_sel = 0;
        printf("twi S %02x\n", v.u.twi.addr);
        if ((v.u.twi.addr >> 1) == 0x28 && !imu_nak) {
            imu_sel = v.u.twi.addr;
            imu_first = !(v.u.twi.addr & 1);
            avr_raise_irq(twi_irq + TWI_IRQ_INPUT, avr_twi_irq_msg(TWI_COND_ACK, imu_sel, 1));
        }
    }
    if (!imu_sel) return;
    if (v.u.twi.msg & TWI_COND_WRITE) {
        avr_raise_irq(twi_irq + TWI_IRQ_INPUT, avr_twi_irq_msg(TWI_COND_ACK, imu_sel, 1));
        printf("twi W %02x\n", v.u.twi.data);
        if (imu_first) imu_ptr = v.u.twi.data, imu_first = 0;
        else imu_regs[imu_ptr++] = v.u.twi.data;
    }
    if (v.u.twi.msg & TWI_COND_READ) {
        const uint8_t d = imu_regs[imu_ptr++];
        printf("twi R %02x\n", d);
        avr_raise_irq(twi_irq + TWI_IRQ_INPUT, avr_twi_irq_msg(TWI_COND_READ, imu_sel, d));
    }
}

static avr_cycle_count_t on_target(avr_t *a, avr_cycle_count_t when, void *param)
{
    (void)when;
    (void)param;
    return a->cycle + 1;
}

/* interrupts-off stretches: simavr 1.6 runs one instruction per avr_run (run_cycle_limit 1) */
static uint64_t cli_since, cli_max, cli_max_pc, cli_pc, stats_cycle0, stats_slept0;
static int cli_on;

static void run_to(uint64_t target)
{
    avr_cycle_timer_register(avr, target > avr->cycle ? target - avr->cycle : 1, on_target, NULL);
    while (avr->cycle < target) {
        const uint32_t pc = avr->pc;
        const uint64_t c0 = avr->cycle;
        const int st = avr_run(avr);
        if (st == cpu_Done || st == cpu_Crashed) {
            printf("crashed %d\n", st);
            break;
        }
        const int off = !avr->sreg[S_I] && st == cpu_Running;
        if (off && !cli_on) cli_on = 1, cli_since = c0, cli_pc = pc;
        if (!off && cli_on) {
            cli_on = 0;
            if (c0 - cli_since > cli_max) cli_max = c0 - cli_since, cli_max_pc = cli_pc;
        }
    }
    avr_cycle_timer_cancel(avr, on_target, NULL);
}

int main(int argc, char **argv)
{
    if (argc != 2) {
        fprintf(stderr, "usage: pin_rig FILE.elf\n");
        return 2;
    }
    elf_firmware_t fw;
    memset(&fw, 0, sizeof fw);
    if (elf_read_firmware(argv[1], &fw) != 0) return 2;
    avr = avr_make_mcu_by_name("atmega2560");
    avr_init(avr);
    fw.frequency = 16000000;
    avr_load_firmware(avr, &fw);
    avr->frequency = 16000000;
    avr->vcc = avr->avcc = avr->aref = 5000;
    avr->sleep = lockstep_sleep;
    avr->log = LOG_WARNING;
    for (int n = 0; n < 8; ++n) avr_extint_set_strict_lvl_trig(avr, n, 0);
    /* the encoder inputs have pull-ups: externally driven, idle high until told */
    const struct { char port; uint8_t mask; } ext[] = {{'D', 0x0C}, {'E', 0x30}, {'B', 0x0F}};
    for (int i = 0; i < 3; ++i) {
        avr_ioport_external_t e = {.name = ext[i].port, .mask = ext[i].mask, .value = 0};
        avr_ioctl(avr, AVR_IOCTL_IOPORT_SET_EXTERNAL(ext[i].port), &e);
    }
    for (int b = 0; b < 4; ++b) set_pin('B', b, 0);
    set_pin('D', 2, 0), set_pin('D', 3, 0), set_pin('E', 4, 0), set_pin('E', 5, 0);
    for (int k = 0; k < 3; ++k) set_pin(ECHO_PORT[k], ECHO_BIT[k], 0);
    for (int i = 0; i < 6; ++i)
        avr_irq_register_notify(avr_io_getirq(avr, AVR_IOCTL_IOPORT_GETIRQ('A'), i), on_trig, (void *)(intptr_t)i);
    static const char *names[] = {"=twi.in", "=twi.out"};
    twi_irq = avr_alloc_irq(&avr->irq_pool, 0, 2, names);
    avr_irq_register_notify(twi_irq + TWI_IRQ_OUTPUT, on_twi, NULL);
    avr_connect_irq(twi_irq + TWI_IRQ_INPUT, avr_io_getirq(avr, AVR_IOCTL_TWI_GETIRQ(0), TWI_IRQ_INPUT));
    avr_connect_irq(avr_io_getirq(avr, AVR_IOCTL_TWI_GETIRQ(0), TWI_IRQ_OUTPUT), twi_irq + TWI_IRQ_OUTPUT);

    char line[1 << 16];
    while (fgets(line, sizeof line, stdin)) {
        char cmd[16], hex[1 << 15], port;
        unsigned long long a, b, c;
        unsigned bit, v;
        if (sscanf(line, "%15s", cmd) != 1) continue;
        if (!strcmp(cmd, "ev") && sscanf(line, "ev %llu %c %u %u", &a, &port, &bit, &v) == 4) {
            insert(a, port, (uint8_t)bit, (uint8_t)v);
            if (n_ev == 1 || a <= evs[next_ev].cycle) arm();
        } else if (!strcmp(cmd, "arm")) {
            arm();
        } else if (!strcmp(cmd, "ranger") && sscanf(line, "ranger %llu %llu %llu", &a, &b, &c) == 3) {
            ranger_delay[a] = b, ranger_width[a] = c;
        } else if (!strcmp(cmd, "imu_reg") && sscanf(line, "imu_reg %llu %32767s", &a, hex) == 2) {
            for (size_t i = 0; 2 * i + 1 < strlen(hex); ++i) {
                unsigned x;
                sscanf(hex + 2 * i, "%2x", &x);
                imu_regs[(a + i) & 0xFF] = (uint8_t)x;
            }
        } else if (!strcmp(cmd, "imu_nak") && sscanf(line, "imu_nak %u", &v) == 1) {
            imu_nak = (uint8_t)v;
        } else if (!strcmp(cmd, "adc") && sscanf(line, "adc %llu %llu", &a, &b) == 2) {
            avr_raise_irq(avr_io_getirq(avr, AVR_IOCTL_ADC_GETIRQ, ADC_IRQ_ADC0 + (int)a), (uint32_t)b);
        } else if (!strcmp(cmd, "poke") && sscanf(line, "poke %llu %32767s", &a, hex) == 2) {
            for (size_t i = 0; 2 * i + 1 < strlen(hex); ++i) {
                unsigned x;
                sscanf(hex + 2 * i, "%2x", &x);
                avr->data[a + i] = (uint8_t)x;
            }
        } else if (!strcmp(cmd, "peek") && sscanf(line, "peek %llu %llu", &a, &b) == 2) {
            printf("peek ");
            for (unsigned long long i = 0; i < b; ++i) printf("%02x", avr->data[a + i]);
            printf("\n");
        } else if (!strcmp(cmd, "run") && sscanf(line, "run %llu", &a) == 1) {
            run_to(a);
            printf("at %llu %llu\n", (unsigned long long)avr->cycle, (unsigned long long)slept);
        } else if (!strcmp(cmd, "stats")) {
            printf("stats %llu %llu 0x%llx\n", (unsigned long long)(avr->cycle - stats_cycle0 - (slept - stats_slept0)),
                   (unsigned long long)cli_max, (unsigned long long)cli_max_pc);
        } else if (!strcmp(cmd, "stats_reset")) {
            stats_cycle0 = avr->cycle, stats_slept0 = slept, cli_max = 0, cli_on = 0;
        } else if (!strcmp(cmd, "quit")) {
            break;
        } else {
            fprintf(stderr, "pin_rig: bad command: %s", line);
            return 3;
        }
        fflush(stdout);
    }
    return 0;
}
