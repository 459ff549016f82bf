/* MAVLink parse/send on channel 0 with the generated C (mavlink_frame_char, which is
 * mavlink_parse_char's state machine with the bad-CRC result kept visible). */
#include "link.h"
#include "board.h"
#include "fault_inject.h"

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

static const uint8_t HEADER_BYTES = MAVLINK_CORE_HEADER_LEN + 1; /* STX to msgid's last byte */
static const uint8_t TAIL_BYTES = 3;                              /* the payload's last byte, the CRC */

/* the dialect's entry of msgid (NULL: not in the dialect), the last two found kept: the bisection over
 * the table costs ~200 cycles a look-up, and nearly every frame is a HIL_SENSOR_FRAME or a HIL_RANGES */
static const mavlink_msg_entry_t *msg_entry(Link &l, uint32_t msgid)
{
    if (l.entry[0] != NULL && l.entry[0]->msgid == msgid) return l.entry[0];
    if (l.entry[1] != NULL && l.entry[1]->msgid == msgid) return l.entry[1];
    const mavlink_msg_entry_t *e = mavlink_get_msg_entry(msgid);
    if (e != NULL) {
        l.entry[1] = l.entry[0];
        l.entry[0] = e;
    }
    return e;
}

/* What the parser's result r for the byte just fed means for the link (counters, duplicates): 1 when
 * *l.rx is a frame to handle */
