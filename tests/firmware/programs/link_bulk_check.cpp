/* The link's bulk parse (link_poll: header, payload, last byte and CRC taken in one go) against the
 * parser fed byte by byte (link_feed), on the same random byte stream: good frames of every dialect
 * id, MAVLink 1 frames, signed-flagged frames, unknown ids, lengths over the buffer, bad incompat
 * flags, flipped, dropped and inserted bytes, cut frames, junk. The stream reaches the bulk parse in
 * random chunks (what a UART ring holds at each wake). Both must return the same frames at the same
 * byte, with the same message bytes, counters and parser state after every frame and at the end.
 *
 *   link_bulk_check SEED FRAMES  ->  "ok frames=N bytes=B bulk_bytes=K" (exit 0) or "FAIL ..." (exit 1)
 *
 * Built for the host by tests/firmware/test_firmware_link_bulk.py with core/signing.cpp (no key: signed
 * frames are rejected, as on a build without one). core/link.cpp is included, not linked: the generated
 * C's parser state is static to each translation unit, and this one must look at link.cpp's. */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <vector>
#include "board.h"
#include LINK_CPP /* core/link.cpp, or a file standing for it (-DLINK_CPP='"path"') */

/* ---- the board: a receive ring the harness fills, cycle and time counters ---- */
static std::vector<uint8_t> g_ring; /* bytes arrived and not yet read */
static size_t g_ring_head;          /* next byte to read */
static uint32_t g_cycles;
static unsigned long g_read_n_bytes, g_read_bytes;

uint16_t board_uart_available(void)
{
    const size_t n = g_ring.size() - g_ring_head;
    return (uint16_t)(n > 255 ? 255 : n); /* the AVR ring holds 255 */
}
uint8_t board_uart_read(uint8_t *out)
{
    if (g_ring_head >= g_ring.size()) return 0;
    *out = g_ring[g_ring_head++];
    ++g_read_bytes;
    return 1;
}
uint8_t board_uart_read_n(uint8_t *out, uint8_t n)
{
    const uint16_t avail = board_uart_available();
    if (n > avail) n = (uint8_t)avail;
    memcpy(out, &g_ring[g_ring_head], n);
    g_ring_head += n;
    g_read_n_bytes += n;
    return n;
}
void board_uart_write(const uint8_t *data, uint16_t n)
{
    (void)data;
    (void)n;
}
uint32_t board_micros(void) { return 1000000u; }
uint32_t board_cycles(void) { return ++g_cycles; }

/* ---- a deterministic generator ---- */
static uint64_t g_rng;
static uint32_t rnd(void)
{
    g_rng = g_rng * 6364136223846793005ULL + 1442695040888963407ULL;
    return (uint32_t)(g_rng >> 33);
}
static uint32_t below(uint32_t n) { return rnd() % n; }

static const mavlink_msg_entry_t ENTRIES[] = MAVLINK_MESSAGE_CRCS;
static const unsigned N_ENTRIES = sizeof ENTRIES / sizeof ENTRIES[0];

static void crc_bytes(uint16_t *crc, const uint8_t *p, size_t n)
{
    for (size_t i = 0; i < n; ++i) crc_accumulate(p[i], crc);
}

/* one frame of a dialect id (or an unknown one), MAVLink 2 or 1, maybe signed-flagged, maybe spoiled */
static void add_frame(std::vector<uint8_t> &out, uint8_t seq)
{
    const mavlink_msg_entry_t &e = ENTRIES[below(N_ENTRIES)];
    uint32_t msgid = e.msgid;
    uint8_t extra = e.crc_extra;
    if (below(20) == 0) { /* an id the dialect does not have */
        msgid = 40000 + below(1000);
        extra = (uint8_t)rnd();
    }
    const uint8_t v1 = below(12) == 0 && msgid < 256;
    uint8_t len = v1 ? e.max_msg_len : (uint8_t)(e.min_msg_len + below(e.max_msg_len - e.min_msg_len + 1u));
    if (!v1 && below(3) == 0) len = (uint8_t)(1 + below(len)); /* trimmed zeros */
    if (below(40) == 0) len = (uint8_t)below(256);          /* anything, also beyond the buffer */
    uint8_t payload[255];
    for (unsigned i = 0; i < len; ++i) payload[i] = below(4) == 0 ? 0 : (uint8_t)rnd();
    const uint8_t sysid = below(10) == 0 ? MH_SYSID : (uint8_t)(below(2) ? 255 : rnd());
    const uint8_t compid = below(10) == 0 ? MH_COMPID : (uint8_t)(below(2) ? 190 : rnd());
    std::vector<uint8_t> f;
    if (v1) {
        f = {MAVLINK_STX_MAVLINK1, len, seq, sysid, compid, (uint8_t)msgid};
    } else {
        uint8_t incompat = below(15) == 0 ? MAVLINK_IFLAG_SIGNED : 0;
        if (below(40) == 0) incompat = (uint8_t)rnd();
        f = {MAVLINK_STX, len, incompat, (uint8_t)(below(10) == 0 ? rnd() : 0), seq, sysid, compid,
             (uint8_t)msgid, (uint8_t)(msgid >> 8), (uint8_t)(msgid >> 16)};
    }
    f.insert(f.end(), payload, payload + len);
    uint16_t crc = X25_INIT_CRC;
    crc_bytes(&crc, f.data() + 1, f.size() - 1);
    crc_accumulate(extra, &crc);
    if (below(25) == 0) crc ^= (uint16_t)(1u << below(16)); /* a bad CRC */
    f.push_back((uint8_t)crc);
    f.push_back((uint8_t)(crc >> 8));
    if (!v1 && (f[2] & MAVLINK_IFLAG_SIGNED))
        for (unsigned i = 0; i < MAVLINK_SIGNATURE_BLOCK_LEN; ++i) f.push_back((uint8_t)rnd());
    switch (below(30)) { /* spoil some */
    case 0: f[below((uint32_t)f.size())] ^= (uint8_t)(1u << below(8)); break;
    case 1: f.erase(f.begin() + below((uint32_t)f.size())); break;
    case 2: f.insert(f.begin() + below((uint32_t)f.size()), below(2) ? MAVLINK_STX : (uint8_t)rnd()); break;
    case 3: f.resize(below((uint32_t)f.size())); break;
    case 4:
        for (unsigned i = below(12); i > 0; --i) out.push_back(below(3) == 0 ? MAVLINK_STX : (uint8_t)rnd());
        break;
    default: break;
    }
    out.insert(out.end(), f.begin(), f.end());
}

