/* MAVLink framing for the firmware: parse bytes into checked messages, count link health,
 * and send a packed message through the board UART. */
#pragma once
#include <stdint.h>
#include "mavlink_cfg.h"
#include "signing.h"

/** Link health counters reported in HIL_TELEMETRY (all wrap at 65536). */
struct LinkCounters {
    uint16_t frames_ok;
    uint16_t crc_errors;
    uint16_t rejected;
    uint16_t seq_gaps;
};

/** Parser output, counters and the transmit scratch message. */
struct Link {
    const mavlink_message_t *rx; /* last complete, accepted message: the parser's own buffer, not a
                                  * copy (about 700 cycles a frame); valid until the next byte is fed */
    mavlink_message_t tx;
    LinkCounters count;
    uint8_t last_seq;
    uint8_t have_seq;
    uint32_t last_msgid;   /* id and CRC of the last valid frame: with an equal seq, a duplicate */
    uint16_t last_checksum;
    uint8_t overrun_seen;  /* parser's buffer_overrun counter at the last look */
    uint16_t last_frame_bytes; /* wire length of the last accepted frame */
    uint8_t rx_signed;     /* l.rx carried a valid signature (see signing.h) */
    uint16_t frame_pos;    /* bytes of the frame being parsed taken so far (0: between frames) */
    Signing signing;       /* replay state of signed frames */
    const mavlink_msg_entry_t *entry[2]; /* the dialect entries last looked up (msg_entry in link.cpp) */
    uint16_t wait_avail;   /* bytes waiting when link_poll last chose to wait for more */
    uint8_t stalls;        /* link_poll calls since then that found no new byte (at most 2) */
};

/** Fresh parser and counters. */
void link_init(Link &l);
/** Feed one byte; returns 1 when *l.rx is a valid frame (CRC ok, known id, sane length, and
 *  if signed, a right signature with a fresh timestamp: then l.rx_signed is 1). A duplicate (same
 *  seq, id and CRC as the last valid frame) counts in frames_ok but is not returned (ignored). */
uint8_t link_feed(Link &l, uint8_t byte);
/** Bytes the parser still needs before the frame it is in can end (between frames: a MAVLink 2
 *  header, 10 bytes, which link_poll takes whole). */
uint16_t link_bytes_needed(const Link &l);
/** Take the waiting bytes into the parser, in bulk where it can (header, payload, the last payload
 *  byte and CRC), at most *budget of them (*budget goes down by those taken), until a frame is
 *  complete (returns 1: *l.rx as link_feed gives it), the ring is empty, or the bytes the parser
 *  needs next are not all in (0: sleep until link_wake_count() are waiting). Called twice with no
 *  new byte since it chose to wait (an idle line), it takes what is there without waiting. *t_last =
 *  board_cycles() when a frame's last bytes are taken. The same frames, counters and parser state as
 *  link_feed on every byte. */
uint8_t link_poll(Link &l, uint16_t *budget, uint32_t *t_last);
/** Received bytes to sleep for: what the parser needs next, a long frame's end 4 bytes early. */
uint16_t link_wake_count(const Link &l);
/** Count a well-framed message the application rejects (wrong target, non-finite values);
 *  it stays counted in frames_ok, which counts framing only. */
void link_reject(Link &l);
/** Write l.tx (already packed with mavlink_msg_*_pack_chan) to the UART: header, payload and CRC
 *  straight from the message, the bytes of mavlink_msg_to_send_buffer without its copy. */
void link_send_tx(Link &l);
/** Wire length of a packed message (for transmit-room checks). */
uint16_t link_wire_len(const mavlink_message_t &msg);
