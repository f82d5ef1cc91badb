/* lateness.h - the lateness histogram shared by the stepping core's timing log
 * (stepping_core.c) and the rig emulator's real-time clock (../rig/rig_emulator.c),
 * so that both count into the same bins. Bin i counts events whose lateness is
 * below MVP_LATENESS_EDGES_NS[i] (and at least the previous edge); the last bin
 * has no upper edge. Python reads the edges through mvp_core_bin_edges_ns(). */
#ifndef MVP_LATENESS_H
#define MVP_LATENESS_H

#include <stdint.h>

#define MVP_LATENESS_BINS 16

static const int64_t MVP_LATENESS_EDGES_NS[MVP_LATENESS_BINS - 1] = {
    10000, 20000, 50000, 100000, 200000, 500000,                    /* 10 us .. 0.5 ms */
    1000000, 2000000, 5000000, 10000000, 20000000, 50000000,        /* 1 ms .. 50 ms */
    100000000, 200000000, 500000000                                 /* 0.1 s .. 0.5 s */
};

static inline int mvp_lateness_bin(int64_t lateness_ns)
{
    int i = 0;
    while (i < MVP_LATENESS_BINS - 1 && lateness_ns >= MVP_LATENESS_EDGES_NS[i]) i++;
    return i;
}

#endif
