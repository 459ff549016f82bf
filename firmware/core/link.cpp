/* MAVLink parse/send on channel 0 with the generated C (mavlink_frame_char, which is
 * mavlink_parse_char's state machine with the bad-CRC result kept visible). */
#include "link.h"
#include "board.h"

void link_init(Link &l)
{
    memset(&l, 0, sizeof l);
    l.rx = mavlink_get_channel_buffer(MAVLINK_COMM_0);
    signing_init(l.signing, board_micros());
    mavlink_reset_channel_status(MAVLINK_COMM_0);
    mavlink_status_t *st = mavlink_get_channel_status(MAVLINK_COMM_0);
    memset(st, 0, sizeof *st);
}

void link_reject(Link &l) { ++l.count.rejected; }

static uint8_t length_ok(const mavlink_message_t &m)
{
    const mavlink_msg_entry_t *e = mavlink_get_msg_entry(m.msgid);
    return e != NULL && m.len <= e->max_msg_len;
}

uint8_t link_feed(Link &l, uint8_t byte)
{
    /* no status copy and no message copy (NULL, NULL): the message is read in the parser's own
     * buffer (l.rx), whose checksum on a good frame is the one on the wire */
    const uint8_t r = mavlink_frame_char(MAVLINK_COMM_0, byte, NULL, NULL);
    mavlink_status_t *chan = mavlink_get_channel_status(MAVLINK_COMM_0);
    if (chan->parse_state <= MAVLINK_PARSE_STATE_IDLE) l.frame_pos = 0; /* ended, failed, or no STX */
    else ++l.frame_pos;
    if (chan->buffer_overrun != l.overrun_seen) { /* declared length beyond any dialect message */
        l.overrun_seen = chan->buffer_overrun;
        ++l.count.rejected;
    }
    if (r == MAVLINK_FRAMING_INCOMPLETE) return 0;
    if (r == MAVLINK_FRAMING_BAD_CRC) {
        if (mavlink_get_msg_entry(l.rx->msgid) == NULL) ++l.count.rejected; /* unknown id */
        else ++l.count.crc_errors;
        return 0;
    }
    if (r != MAVLINK_FRAMING_OK || !length_ok(*l.rx) || (l.rx->incompat_flags & ~MAVLINK_IFLAG_SIGNED)) {
        ++l.count.rejected;
        return 0;
    }
    /* signed: PARAM_SET / HIL_RESET checked against this build's key (none: rejected), any
     * other id dropped before hashing; bad ones leave no trace */
    l.rx_signed = 0;
    if (l.rx->incompat_flags & MAVLINK_IFLAG_SIGNED) {
        if (signing_check(l.signing, *l.rx, board_micros()) != SIGNING_OK) {
            ++l.count.rejected;
            return 0;
        }
        l.rx_signed = 1;
    }
    if (l.rx->sysid == MH_SYSID && l.rx->compid == MH_COMPID) { /* our own frame echoed back */
        ++l.count.rejected;
        return 0;
    }
    ++l.count.frames_ok;
    if (l.have_seq && l.rx->seq == l.last_seq) {
        /* the same seq again: not a gap. The very same frame again (a duplicate from the link):
         * ignored, so a duplicated sensor frame runs no second control step */
        if (l.rx->msgid == l.last_msgid && l.rx->checksum == l.last_checksum) return 0;
    } else if (l.have_seq) {
        l.count.seq_gaps += (uint8_t)(l.rx->seq - l.last_seq - 1);
    }
    l.last_seq = l.rx->seq;
    l.have_seq = 1;
    l.last_msgid = l.rx->msgid;
    l.last_checksum = l.rx->checksum;
    l.last_frame_bytes = link_wire_len(*l.rx);
    return 1;
}

uint8_t link_feed_payload(Link &l, uint8_t max)
{
    mavlink_status_t *chan = mavlink_get_channel_status(MAVLINK_COMM_0);
    mavlink_message_t *part = mavlink_get_channel_buffer(MAVLINK_COMM_0);
    if (chan->parse_state != MAVLINK_PARSE_STATE_GOT_MSGID3) return 0; /* not inside a payload */
    const uint8_t idx = chan->packet_idx;
    if ((uint8_t)(idx + 1) >= part->len) return 0; /* the last payload byte goes through link_feed */
    uint8_t *dst = (uint8_t *)_MAV_PAYLOAD_NON_CONST(part) + idx; /* len <= MAVLINK_MAX_PAYLOAD_LEN (parser) */
    const uint8_t rest = (uint8_t)(part->len - 1 - idx);
    const uint8_t n = board_uart_read_n(dst, rest < max ? rest : max);
    if (n == 0) return 0;
    /* what mavlink_frame_char_buffer does with each of these bytes (its GOT_MSGID3 case and
     * its common tail), for all of them at once */
    uint16_t crc = part->checksum;
    for (uint8_t i = 0; i < n; ++i) crc_accumulate(dst[i], &crc);
    part->checksum = crc;
    chan->packet_idx = (uint8_t)(idx + n);
    chan->msg_received = MAVLINK_FRAMING_INCOMPLETE;
    chan->parse_error = 0;
    l.frame_pos = (uint16_t)(l.frame_pos + n);
    return n;
}

