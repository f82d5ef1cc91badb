/* frame.h - encoder and decoder of one MVP6 protocol frame (see PROTOCOL.md).
 *
 * Pure functions on byte buffers: no sockets, no allocation, no global state.
 * The decoder never reads outside the buffer it is given and rejects any
 * datagram that is not a valid frame, with the reason.
 */
#ifndef MVP_FRAME_H
#define MVP_FRAME_H

#include <stddef.h>
#include <stdint.h>

#define MVP_FRAME_VERSION 2
#define MVP_FRAME_HEADER_BYTES 28          /* bytes before the values */
#define MVP_FRAME_OVERHEAD_BYTES 32        /* header + CRC-32 */
#define MVP_FRAME_MAX_SAMPLES 1024         /* n */
#define MVP_FRAME_MAX_CHANNELS 64          /* c */
#define MVP_FRAME_MAX_VALUES 4096          /* n * c */
#define MVP_FRAME_MAX_BYTES (MVP_FRAME_OVERHEAD_BYTES + 8 * MVP_FRAME_MAX_VALUES)

/* Channel counts and configuration vector of this platform. A rig has nSensors
 * accelerometers, MVP_MIN_SENSORS..MVP_MAX_SENSORS; a sensor sample is its
 * nSensors accelerometer signals then the six platform accelerations:
 * MVP_SENSOR_CHANNELS(nSensors) channels, agreed in the handshake.
 * MVP_MAX_SENSORS is the C side's copy of mvp.contract.MAX_SENSORS (the
 * interface's sensorAccel[1..MAX_SENSORS]); tests/test_protocol.py keeps them equal. */
#define MVP_MAX_SENSORS 12
#define MVP_MIN_SENSORS 6                  /* as many as the platform's DOFs */
#define MVP_COMMAND_CHANNELS 6             /* leg forces, N */
#define MVP_PLATFORM_CHANNELS 6            /* platformAccel[6], after the accelerometers */
#define MVP_SENSOR_CHANNELS(n_sensors) ((n_sensors) + MVP_PLATFORM_CHANNELS)
#define MVP_SENSOR_CHANNELS_MIN MVP_SENSOR_CHANNELS(MVP_MIN_SENSORS)   /* 12 */
#define MVP_SENSOR_CHANNELS_MAX MVP_SENSOR_CHANNELS(MVP_MAX_SENSORS)   /* 18 */
#define MVP_CONFIG_VALUES 8
enum mvp_config_index {
    MVP_CONFIG_SAMPLE_PERIOD = 0,          /* s */
    MVP_CONFIG_COMMAND_CHANNELS = 1,
    MVP_CONFIG_SENSOR_CHANNELS = 2,
    MVP_CONFIG_MODE = 3,                   /* enum mvp_mode */
    MVP_CONFIG_MAX_SAMPLES_PER_FRAME = 4,
    MVP_CONFIG_START_TIME = 5,             /* s */
    MVP_CONFIG_WATCHDOG_TIMEOUT = 6,       /* s, reported by the rig */
    MVP_CONFIG_RAMP_DOWN_TIME = 7          /* s, reported by the rig */
};

enum mvp_mode { MVP_MODE_LOCKSTEP = 0, MVP_MODE_REALTIME = 1 };

enum mvp_frame_kind {
    MVP_KIND_HELLO = 1,
    MVP_KIND_WELCOME = 2,
    MVP_KIND_REFUSE = 3,
    MVP_KIND_COMMAND = 4,
    MVP_KIND_SENSOR = 5,
    MVP_KIND_BYE = 6,
    MVP_KIND_FAREWELL = 7
};

/* REFUSE and FAREWELL status codes, SENSOR status bits. */
enum mvp_refuse_reason {
    MVP_REFUSE_SAMPLE_PERIOD = 1, MVP_REFUSE_CHANNELS = 2, MVP_REFUSE_MODE = 3,
    MVP_REFUSE_BUSY = 4, MVP_REFUSE_CONFIG = 5
};
enum mvp_farewell_reason {
    MVP_FAREWELL_BYE = 0, MVP_FAREWELL_WATCHDOG = 1, MVP_FAREWELL_RIG_ERROR = 2,
    MVP_FAREWELL_UNKNOWN_SESSION = 3
};
#define MVP_SENSOR_STATUS_RAMPING 0x0001u
#define MVP_SENSOR_STATUS_COMMAND_LATE 0x0002u

/* Why a datagram was rejected (MVP_FRAME_OK = 0: it is a valid frame). */
typedef enum {
    MVP_FRAME_OK = 0,
    MVP_FRAME_TOO_SHORT,       /* fewer than 32 bytes */
    MVP_FRAME_BAD_MAGIC,
    MVP_FRAME_BAD_VERSION,
    MVP_FRAME_BAD_KIND,
    MVP_FRAME_TOO_LARGE,       /* n, c or n*c above the limits */
    MVP_FRAME_BAD_LENGTH,      /* length is not 32 + 8*n*c */
    MVP_FRAME_BAD_CHECKSUM,
    MVP_FRAME_BAD_SHAPE,       /* n x c not one of its kind's */
    MVP_FRAME_NOT_FINITE,      /* a NaN or infinite value */
    MVP_FRAME_NO_ROOM          /* encoder: output buffer too small or bad frame */
} mvp_frame_result;

/* One decoded frame. values[i*channel_count + k] is channel k of sample
 * first_sample + i. */
typedef struct {
    uint8_t kind;              /* enum mvp_frame_kind */
    uint16_t status;
    uint32_t session;
    uint32_t sequence;
    int64_t first_sample;
    uint16_t sample_count;     /* n */
    uint16_t channel_count;    /* c */
    double values[MVP_FRAME_MAX_VALUES];
} mvp_frame;

/* CRC-32 (ISO-HDLC, as zlib.crc32) of len bytes. */
uint32_t mvp_crc32(const uint8_t *data, size_t len);

/* Bytes of the encoded frame with n samples of c channels. */
size_t mvp_frame_size(uint16_t sample_count, uint16_t channel_count);

/* Write frame to out (capacity bytes); *written receives its length.
 * Returns MVP_FRAME_OK, or MVP_FRAME_NO_ROOM if out is too small or the
 * frame's n and c exceed the limits. The encoder does not check the shape of
 * the kind, so tests can build invalid frames on purpose. */
mvp_frame_result mvp_frame_encode(const mvp_frame *frame, uint8_t *out, size_t capacity,
                                  size_t *written);

/* Decode the datagram data[0..len-1] into *frame. Returns MVP_FRAME_OK or the
 * first rule of PROTOCOL.md it breaks; *frame is unspecified on failure. */
mvp_frame_result mvp_frame_decode(const uint8_t *data, size_t len, mvp_frame *frame);

/* A short English description of a result ("bad checksum", ...). */
const char *mvp_frame_result_text(mvp_frame_result result);

#endif
