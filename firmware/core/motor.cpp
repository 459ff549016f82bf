/* Inverse motor model (PIPELINE.md stage 6): what a board writes to its H-bridges.
 *
 * Voltages are int32 in MOTOR_U = 1/16 mV, so the only float work per wheel is the torque times
 * one constant (R I as a voltage) and its conversion; the division that gives the duty produces
 * just the 8 bits of the count (a restoring division), not a float quotient. A float version of
 * the same equations cost 11,200 cycles for four wheels on the AVR, the first integer one 4,000.
 * This one computes the same counts for every input with narrower arithmetic where the ranges allow
 * (16-bit products for the back-EMF, 16 x 32 for the driver's drop, shifts for 510 |u|, an unrolled division
 * whose quotient bits enter the dividend's low byte) and the per-step constants read once. */
#include "motor.h"
#include "mathf.h"
#include "fault_inject.h"

static const int16_t TICKS_MAX = 4000; /* |ticks| per interval taken into account (x MOTOR_KE_Q4_MAX < 2^31) */
/* the narrow division's range: 2 den 2^8 shifted left once stays below 2^32 */
static const int32_t DEN_NARROW = 4194304L;

int32_t motor_ke_q4(float dt, uint8_t dt_nominal, const Model &m)
{
    if (dt_nominal) return m.mot_ke_q4;
    const float k = m.mot_ke_q4_s / dt + 0.5f; /* off-schedule interval: one division */
    return k < (float)MOTOR_KE_Q4_MAX ? (int32_t)k : MOTOR_KE_Q4_MAX;
}

/** floor(n / d) for n < 256 d: eight steps of a restoring division on 32 bits (any d). */
static uint8_t div_u8_wide(uint32_t n, uint32_t d)
{
    uint8_t q = 0;
    uint32_t dd = d << 7;
    for (uint8_t bit = 0x80; bit != 0; bit >>= 1, dd >>= 1) {
        if (n >= dd) {
            n -= dd;
            q |= bit;
        }
    }
    return q;
}

/** One step of div_u8_narrow: shift the remainder (above the low byte) and n's next bit up, subtract
 *  d 2^8 where it fits and put the quotient bit in at the bottom. */
static inline uint32_t div_step(uint32_t w, uint32_t dd)
{
    w <<= 1;
    if (w >= dd) w = (w - dd) | 1UL;
    return w;
}

/** floor(n / d) for n < 256 d and d < 2^23: the same quotient, n shifted left under d 2^8 eight times
 *  (n's bits leave the low byte as the quotient's bits enter it); unrolled. */
static inline uint8_t div_u8_narrow(uint32_t n, uint32_t d)
{
    const uint32_t dd = d << 8;
    uint32_t w = div_step(n, dd);
    w = div_step(w, dd);
    w = div_step(w, dd);
    w = div_step(w, dd);
    w = div_step(w, dd);
    w = div_step(w, dd);
    w = div_step(w, dd);
    w = div_step(w, dd);
    return (uint8_t)w;
}

/** The per-step constants of the four wheels (read once). */
struct MotorStep {
    float k_drive, k_back;
    uint32_t ir_lim_bits;
    int32_t ir_lim, vdrop, v_u;
    uint32_t rr_q16;
    uint16_t ke_hi;   /* ke_q4 = 16 ke_hi + ke_lo */
    uint8_t ke_lo;
};

static inline MotorStep motor_step(int32_t ke_q4, int32_t v_u, const Model &m)
{
    MotorStep s;
    s.k_drive = m.mot_k_ir_drive;
    s.k_back = m.mot_k_ir_back;
    s.ir_lim_bits = f_bits(m.mot_ir_lim_f);
    s.ir_lim = m.mot_ir_lim;
    s.vdrop = m.mot_vdrop_u;
    s.v_u = v_u;
    s.rr_q16 = m.mot_rr_q16;
    s.ke_hi = (uint16_t)((uint32_t)ke_q4 >> 4); /* ke_q4 <= MOTOR_KE_Q4_MAX < 2^20 */
    s.ke_lo = (uint8_t)(ke_q4 & 15);
    return s;
}

/** floor(at ke_q4 / 16) and its ceiling, as at ke_hi + at ke_lo / 16 (16 x 16 and 16 x 4 bit products). */
static inline uint32_t emf_floor(uint16_t at, const MotorStep &k)
{
    return (uint32_t)at * k.ke_hi + (uint16_t)((uint16_t)(at * k.ke_lo) >> 4);
}
static inline uint32_t emf_ceil(uint16_t at, const MotorStep &k)
{
    return (uint32_t)at * k.ke_hi + (uint16_t)((uint16_t)(at * k.ke_lo + 15U) >> 4);
}

/** (DRV_RDROP / R) |R I| in MOTOR_U: ((air >> 8) rr >> 8) + ((air & 0xFF) rr >> 16), air < 2^21. */
static inline uint32_t drop_of(uint32_t air, const MotorStep &k)
{
    const uint16_t hi = (uint16_t)(air >> 8);
    const uint8_t lo = (uint8_t)air;
    return (((uint32_t)hi * k.rr_q16) >> 8) + (((uint32_t)lo * k.rr_q16) >> 16);
}

