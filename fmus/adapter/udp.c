/* udp.c - the adapter's UDP transport (POSIX sockets, poll and a monotonic clock). */
#define _POSIX_C_SOURCE 200809L

#include "udp.h"

#include <errno.h>
#include <netdb.h>
#include <poll.h>
#include <stdio.h>
#include <string.h>
#include <sys/socket.h>
#include <sys/types.h>
#include <time.h>
#include <unistd.h>

double mvp_monotonic_s(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

int mvp_udp_open(mvp_udp *udp, const char *address, int port, char *err, size_t errlen)
{
    udp->fd = -1;
    udp->port_unreachable = 0;
    if (port < 1 || port > 65535) {
        snprintf(err, errlen, "rigPort %d is not a UDP port (1..65535)", port);
        return -1;
    }
    char service[16];
    snprintf(service, sizeof service, "%d", port);
    struct addrinfo hints, *found = NULL;
    memset(&hints, 0, sizeof hints);
    hints.ai_family = AF_INET;
    hints.ai_socktype = SOCK_DGRAM;
    int rc = getaddrinfo(address, service, &hints, &found);
    if (rc != 0 || found == NULL) {
        snprintf(err, errlen, "cannot resolve rigAddress \"%s\": %s", address, gai_strerror(rc));
        return -1;
    }
    int fd = socket(found->ai_family, found->ai_socktype, found->ai_protocol);
    if (fd < 0) {
        snprintf(err, errlen, "socket: %s", strerror(errno));
        freeaddrinfo(found);
        return -1;
    }
    int rcvbuf = 4 << 20; /* room for a burst of sensor frames; the kernel caps it */
    setsockopt(fd, SOL_SOCKET, SO_RCVBUF, &rcvbuf, sizeof rcvbuf);
    if (connect(fd, found->ai_addr, found->ai_addrlen) != 0) {
        snprintf(err, errlen, "connect to %s:%d: %s", address, port, strerror(errno));
        close(fd);
        freeaddrinfo(found);
        return -1;
    }
    freeaddrinfo(found);
    udp->fd = fd;
    return 0;
}

int mvp_udp_send(mvp_udp *udp, const uint8_t *data, size_t len)
{
    if (udp->fd < 0) return -1;
    ssize_t sent = send(udp->fd, data, len, 0);
    if (sent < 0 && errno == ECONNREFUSED) udp->port_unreachable = 1;
    return sent == (ssize_t)len ? 0 : -1;
}

long mvp_udp_receive(mvp_udp *udp, uint8_t *buf, size_t capacity, double timeout_s, char *err, size_t errlen)
{
    if (udp->fd < 0) {
        snprintf(err, errlen, "socket is closed");
        return -1;
    }
    double deadline = mvp_monotonic_s() + (timeout_s > 0 ? timeout_s : 0);
    for (int attempt = 0; attempt < 100000; attempt++) {
        double left = deadline - mvp_monotonic_s();
        int wait_ms = left > 0 ? (int)(left * 1000.0 + 0.999) : 0;
        struct pollfd pfd = {udp->fd, POLLIN, 0};
        int ready = poll(&pfd, 1, wait_ms);
        if (ready < 0) {
            /* A handled signal (the master's Ctrl-C, SIGTERM): return, so that the master's
             * handler runs now, not after the rig's reply or the timeout */
            if (errno == EINTR) return MVP_UDP_INTERRUPTED;
            snprintf(err, errlen, "poll: %s", strerror(errno));
            return -1;
        }
        if (ready == 0) {
            if (mvp_monotonic_s() >= deadline) return 0;
            continue; /* poll's millisecond rounding woke us early */
        }
        ssize_t got = recv(udp->fd, buf, capacity, 0);
        if (got >= 0) return (long)got;
        if (errno == ECONNREFUSED) {
            udp->port_unreachable = 1; /* nobody listens there (yet): like silence */
            continue;
        }
        if (errno == EINTR) return MVP_UDP_INTERRUPTED;
        if (errno == EAGAIN || errno == EWOULDBLOCK) continue;
        snprintf(err, errlen, "recv: %s", strerror(errno));
        return -1;
    }
    return 0;
}

void mvp_udp_close(mvp_udp *udp)
{
    if (udp->fd >= 0) close(udp->fd);
    udp->fd = -1;
}