/* ---- what is compared ---- */
struct Event {
    size_t end;             /* index of the frame's last byte in the stream */
    mavlink_message_t msg;  /* the parser's buffer */
    mavlink_status_t status;
    LinkCounters count;
    uint8_t rx_signed;
};

static Event snapshot(const Link &l, size_t end)
{
    Event e;
    memset(&e, 0, sizeof e);
    e.end = end;
    memcpy(&e.msg, mavlink_get_channel_buffer(MAVLINK_COMM_0), sizeof e.msg);
    memcpy(&e.status, mavlink_get_channel_status(MAVLINK_COMM_0), sizeof e.status);
    e.count = l.count;
    e.rx_signed = l.rx_signed;
    return e;
}

static const char *differs(const Event &a, const Event &b)
{
    if (a.end != b.end) return "frame end";
    if (memcmp(&a.msg, &b.msg, sizeof a.msg) != 0) return "message buffer";
    if (memcmp(&a.status, &b.status, sizeof a.status) != 0) return "parser status";
    if (memcmp(&a.count, &b.count, sizeof a.count) != 0) return "counters";
    if (a.rx_signed != b.rx_signed) return "rx_signed";
    return NULL;
}

static Link g_link;

int main(int argc, char **argv)
{
    if (argc != 3) {
        fprintf(stderr, "usage: link_bulk_check SEED FRAMES\n");
        return 2;
    }
    g_rng = strtoull(argv[1], NULL, 10) * 2654435761ULL + 1;
    const unsigned frames = (unsigned)strtoul(argv[2], NULL, 10);
    std::vector<uint8_t> stream;
    for (unsigned i = 0; i < frames; ++i) add_frame(stream, (uint8_t)(below(8) == 0 ? rnd() : i));

    /* byte by byte */
    std::vector<Event> one;
    link_init(g_link);
    for (size_t i = 0; i < stream.size(); ++i)
        if (link_feed(g_link, stream[i])) one.push_back(snapshot(g_link, i));
    const Event one_end = snapshot(g_link, 0);

    /* in bulk, the bytes arriving in random chunks; what is left in the ring at the end fed byte by byte */
    std::vector<Event> bulk;
    memset(mavlink_get_channel_buffer(MAVLINK_COMM_0), 0, sizeof(mavlink_message_t));
    link_init(g_link);
    g_ring.clear();
    g_ring_head = 0;
    size_t arrived = 0;
    while (arrived < stream.size() || board_uart_available() != 0) {
        const size_t room = 255 - board_uart_available();
        size_t n = below(4) == 0 ? below(8) : below(100);
        if (n > room) n = room;
        if (n > stream.size() - arrived) n = stream.size() - arrived;
        g_ring.insert(g_ring.end(), stream.begin() + arrived, stream.begin() + arrived + n);
        arrived += n;
        uint16_t budget = (uint16_t)(1 + below(512));
        uint32_t t_last = 0;
        while (link_poll(g_link, &budget, &t_last)) bulk.push_back(snapshot(g_link, g_ring_head - 1));
        if (arrived == stream.size() && n == 0) { /* the stream is in: the rest one byte at a time */
            uint8_t b;
            while (board_uart_read(&b))
                if (link_feed(g_link, b)) bulk.push_back(snapshot(g_link, g_ring_head - 1));
        }
    }
    const Event bulk_end = snapshot(g_link, 0);

    if (one.size() != bulk.size()) {
        printf("FAIL %zu frames byte by byte, %zu in bulk\n", one.size(), bulk.size());
        return 1;
    }
    for (size_t i = 0; i < one.size(); ++i) {
        const char *what = differs(one[i], bulk[i]);
        if (what != NULL) {
            printf("FAIL frame %zu (ends at byte %zu, id %u): %s differs\n", i, one[i].end, (unsigned)one[i].msg.msgid,
                   what);
            return 1;
        }
    }
    const char *what = differs(one_end, bulk_end);
    if (what != NULL) {
        printf("FAIL at the end: %s differs\n", what);
        return 1;
    }
    printf("ok frames=%zu bytes=%zu bulk_bytes=%lu byte_reads=%lu frames_ok=%u crc_errors=%u rejected=%u\n",
           one.size(), stream.size(), g_read_n_bytes, g_read_bytes, g_link.count.frames_ok, g_link.count.crc_errors,
           g_link.count.rejected);
    return 0;
}
