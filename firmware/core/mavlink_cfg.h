/* The one include of the generated MAVLink C: single channel, payload buffer cut to the
 * largest dialect message. The generated C's own signing is compiled out (MAVLINK_NO_SIGN_PACKET,
 * MAVLINK_NO_SIGNATURE_CHECK): the firmware never signs what it sends, and a signed build checks
 * received PARAM_SET / HIL_RESET itself in signing.cpp (key in flash, about 21 ms per frame on
 * the AVR, so never at control rate). Also the source of the dialect's enums (HIL_STATUS_*). */
#pragma once
#include <stdint.h>
#include <string.h>
#define MAVLINK_COMM_NUM_BUFFERS 1
#define MAVLINK_MAX_PAYLOAD_LEN 68 /* = MAVLINK_MAX_DIALECT_PAYLOAD_SIZE (checked below) */
#define MAVLINK_NO_SIGN_PACKET
#define MAVLINK_NO_SIGNATURE_CHECK
#if defined(__AVR__)
/* MAVLink's CRC-16/MCRF4XX step by a 512-byte table in flash (core/crc_table.cpp: low bytes, then
 * high bytes, 256-aligned so an entry's address is the table's high byte and the index): 10 cycles
 * a byte, against 17 for avr-libc's hand-written _crc_ccitt_update and ~45 for gcc on the generated
 * C (tests/firmware/programs/crc_check.cpp checks it against the reference on random data) */
#include <avr/pgmspace.h>
struct MhCrcTable {
    uint8_t lo[256];
    uint8_t hi[256];
};
extern const MhCrcTable mh_crc_table;
#define HAVE_CRC_ACCUMULATE
static inline void crc_accumulate(uint8_t data, uint16_t *crcAccum)
{
    /* crc = (crc >> 8) ^ T[(crc ^ data) & 0xFF] */
    uint16_t crc = *crcAccum;
    uint16_t z;
    asm("eor %A[crc], %[data]\n\t"
        "mov %A[z], %A[crc]\n\t"
        "ldi %B[z], hi8(%[table])\n\t"
        "lpm %A[crc], Z\n\t"
        "eor %A[crc], %B[crc]\n\t"
        "inc %B[z]\n\t"
        "lpm %B[crc], Z\n\t"
        : [crc] "+r"(crc), [z] "=&z"(z)
        : [data] "r"(data), [table] "i"(&mh_crc_table));
    *crcAccum = crc;
}
#endif
#include "mecanum_hil/mavlink.h"
static_assert(MAVLINK_MAX_DIALECT_PAYLOAD_SIZE <= MAVLINK_MAX_PAYLOAD_LEN,
              "raise MAVLINK_MAX_PAYLOAD_LEN in firmware/core/mavlink_cfg.h to the dialect's largest payload");

#define MH_SYSID 1
#define MH_COMPID 1 /* MAV_COMP_ID_AUTOPILOT1 */
