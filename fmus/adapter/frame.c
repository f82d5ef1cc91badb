/* frame.c - encoder and decoder of one MVP6 protocol frame (see PROTOCOL.md).
 *
 * Every multi-byte field is written and read byte by byte in little-endian
 * order, so the code does not depend on the host's byte order or alignment.
 */
#include "frame.h"

#include <math.h>
#include <string.h>

static const uint8_t MAGIC[4] = {0x4D, 0x56, 0x50, 0x36}; /* "MVP6" */

/* ---- CRC-32 (reflected polynomial 0xEDB88320), one bit at a time --------- */

uint32_t mvp_crc32(const uint8_t *data, size_t len)
{
    uint32_t crc = 0xFFFFFFFFu;
    for (size_t i = 0; i < len; i++) {
        crc ^= data[i];
        for (int bit = 0; bit < 8; bit++)
            crc = (crc >> 1) ^ (0xEDB88320u & (0u - (crc & 1u)));
    }
    return crc ^ 0xFFFFFFFFu;
}

/* ---- little-endian fields ------------------------------------------------ */

static void put_u16(uint8_t *p, uint16_t v) { p[0] = (uint8_t)v; p[1] = (uint8_t)(v >> 8); }

static void put_u32(uint8_t *p, uint32_t v)
{
    for (int i = 0; i < 4; i++) p[i] = (uint8_t)(v >> (8 * i));
}

static void put_u64(uint8_t *p, uint64_t v)
{
    for (int i = 0; i < 8; i++) p[i] = (uint8_t)(v >> (8 * i));
}

static uint16_t get_u16(const uint8_t *p) { return (uint16_t)(p[0] | (p[1] << 8)); }

static uint32_t get_u32(const uint8_t *p)
{
    uint32_t v = 0;
    for (int i = 3; i >= 0; i--) v = (v << 8) | p[i];
    return v;
}

static uint64_t get_u64(const uint8_t *p)
{
    uint64_t v = 0;
    for (int i = 7; i >= 0; i--) v = (v << 8) | p[i];
    return v;
}

static void put_f64(uint8_t *p, double x)
{
    uint64_t bits;
    memcpy(&bits, &x, sizeof bits);
    put_u64(p, bits);
}

static double get_f64(const uint8_t *p)
{
    uint64_t bits = get_u64(p);
    double x;
    memcpy(&x, &bits, sizeof x);
    return x;
}

/* ---- shapes -------------------------------------------------------------- */

size_t mvp_frame_size(uint16_t sample_count, uint16_t channel_count)
{
    return MVP_FRAME_OVERHEAD_BYTES + 8u * (size_t)sample_count * (size_t)channel_count;
}

static int within_limits(unsigned n, unsigned c)
{
    return n <= MVP_FRAME_MAX_SAMPLES && c <= MVP_FRAME_MAX_CHANNELS && n * c <= MVP_FRAME_MAX_VALUES;
}

static int sensor_channels_valid(unsigned c)
{
    return c >= MVP_SENSOR_CHANNELS_MIN && c <= MVP_SENSOR_CHANNELS_MAX;
}

/* The n x c a frame of this kind may have (PROTOCOL.md, "Kinds"); the session
 * layer then takes only its session's sensor channel count. */
static int shape_is_valid(uint8_t kind, unsigned n, unsigned c)
{
    switch (kind) {
    case MVP_KIND_HELLO:
    case MVP_KIND_REFUSE: return n == 1 && c == MVP_CONFIG_VALUES;
    case MVP_KIND_WELCOME: return n == 1 && c >= MVP_CONFIG_VALUES && sensor_channels_valid(c - MVP_CONFIG_VALUES);
    case MVP_KIND_COMMAND: return n >= 1 && c == MVP_COMMAND_CHANNELS;
    case MVP_KIND_SENSOR: return n >= 1 && sensor_channels_valid(c);
    case MVP_KIND_BYE:
    case MVP_KIND_FAREWELL: return n == 0 && c == 0;
    default: return 0;
    }
}

/* ---- encoder ------------------------------------------------------------- */

