/* The quarter-wave sine table of the IMU heading's binary angle: the one translation unit that
 * holds it (64 KB of flash on the AVR, read with far loads). */
#include "trig_table.h"
#include "mathf.h"
#include "params_gen.h"
#include "rom.h"
#include "sin_table_gen.h"

static_assert(MH_HEADING_LSB_PER_TURN == 4UL * MH_SIN_QUARTER, "sin table and heading encoding disagree");
static_assert(MH_SIN_CHUNKS == 4, "mh_quarter_sin reads four arrays");

float mh_quarter_sin(uint16_t k)
{
    if (k >= MH_SIN_QUARTER) return 1.0f;
    const uint16_t i = k & (MH_SIN_CHUNK - 1);
    rom_far_t base;
    switch (k / MH_SIN_CHUNK) {
    case 0: base = rom_far_addr(MH_SIN_0); break;
    case 1: base = rom_far_addr(MH_SIN_1); break;
    case 2: base = rom_far_addr(MH_SIN_2); break;
    default: base = rom_far_addr(MH_SIN_3); break;
    }
    return f_from_bits(rom_far_u32(base + 4UL * i));
}