/** One wheel (v_u > 0): the count for `torque` at `ticks` per interval (out of line: one copy, called
 *  four times, keeps the per-step constants out of the caller's registers). */
static __attribute__((noinline)) int16_t wheel_duty(float torque, int32_t ticks32, const MotorStep &k)
{
    const int16_t full = (int16_t)MH_PWM_MAX;
    const int16_t ticks = ticks32 > TICKS_MAX ? TICKS_MAX : ticks32 < -TICKS_MAX ? (int16_t)-TICKS_MAX
                                                                                   : (int16_t)ticks32;
    /* R I: the current is T / (eta Kt) when driving (T and the speed agree in sign, or no speed),
     * T eta / Kt when back-driven; the driver's current limit caps it */
    const uint8_t t_neg = (uint8_t)(f_bits(torque) >> 24) >> 7;
    const uint8_t driving = ticks == 0 || t_neg == (ticks < 0 ? 1 : 0);
    const float x = torque * (driving ? k.k_drive : k.k_back);
    const uint32_t xb = f_bits(x);
    int32_t ir;
    if ((xb & F_ABS) >= k.ir_lim_bits) ir = (xb & F_SIGN) ? -k.ir_lim : k.ir_lim;
    else ir = (int32_t)x;
    /* + Ke w = floor(ticks ke_q4 / 16) */
    const int32_t u = ticks < 0 ? ir - (int32_t)emf_ceil((uint16_t)-ticks, k) : ir + (int32_t)emf_floor((uint16_t)ticks, k);
    if (u == 0) return 0;
    /* the driver's drop: DRV_VDROP sgn(I) + DRV_RDROP I = DRV_VDROP sgn(I) + (DRV_RDROP / R) R I */
    int32_t den;
    if (ir > 0) {
        const int32_t drop = (int32_t)drop_of((uint32_t)ir, k) + k.vdrop;
        den = u > 0 ? k.v_u - drop : k.v_u + drop;
    } else if (ir < 0) {
        const int32_t drop = (int32_t)drop_of((uint32_t)-ir, k) + k.vdrop; /* minus the signed drop */
        den = u > 0 ? k.v_u + drop : k.v_u - drop;
    } else {
        den = k.v_u;
    }
    if (den <= 0) return u > 0 ? full : (int16_t)-full; /* the driver takes the whole bus */
    const uint32_t au = (uint32_t)(u < 0 ? -u : u);
    if (au >= (uint32_t)den) return u > 0 ? full : (int16_t)-full; /* |d| >= 1: saturated */
    /* floor(255 u / den + 1/2): round half up; for u < 0 that is -ceil(255 |u| / den - 1/2) */
    const uint32_t a2 = au << 1;
    const uint32_t n = ((a2 << 8) - a2) + (uint32_t)den - (u < 0 ? 1UL : 0UL); /* 510 au + den (- 1) */
    const uint8_t q = den < DEN_NARROW ? div_u8_narrow(n, 2UL * (uint32_t)den)
                                       : div_u8_wide(n, 2UL * (uint32_t)den);
    return u > 0 ? (int16_t)q : (int16_t)-(int16_t)q;
}

int16_t motor_duty(float torque, int32_t ticks, int32_t ke_q4, int32_t v_u, const Model &m)
{
    if (v_u <= 0) return 0;
    return wheel_duty(torque, ticks, motor_step(ke_q4, v_u, m));
}

uint8_t motor_duties(const float torque[4], const int32_t ticks[4], float dt, uint8_t dt_nominal,
                     uint16_t battery_mv, const Model &m, int16_t duty[4])
{
    uint8_t saturated = 0;
    if (battery_mv == 0) {
        for (uint8_t i = 0; i < 4; ++i) duty[i] = 0;
        return 0;
    }
    const MotorStep k = motor_step(motor_ke_q4(dt, dt_nominal, m), (int32_t)battery_mv * MOTOR_U_PER_MV, m);
    const int16_t d0 = wheel_duty(torque[0], ticks[0], k), d1 = wheel_duty(torque[1], ticks[1], k);
    const int16_t d2 = wheel_duty(torque[2], ticks[2], k), d3 = wheel_duty(torque[3], ticks[3], k);
    duty[0] = fault_duty(d0);
    duty[1] = fault_duty(d1);
    duty[2] = fault_duty(d2);
    duty[3] = fault_duty(d3);
    /* a duty at full scale, |d| == PWM_MAX: d + PWM_MAX - 1 >= 2 PWM_MAX - 1 as unsigned (d >= -PWM_MAX) */
    const uint16_t lim = 2U * MH_PWM_MAX - 1U;
    saturated = (uint16_t)(d0 + MH_PWM_MAX - 1) >= lim || (uint16_t)(d1 + MH_PWM_MAX - 1) >= lim ||
                (uint16_t)(d2 + MH_PWM_MAX - 1) >= lim || (uint16_t)(d3 + MH_PWM_MAX - 1) >= lim;
    return saturated;
}
