/* The IMU (BNO055 class, address 0x28) over interrupt-driven TWI. TWINT is never polled (simavr
 * 1.6's TWI only advances through its interrupt); the state machine below runs one transfer at a
 * time: START, SLA+W, the register address (and data for a write), then for a read a repeated
 * START, SLA+R and the bytes, ACKing all but the last. SLA+W is accepted with status 0x18 (the
 * chip) or 0x28 (simavr 1.6). Registers (page 0): ACC_DATA 0x08-0x0D (mg with UNIT_SEL bit 0),
 * GYR_DATA 0x14-0x19 (16 LSB per deg/s), EUL_HEADING 0x1A-0x1B (16 LSB per degree, clockwise),
 * UNIT_SEL 0x3B, OPR_MODE 0x3D (0x08: IMU fusion, accelerometer + gyroscope). */
#include <avr/interrupt.h>
#include <avr/io.h>
#include <avr/sleep.h>
#include <util/atomic.h>
#include "board.h"
#include "pins.h"
#include "robot.h"

#define REG_ACC_DATA 0x08
#define REG_UNIT_SEL 0x3B
#define REG_OPR_MODE 0x3D
#define UNIT_SEL_MG 0x01    /* acc mg, gyro deg/s, Euler degrees, Windows orientation */
#define OPR_MODE_IMU 0x08
#define READ_LEN 20         /* 0x08..0x1B: acc xyz, mag xyz, gyro xyz, heading */
#define TWBR_400K 12        /* (16 MHz / 400 kHz - 16) / 2; simavr takes 9 us per byte whatever */
#define XFER_TIMEOUT_CYCLES (4UL * 16000UL)

#define TW_GO (_BV(TWINT) | _BV(TWEN) | _BV(TWIE))
enum : uint8_t { X_IDLE, X_BUSY, X_DONE, X_NAK, X_ERROR };

extern "C" {
__attribute__((used)) volatile uint16_t robot_imu_reads;
}
static volatile uint8_t xfer;         /* X_* */
static volatile uint8_t reading;      /* the read phase (after the repeated START) has begun */
static uint8_t wbuf[2];
static volatile uint8_t wlen, widx, rlen, ridx;
static volatile uint8_t rbuf[READ_LEN];
static uint32_t xfer_start;

static inline void stop(uint8_t result)
{
    TWCR = _BV(TWINT) | _BV(TWEN) | _BV(TWSTO); /* no TWIE: idle until the next START */
    xfer = result;
}

ISR(TWI_vect)
{
    switch (TWSR & 0xF8) {
    case 0x08: /* START */
    case 0x10: /* repeated START */
        TWDR = (uint8_t)(IMU_TWI_ADDR << 1) | (reading ? 1 : 0);
        TWCR = TW_GO;
        break;
    case 0x18: /* SLA+W ACK (the chip) */
    case 0x28: /* data ACK; also SLA+W ACK in simavr 1.6 */
        if (widx < wlen) {
            TWDR = wbuf[widx++];
            TWCR = TW_GO;
        } else if (rlen != 0) {
            reading = 1;
            TWCR = TW_GO | _BV(TWSTA);
        } else {
            stop(X_DONE);
        }
        break;
    case 0x40: /* SLA+R ACK */
        TWCR = rlen > 1 ? (uint8_t)(TW_GO | _BV(TWEA)) : (uint8_t)TW_GO;
        break;
    case 0x50: /* data received, ACK sent */
        rbuf[ridx++] = TWDR;
        TWCR = ridx + 1 < rlen ? (uint8_t)(TW_GO | _BV(TWEA)) : (uint8_t)TW_GO;
        break;
    case 0x58: /* data received, NACK sent: the last byte */
        rbuf[ridx++] = TWDR;
        stop(X_DONE);
        break;
    case 0x20: /* SLA+W NACK */
    case 0x30: /* data NACK */
    case 0x48: /* SLA+R NACK */
        stop(X_NAK);
        break;
    default: /* arbitration lost, bus error */
        stop(X_ERROR);
        break;
    }
}