mvp_frame_result mvp_frame_encode(const mvp_frame *frame, uint8_t *out, size_t capacity,
                                  size_t *written)
{
    unsigned n = frame->sample_count, c = frame->channel_count;
    if (!within_limits(n, c)) return MVP_FRAME_NO_ROOM;
    size_t size = mvp_frame_size(frame->sample_count, frame->channel_count);
    if (size > capacity) return MVP_FRAME_NO_ROOM;

    memcpy(out, MAGIC, 4);
    out[4] = MVP_FRAME_VERSION;
    out[5] = frame->kind;
    put_u16(out + 6, frame->status);
    put_u32(out + 8, frame->session);
    put_u32(out + 12, frame->sequence);
    put_u64(out + 16, (uint64_t)frame->first_sample);
    put_u16(out + 24, frame->sample_count);
    put_u16(out + 26, frame->channel_count);
    for (size_t i = 0; i < (size_t)n * c; i++)
        put_f64(out + MVP_FRAME_HEADER_BYTES + 8 * i, frame->values[i]);
    put_u32(out + size - 4, mvp_crc32(out, size - 4));
    *written = size;
    return MVP_FRAME_OK;
}

/* ---- decoder ------------------------------------------------------------- */

mvp_frame_result mvp_frame_decode(const uint8_t *data, size_t len, mvp_frame *frame)
{
    if (len < MVP_FRAME_OVERHEAD_BYTES) return MVP_FRAME_TOO_SHORT;
    if (memcmp(data, MAGIC, 4) != 0) return MVP_FRAME_BAD_MAGIC;
    if (data[4] != MVP_FRAME_VERSION) return MVP_FRAME_BAD_VERSION;
    uint8_t kind = data[5];
    if (kind < MVP_KIND_HELLO || kind > MVP_KIND_FAREWELL) return MVP_FRAME_BAD_KIND;
    unsigned n = get_u16(data + 24), c = get_u16(data + 26);
    if (!within_limits(n, c)) return MVP_FRAME_TOO_LARGE;
    if (len != mvp_frame_size((uint16_t)n, (uint16_t)c)) return MVP_FRAME_BAD_LENGTH;
    if (get_u32(data + len - 4) != mvp_crc32(data, len - 4)) return MVP_FRAME_BAD_CHECKSUM;
    if (!shape_is_valid(kind, n, c)) return MVP_FRAME_BAD_SHAPE;

    frame->kind = kind;
    frame->status = get_u16(data + 6);
    frame->session = get_u32(data + 8);
    frame->sequence = get_u32(data + 12);
    frame->first_sample = (int64_t)get_u64(data + 16);
    frame->sample_count = (uint16_t)n;
    frame->channel_count = (uint16_t)c;
    for (size_t i = 0; i < (size_t)n * c; i++) {
        double x = get_f64(data + MVP_FRAME_HEADER_BYTES + 8 * i);
        if (!isfinite(x)) return MVP_FRAME_NOT_FINITE;
        frame->values[i] = x;
    }
    return MVP_FRAME_OK;
}

const char *mvp_frame_result_text(mvp_frame_result result)
{
    switch (result) {
    case MVP_FRAME_OK: return "valid frame";
    case MVP_FRAME_TOO_SHORT: return "shorter than a frame header";
    case MVP_FRAME_BAD_MAGIC: return "bad magic";
    case MVP_FRAME_BAD_VERSION: return "unsupported protocol version";
    case MVP_FRAME_BAD_KIND: return "unknown frame kind";
    case MVP_FRAME_TOO_LARGE: return "sample or channel count above the limits";
    case MVP_FRAME_BAD_LENGTH: return "length does not match the sample and channel counts";
    case MVP_FRAME_BAD_CHECKSUM: return "bad checksum";
    case MVP_FRAME_BAD_SHAPE: return "sample and channel counts wrong for the frame kind";
    case MVP_FRAME_NOT_FINITE: return "a value is NaN or infinite";
    case MVP_FRAME_NO_ROOM: return "frame does not fit the buffer";
    }
    return "unknown result";
}
