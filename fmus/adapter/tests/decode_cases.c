/* decode_cases.c - run the C frame decoder on test cases from stdin (a test driver).
 *
 * Input: a sequence of cases, each a u32 little-endian length then that many
 * bytes. Output: one line per case, "<result code>" for a rejected datagram,
 * or "0 kind status session sequence first_sample n c crc" for a valid frame,
 * where crc is the CRC-32 of the decoded values re-encoded (so the Python test
 * can compare every decoded field with its own decoder). Built by
 * tests/test_protocol.py, with the address and undefined-behaviour sanitizers
 * when the compiler has them.
 */
#include <stdio.h>
#include <stdlib.h>

#include "../frame.h"

int main(void)
{
    static uint8_t data[1 << 17];
    static uint8_t again[MVP_FRAME_MAX_BYTES];
    mvp_frame *frame = malloc(sizeof *frame);
    if (frame == NULL) return 2;
    for (long cases = 0; cases < 10000000; cases++) {
        uint8_t head[4];
        if (fread(head, 1, 4, stdin) != 4) break;
        size_t len = (size_t)head[0] | (size_t)head[1] << 8 | (size_t)head[2] << 16 | (size_t)head[3] << 24;
        if (len > sizeof data || fread(data, 1, len, stdin) != len) return 3;
        /* copy into an exactly sized block so the sanitizer sees any overread */
        uint8_t *exact = malloc(len ? len : 1);
        if (exact == NULL) return 2;
        for (size_t i = 0; i < len; i++) exact[i] = data[i];
        mvp_frame_result r = mvp_frame_decode(exact, len, frame);
        free(exact);
        if (r != MVP_FRAME_OK) {
            printf("%d\n", (int)r);
            continue;
        }
        size_t written = 0;
        if (mvp_frame_encode(frame, again, sizeof again, &written) != MVP_FRAME_OK) return 4;
        printf("0 %u %u %u %u %lld %u %u %u\n", frame->kind, frame->status, (unsigned)frame->session,
               (unsigned)frame->sequence, (long long)frame->first_sample, frame->sample_count,
               frame->channel_count, (unsigned)mvp_crc32(again, written));
    }
    free(frame);
    return 0;
}