static void start(const uint8_t *w, uint8_t nw, uint8_t nr)
{
    for (uint8_t i = 0; i < nw; ++i) wbuf[i] = w[i];
    wlen = nw;
    widx = 0;
    rlen = nr;
    ridx = 0;
    reading = 0;
    xfer = X_BUSY;
    xfer_start = board_cycles();
    TWCR = TW_GO | _BV(TWSTA);
}

/* Sleep until the transfer ends (any interrupt wakes the CPU; Timer1's overflow at least every
 * 4.1 ms); a transfer that does not end in XFER_TIMEOUT_CYCLES resets the TWI. */
static uint8_t wait(void)
{
    for (;;) {
        cli();
        const uint8_t x = xfer;
        if (x != X_BUSY) {
            sei();
            xfer = X_IDLE;
            return x;
        }
        if (board_cycles() - xfer_start > XFER_TIMEOUT_CYCLES) {
            TWCR = 0; /* release the bus and the state machine */
            xfer = X_IDLE;
            sei();
            return X_ERROR;
        }
        sleep_enable();
        sei();
        sleep_cpu();
        sleep_disable();
    }
}

static void note(uint8_t x)
{
    const uint8_t f = x == X_NAK ? ROBOT_FAULT_IMU_NAK : x == X_ERROR ? ROBOT_FAULT_IMU_TIMEOUT : 0;
    robot_faults |= f;
    robot_faults_seen |= f;
}

static uint8_t configured; /* UNIT_SEL and OPR_MODE acknowledged */

static uint8_t write_reg(uint8_t reg, uint8_t value)
{
    const uint8_t w[2] = {reg, value};
    start(w, 2, 0);
    const uint8_t x = wait();
    note(x);
    return x == X_DONE;
}

/* The part answers only ~650 ms after power-on: until both writes are acknowledged each read first
 * tries them again (its default units would otherwise be m/s^2, not mg). */
static void configure(void)
{
    configured = write_reg(REG_UNIT_SEL, UNIT_SEL_MG) && write_reg(REG_OPR_MODE, OPR_MODE_IMU);
}

void imu_init(void)
{
    PORTD |= _BV(0) | _BV(1); /* SCL, SDA: the internal pull-ups (the module has its own too) */
    TWSR = 0;                 /* prescaler 1 */
    TWBR = TWBR_400K;
    configure();
}

void imu_start_read(void)
{
    if (xfer == X_BUSY) return;
    if (!configured) configure();
    const uint8_t reg = REG_ACC_DATA;
    start(&reg, 1, READ_LEN);
}

uint8_t imu_finish_read(ImuSample *out)
{
    const uint8_t x = wait();
    note(x);
    if (x != X_DONE) return 0;
    for (uint8_t i = 0; i < 3; ++i) out->acc_mg[i] = (int16_t)(rbuf[2 * i] | (uint16_t)rbuf[2 * i + 1] << 8);
    out->gyro_z = (int16_t)(rbuf[16] | (uint16_t)rbuf[17] << 8);
    out->heading = (uint16_t)(rbuf[18] | (uint16_t)rbuf[19] << 8);
    ++robot_imu_reads;
    return 1;
}

int16_t imu_heading_to_binary(uint16_t heading)
{
    /* clockwise 1/16 deg -> counter-clockwise k in 0..5759, then k * 65536 / 5760 = k * 512 / 45,
     * rounded (never a tie: 1024 k is even, 45 odd); 5760 maps to 65536 = 0 */
    const uint16_t h = heading % 5760u;
    const uint16_t k = h == 0 ? 0 : (uint16_t)(5760u - h);
    return (int16_t)(uint16_t)(((uint32_t)k * 1024u + 45u) / 90u);
}

int16_t imu_gyro_to_core(int16_t gyro_z)
{
    /* 16 LSB per deg/s -> 262.144 LSB per deg/s: x 16.384 = x 2048 / 125, rounded half away */
    const int32_t n = (int32_t)gyro_z * 2048;
    const int32_t v = n >= 0 ? (n + 62) / 125 : -((-n + 62) / 125);
    return (int16_t)(v > 32767 ? 32767 : v < -32768 ? -32768 : v);
}
