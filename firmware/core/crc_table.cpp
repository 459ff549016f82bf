/* MAVLink's CRC-16/MCRF4XX table for the AVR's crc_accumulate (core/mavlink_cfg.h): the one
 * translation unit that holds it, computed at compile time. Other targets use the generated C's
 * formula and hold nothing here. */
#include "mavlink_cfg.h"

#if defined(__AVR__)
/* CRC-16/MCRF4XX (reflected CCITT, polynomial 0x8408) of each byte value from 0: T[i] */
static constexpr uint16_t crc_of_byte(uint8_t i)
{
    uint16_t c = i;
    for (uint8_t bit = 0; bit < 8; ++bit) c = (c & 1) ? (uint16_t)((c >> 1) ^ 0x8408u) : (uint16_t)(c >> 1);
    return c;
}

static constexpr MhCrcTable crc_table()
{
    MhCrcTable t{};
    for (uint16_t i = 0; i < 256; ++i) {
        const uint16_t c = crc_of_byte((uint8_t)i);
        t.lo[i] = (uint8_t)(c & 0xFF);
        t.hi[i] = (uint8_t)(c >> 8);
    }
    return t;
}

/* near flash (lpm) and 256-aligned: a byte's entry is at the table's high byte and the index */
const MhCrcTable mh_crc_table PROGMEM __attribute__((aligned(256))) = crc_table();
static_assert(crc_of_byte(1) == 0x1189u && crc_of_byte(0x80) == 0x8408u, "CRC-16/MCRF4XX table");
#endif
