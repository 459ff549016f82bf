/* The one include of the generated MAVLink C: single channel, payload buffer cut to the
 * largest dialect message, no signing (21 ms per frame on the AVR: not affordable). */
#pragma once
#include <stdint.h>
#include <string.h>
#define MAVLINK_COMM_NUM_BUFFERS 1
#define MAVLINK_MAX_PAYLOAD_LEN 66 /* = MAVLINK_MAX_DIALECT_PAYLOAD_SIZE (checked below) */
#define MAVLINK_NO_SIGN_PACKET
#define MAVLINK_NO_SIGNATURE_CHECK
#include "mecanum_hil/mavlink.h"
static_assert(MAVLINK_MAX_DIALECT_PAYLOAD_SIZE <= MAVLINK_MAX_PAYLOAD_LEN,
              "raise MAVLINK_MAX_PAYLOAD_LEN in firmware/core/mavlink_cfg.h to the dialect's largest payload");

#define MH_SYSID 1
#define MH_COMPID 1 /* MAV_COMP_ID_AUTOPILOT1 */