static uint8_t frame_verdict(Link &l, uint8_t r)
{
    if (r == MAVLINK_FRAMING_INCOMPLETE) return 0;
    const mavlink_msg_entry_t *e = msg_entry(l, l.rx->msgid);
    if (r == MAVLINK_FRAMING_BAD_CRC) {
        if (e == NULL) ++l.count.rejected; /* unknown id */
        else ++l.count.crc_errors;
        return 0;
    }
    if (r != MAVLINK_FRAMING_OK || e == NULL || l.rx->len > e->max_msg_len ||
        (l.rx->incompat_flags & ~MAVLINK_IFLAG_SIGNED)) {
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
    return frame_verdict(l, r);
}

/* The bulk paths below each do to the parser (mavlink_frame_char_buffer's state, the message buffer,
 * the status) exactly what it does with the same bytes one at a time; link_poll uses them where
 * their bytes are all waiting (tests/firmware/test_firmware_link_bulk.py compares both on random
 * streams). */

/* Between frames (frame_pos 0: IDLE or UNINIT), avail >= 10: a MAVLink 2 header in one go. Returns the
 * bytes taken: 10, or 3 fed through link_feed when they do not start a header the parser takes whole
 * (no STX, a length over the buffer, unknown incompat flags: three bytes end no frame, the shortest
 * has 8). */
static uint8_t feed_header(Link &l)
{
    uint8_t h[HEADER_BYTES];
    board_uart_read_n(h, 3);
    if (h[0] != MAVLINK_STX || h[1] > MAVLINK_MAX_PAYLOAD_LEN || (h[2] & ~MAVLINK_IFLAG_MASK) != 0) {
        for (uint8_t i = 0; i < 3; ++i) (void)link_feed(l, h[i]);
        return 3;
    }
    board_uart_read_n(h + 3, HEADER_BYTES - 3);
    fault_slow_header();
    /* from IDLE: STX starts the checksum and clears the MAVLink 1 flag; length, flags, seq, ids into
     * the message, each byte but STX into the checksum; the common tail: nothing received, parse_error 0 */
    mavlink_status_t *chan = mavlink_get_channel_status(MAVLINK_COMM_0);
    mavlink_message_t *m = mavlink_get_channel_buffer(MAVLINK_COMM_0);
    m->magic = h[0];
    m->len = h[1];
    m->incompat_flags = h[2];
    m->compat_flags = h[3];
    m->seq = h[4];
    m->sysid = h[5];
    m->compid = h[6];
    m->msgid = (uint32_t)h[7] | ((uint32_t)h[8] << 8) | ((uint32_t)h[9] << 16);
    uint16_t crc = X25_INIT_CRC;
    for (uint8_t i = 1; i < HEADER_BYTES; ++i) crc_accumulate(h[i], &crc);
    m->checksum = crc;
    chan->flags &= ~MAVLINK_STATUS_FLAG_IN_MAVLINK1;
    chan->packet_idx = 0;
    chan->parse_state = m->len > 0 ? MAVLINK_PARSE_STATE_GOT_MSGID3 : MAVLINK_PARSE_STATE_GOT_PAYLOAD;
    chan->msg_received = MAVLINK_FRAMING_INCOMPLETE;
    chan->parse_error = 0;
    l.frame_pos = HEADER_BYTES;
    return HEADER_BYTES;
}

/* Payload bytes the bulk copy may take now: all the payload left but its last byte (0: not inside a
 * payload, or only its last byte is left) */
static uint8_t payload_rest(void)
{
    const mavlink_status_t *chan = mavlink_get_channel_status(MAVLINK_COMM_0);
    if (chan->parse_state != MAVLINK_PARSE_STATE_GOT_MSGID3) return 0;
    const uint8_t len = mavlink_get_channel_buffer(MAVLINK_COMM_0)->len;
    const uint8_t idx = chan->packet_idx;
    return (uint8_t)(idx + 1) >= len ? 0 : (uint8_t)(len - 1 - idx);
}

/* Up to n (<= payload_rest()) waiting payload bytes straight from the ring into the parser's buffer
 * (its GOT_MSGID3 case and common tail for each); returns how many */
static uint8_t feed_payload(Link &l, uint8_t n)
{
    mavlink_status_t *chan = mavlink_get_channel_status(MAVLINK_COMM_0);
    mavlink_message_t *part = mavlink_get_channel_buffer(MAVLINK_COMM_0);
    const uint8_t idx = chan->packet_idx;
    uint8_t *dst = (uint8_t *)_MAV_PAYLOAD_NON_CONST(part) + idx; /* len <= MAVLINK_MAX_PAYLOAD_LEN (parser) */
    n = board_uart_read_n(dst, n);
    uint16_t crc = part->checksum;
    for (uint8_t i = 0; i < n; ++i) crc_accumulate(dst[i], &crc);
    part->checksum = crc;
    chan->packet_idx = (uint8_t)(idx + n);
    chan->msg_received = MAVLINK_FRAMING_INCOMPLETE;
    chan->parse_error = 0;
    l.frame_pos = (uint16_t)(l.frame_pos + n);
    return n;
}

/* The parser needs just the payload's last byte and the CRC to end an unsigned frame */
static uint8_t at_tail(void)
{
    const mavlink_status_t *chan = mavlink_get_channel_status(MAVLINK_COMM_0);
    const mavlink_message_t *m = mavlink_get_channel_buffer(MAVLINK_COMM_0);
    return chan->parse_state == MAVLINK_PARSE_STATE_GOT_MSGID3 && (uint8_t)(chan->packet_idx + 1) == m->len &&
           !(m->incompat_flags & MAVLINK_IFLAG_SIGNED);
}

/* at_tail() and those 3 bytes waiting: take them. The payload's last byte (GOT_MSGID3), the first CRC
 * byte (GOT_PAYLOAD: the id's crc_extra into the checksum, the payload zero-filled to the id's length)
 * and the second (GOT_CRC1 or GOT_BAD_CRC1, unsigned: the verdict, back to IDLE, a good frame counted),
 * each with the common tail (parse_error 0); returns what link_feed returns for the last byte */
static uint8_t feed_tail(Link &l)
{
    uint8_t t[TAIL_BYTES];
    board_uart_read_n(t, TAIL_BYTES);
    mavlink_status_t *chan = mavlink_get_channel_status(MAVLINK_COMM_0);
    mavlink_message_t *m = mavlink_get_channel_buffer(MAVLINK_COMM_0);
    uint8_t idx = chan->packet_idx;
    _MAV_PAYLOAD_NON_CONST(m)[idx++] = (char)t[0];
    chan->packet_idx = idx;
    uint16_t crc = m->checksum;
    crc_accumulate(t[0], &crc);
    uint8_t good = 0;
    const mavlink_msg_entry_t *e = msg_entry(l, m->msgid);
    if (e != NULL) {
        crc_accumulate(e->crc_extra, &crc);
        good = t[1] == (uint8_t)(crc & 0xFF) && t[2] == (uint8_t)(crc >> 8);
        const uint8_t fill_len = e->max_msg_len < MAVLINK_MAX_PAYLOAD_LEN ? e->max_msg_len : MAVLINK_MAX_PAYLOAD_LEN;
        if (idx < fill_len) memset(&_MAV_PAYLOAD_NON_CONST(m)[idx], 0, fill_len - idx);
    }
    m->checksum = crc;
    m->ck[0] = t[1];
    m->ck[1] = t[2];
    chan->parse_state = MAVLINK_PARSE_STATE_IDLE;
    chan->parse_error = 0;
    if (good) {
        chan->msg_received = MAVLINK_FRAMING_OK;
        chan->current_rx_seq = m->seq;
        if (chan->packet_rx_success_count == 0) chan->packet_rx_drop_count = 0;
        chan->packet_rx_success_count++;
    } else {
        chan->msg_received = MAVLINK_FRAMING_BAD_CRC;
    }
    l.frame_pos = 0;
    return frame_verdict(l, chan->msg_received);
}

/* The next byte fed ends the frame being parsed (its last CRC or signature byte) */
static uint8_t next_byte_ends_frame(const Link &l)
{
    const mavlink_status_t *chan = mavlink_get_channel_status(MAVLINK_COMM_0);
    if (chan->parse_state < MAVLINK_PARSE_STATE_GOT_CRC1) return 0; /* header or payload: cheap no */
    return link_bytes_needed(l) == 1;
}

uint16_t link_bytes_needed(const Link &l)
{
    /* between frames: a MAVLink 2 header (feed_header takes it whole); no frame of the dialect the rig
     * sends is shorter (MAVLink 1's shortest, PARAM_REQUEST_LIST, has 8 + 2 bytes, MAVLink 2's 12 + 1) */
    if (l.frame_pos == 0) return HEADER_BYTES;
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

/* a long frame wakes the loop WAKE_LEAD bytes before its end, so most of it is taken while the
 * rest arrives */
static const uint16_t WAKE_LEAD = 4;

uint16_t link_wake_count(const Link &l)
{
    const uint16_t need = link_bytes_needed(l);
    return need > 2 * WAKE_LEAD ? (uint16_t)(need - WAKE_LEAD) : need;
}

static void spend(uint16_t *budget, uint8_t n) { *budget = *budget > n ? (uint16_t)(*budget - n) : 0; }

uint8_t link_poll(Link &l, uint16_t *budget, uint32_t *t_last)
{
    /* twice woken with nothing new since the loop chose to wait (the line is idle, or a board that
     * does not sleep for a count): no more waiting, the bytes there are taken as they are */
    uint16_t avail = board_uart_available();
    if (avail != 0 && avail == l.wait_avail) {
        if (l.stalls < 2) ++l.stalls;
    } else {
        l.stalls = 0;
    }
    const uint8_t idle = l.stalls >= 2;
    for (; *budget > 0; avail = board_uart_available()) {
        if (l.frame_pos == 0) {
            if (avail >= HEADER_BYTES && *budget >= HEADER_BYTES) {
                spend(budget, feed_header(l));
                continue;
            }
            /* fewer bytes than a header: wait for it, not byte by byte through the parser */
            if (!idle) {
                l.wait_avail = avail;
                return 0;
            }
        }
        const uint8_t rest = payload_rest();
        if (rest != 0) {
            /* inside a payload: taken in bulk once the bytes the loop would sleep for are in, not as
             * they trickle in (at 1,000,000 baud the loop kept up with the line, taking a payload in
             * ~40 reads of 1-2 bytes, and never slept) */
            if (!idle && avail < link_wake_count(l)) {
                l.wait_avail = avail;
                return 0;
            }
            const uint8_t most = *budget > 255 ? 255 : (uint8_t)*budget;
            const uint8_t taken = feed_payload(l, rest < most ? rest : most);
            spend(budget, taken);
            if (taken != 0) continue;
        }
        uint8_t done;
        if (avail >= TAIL_BYTES && *budget >= TAIL_BYTES && at_tail()) { /* the frame ends */
            *t_last = board_cycles();
            done = feed_tail(l);
            spend(budget, TAIL_BYTES);
        } else { /* byte by byte: MAVLink 1, signed frames, the parser out of step, an idle line */
            if (next_byte_ends_frame(l)) *t_last = board_cycles();
            uint8_t byte;
            if (!board_uart_read(&byte)) {
                l.wait_avail = 0;
                return 0;
            }
            spend(budget, 1);
            done = link_feed(l, byte);
        }
        if (done) return 1;
    }
    return 0;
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
