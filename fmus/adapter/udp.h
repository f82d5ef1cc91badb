/* udp.h - the adapter's UDP transport: one connected datagram socket and a clock.
 *
 * POSIX sockets. The socket is connect()ed to the rig, so the kernel delivers
 * only the rig's datagrams, and an ICMP "port unreachable" (no rig listening)
 * is reported, which the caller treats as "nothing received".
 */
#ifndef MVP_UDP_H
#define MVP_UDP_H

#include <stddef.h>
#include <stdint.h>

typedef struct {
    int fd;                       /* -1 when closed */
    int port_unreachable;         /* set when the kernel reported ICMP port unreachable */
} mvp_udp;

/* Seconds on a monotonic clock (CLOCK_MONOTONIC). */
double mvp_monotonic_s(void);

/* Open a socket connected to address:port (an IPv4 address or a host name).
 * Returns 0, or -1 with a message in err[0..errlen-1]. */
int mvp_udp_open(mvp_udp *udp, const char *address, int port, char *err, size_t errlen);

/* Send one datagram. Returns 0, or -1 (the datagram is lost, as on a network). */
int mvp_udp_send(mvp_udp *udp, const uint8_t *data, size_t len);

/* What mvp_udp_receive returns when a signal the process handles arrived while it waited. */
#define MVP_UDP_INTERRUPTED (-2)

/* Wait at most timeout_s (>= 0) for one datagram and copy it to buf.
 * Returns its length (datagrams longer than capacity are truncated to it),
 * 0 if none arrived in time, -1 on a socket error (err filled), or
 * MVP_UDP_INTERRUPTED when a signal with a handler interrupted the wait
 * (EINTR: the master's Ctrl-C or SIGTERM; the caller decides whether to stop). */
long mvp_udp_receive(mvp_udp *udp, uint8_t *buf, size_t capacity, double timeout_s, char *err, size_t errlen);

void mvp_udp_close(mvp_udp *udp);

#endif
