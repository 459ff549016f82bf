/* MAVLink's CRC-16/MCRF4XX table for the AVR's crc_accumulate (core/mavlink_cfg.h): the one
 * translation unit that holds it, computed at compile time (C++11 constexpr: the Arduino sketch
 * builds the core as C++11). Other targets use the generated C's formula and hold nothing here. */
#include "mavlink_cfg.h"

#if defined(__AVR__)
/* CRC-16/MCRF4XX (reflected CCITT, polynomial 0x8408) of each byte value from 0: T[i] */
static constexpr uint16_t crc_shift(uint16_t c, uint8_t bits)
{
    return bits == 0 ? c : crc_shift((c & 1) ? (uint16_t)((c >> 1) ^ 0x8408u) : (uint16_t)(c >> 1), (uint8_t)(bits - 1));
}
static constexpr uint16_t crc_of_byte(uint16_t i) { return crc_shift(i, 8); }
static_assert(crc_of_byte(1) == 0x1189u && crc_of_byte(0x80) == 0x8408u, "CRC-16/MCRF4XX table");

#define MH_LO(i) (uint8_t)(crc_of_byte(i) & 0xFF)
#define MH_HI(i) (uint8_t)(crc_of_byte(i) >> 8)
#define MH_4(F, i) F(i), F(i + 1), F(i + 2), F(i + 3)
#define MH_16(F, i) MH_4(F, i), MH_4(F, i + 4), MH_4(F, i + 8), MH_4(F, i + 12)
#define MH_64(F, i) MH_16(F, i), MH_16(F, i + 16), MH_16(F, i + 32), MH_16(F, i + 48)
#define MH_256(F) MH_64(F, 0), MH_64(F, 64), MH_64(F, 128), MH_64(F, 192)

/* near flash (lpm) and 256-aligned: a byte's entry is at the table's high byte and the index */
const MhCrcTable mh_crc_table PROGMEM __attribute__((aligned(256))) = {{MH_256(MH_LO)}, {MH_256(MH_HI)}};
#endif