uint8_t link_payload_bulk(const Link &l)
{
    (void)l;
    const mavlink_status_t *chan = mavlink_get_channel_status(MAVLINK_COMM_0);
    if (chan->parse_state != MAVLINK_PARSE_STATE_GOT_MSGID3) return 0;
    const uint8_t len = mavlink_get_channel_buffer(MAVLINK_COMM_0)->len;
    const uint8_t idx = chan->packet_idx;
    return (uint8_t)(idx + 1) >= len ? 0 : (uint8_t)(len - 1 - idx);
}

uint8_t link_next_byte_ends_frame(const Link &l)
{
    const mavlink_status_t *chan = mavlink_get_channel_status(MAVLINK_COMM_0);
    if (chan->parse_state < MAVLINK_PARSE_STATE_GOT_CRC1) return 0; /* header or payload: cheap no */
    return link_bytes_needed(l) == 1;
}

uint16_t link_bytes_needed(const Link &l)
{
    static const uint8_t SHORTEST_FRAME = 8; /* MAVLink 1 with no payload (MAVLink 2: 12) */
    if (l.frame_pos == 0) return SHORTEST_FRAME;
    const mavlink_status_t *chan = mavlink_get_channel_status(MAVLINK_COMM_0);
    const mavlink_message_t *m = mavlink_get_channel_buffer(MAVLINK_COMM_0);
    const uint8_t v1 = (chan->flags & MAVLINK_STATUS_FLAG_IN_MAVLINK1) != 0;
    uint16_t total = (uint16_t)(v1 ? 8 : MAVLINK_NUM_NON_PAYLOAD_BYTES); /* STX only: the shortest */
    if (l.frame_pos >= 2) total += m->len;                                /* the length byte is in */
    /* the signature's length by table, not `if (signed) total += 13`: avr-gcc makes that a SBRC
     * over ADIW r24,13, which simavr 1.6 takes for a 2-word instruction and skips one word too
     * many (tests/firmware/test_firmware_simavr_skip.py) */
    static const uint8_t SIGNATURE_LEN[2] = {0, MAVLINK_SIGNATURE_BLOCK_LEN};
    if (!v1 && l.frame_pos >= 3) total += SIGNATURE_LEN[m->incompat_flags & MAVLINK_IFLAG_SIGNED];
    return total > l.frame_pos ? (uint16_t)(total - l.frame_pos) : 1;
}

uint16_t link_wire_len(const mavlink_message_t &msg)
{
    return (uint16_t)(msg.len + MAVLINK_NUM_NON_PAYLOAD_BYTES);
}

void link_send_tx(Link &l)
{
    /* MAVLink 2, unsigned (the firmware never signs): what mavlink_msg_to_send_buffer writes; the
     * payload is already trimmed (mavlink_finalize_message) */
    const mavlink_message_t &m = l.tx;
    if (m.magic != MAVLINK_STX || (m.incompat_flags & MAVLINK_IFLAG_SIGNED)) { /* not sent by this firmware */
        uint8_t buf[MAVLINK_MAX_PAYLOAD_LEN + MAVLINK_NUM_NON_PAYLOAD_BYTES];
        board_uart_write(buf, mavlink_msg_to_send_buffer(buf, &m));
        return;
    }
    const uint8_t head[MAVLINK_CORE_HEADER_LEN + 1] = {m.magic, m.len, m.incompat_flags, m.compat_flags, m.seq,
                                                       m.sysid, m.compid, (uint8_t)(m.msgid & 0xFF),
                                                       (uint8_t)((m.msgid >> 8) & 0xFF), (uint8_t)(m.msgid >> 16)};
    const uint8_t ck[2] = {(uint8_t)(m.checksum & 0xFF), (uint8_t)(m.checksum >> 8)};
    board_uart_write(head, sizeof head);
    board_uart_write((const uint8_t *)_MAV_PAYLOAD(&m), m.len);
    board_uart_write(ck, sizeof ck);
}
