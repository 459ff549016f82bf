/* MAVLink 2 signature check of received frames against the key baked into this build
 * (signing_key.h, generated from SIGNING_KEY_FILE), with per-stream replay protection. */
#pragma once
#include <stdint.h>
#include "mavlink_cfg.h"

/** Signing streams remembered (link id, system, component); more are refused. */
#define MH_SIGNING_STREAMS 4

/** Last accepted timestamp of one signing stream. */
struct SigningStream {
    uint8_t link_id, sysid, compid;
    uint8_t timestamp[6]; /* 48-bit little-endian, 10 us units since 2015-01-01 */
};

/** Replay state: known streams and the newest timestamp seen (lost at reset). */
struct Signing {
    SigningStream stream[MH_SIGNING_STREAMS];
    uint8_t streams;
    uint8_t newest[6];
};

enum SigningResult {
    SIGNING_OK = 0,          /* signature right, timestamp newer than the stream's last */
    SIGNING_NO_KEY = 1,      /* this build has no key: signed frames cannot be checked */
    SIGNING_BAD = 2,         /* signature wrong (other key, altered frame) */
    SIGNING_REPLAY = 3,      /* timestamp not newer than the stream's last one */
    SIGNING_OLD = 4,         /* new stream more than 60 s behind the newest timestamp */
    SIGNING_NO_STREAM = 5    /* all stream slots taken */
};

/** Forget all streams. */
void signing_init(Signing &s);
/** Check a frame received with MAVLINK_IFLAG_SIGNED; on SIGNING_OK the stream advances. */
SigningResult signing_check(Signing &s, const mavlink_message_t &msg);
/** Whether this build insists that a message id arrive signed (PARAM_SET, HIL_RESET). */
uint8_t signing_required(uint32_t msgid);
/** Whether this build holds a key (MH_SIGNING_KEY_PRESENT). */
uint8_t signing_enabled(void);
