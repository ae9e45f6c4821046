/*
 * hil_client.c: an exported uavrig controller library as the controller end of uavrig's
 * hardware-in-the-loop link (protocol version 1, docs/hil.md). What a board runs against
 * `uavrig hil serve`. The library it runs is the one of its folder, through hil_controller.h
 * (uavrig_ctrl: a linear design; uavrig_nmpc: the NMPC).
 *
 *     ./hil_client [HOST [PORT]]      (default 127.0.0.1 9000)
 *
 * Sends HELLO, reads SETUP, then answers every MEASUREMENT with a COMMAND carrying the same sequence
 * number (the same answer again when a MEASUREMENT is re-sent), until the server says BYE, whose reason it
 * prints. Little-endian on the wire whatever the host's byte order.
 */
#include <arpa/inet.h>
#include <netinet/in.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/socket.h>
#include <sys/time.h>
#include <sys/types.h>
#include <time.h>
#include <unistd.h>

#include "hil_controller.h"

enum { HELLO = 1, SETUP = 2, MEASUREMENT = 3, COMMAND = 4, BYE = 5 };
enum { HEADER_SIZE = 12, HELLO_SIZE = 44, SETUP_SIZE = 244, MEASUREMENT_SIZE = 68, COMMAND_SIZE = 28,
       BYE_SIZE = 16, VERSION = 1 };

static void put_u32(unsigned char *p, uint32_t v)
{
    int i;
    for (i = 0; i < 4; ++i) p[i] = (unsigned char)(v >> (8 * i));
}

static uint32_t get_u32(const unsigned char *p)
{
    return (uint32_t)p[0] | ((uint32_t)p[1] << 8) | ((uint32_t)p[2] << 16) | ((uint32_t)p[3] << 24);
}

static void put_f64(unsigned char *p, double d)
{
    uint64_t v;
    int i;
    memcpy(&v, &d, 8);
    for (i = 0; i < 8; ++i) p[i] = (unsigned char)(v >> (8 * i));
}

static double get_f64(const unsigned char *p)
{
    uint64_t v = 0;
    double d;
    int i;
    for (i = 0; i < 8; ++i) v |= (uint64_t)p[i] << (8 * i);
    memcpy(&d, &v, 8);
    return d;
}

/* the BYE reasons of docs/hil.md */
static const char *bye_text(uint32_t reason)
{
    static const char *const text[] = {"run complete", "client quit", "server stopped", "refused", "diverged",
                                       "link lost"};
    return reason < sizeof text / sizeof text[0] ? text[reason] : "unknown reason";
}

static void header(unsigned char *p, int type, uint32_t seq)
{
    memcpy(p, "UVRG", 4);
    p[4] = VERSION;
    p[5] = (unsigned char)type;
    p[6] = p[7] = 0;
    put_u32(p + 8, seq);
}

int main(int argc, char **argv)
{
    const char *host = argc > 1 ? argv[1] : "127.0.0.1";
    long port = 9000;
    struct sockaddr_in server;
    struct timeval tv;
    unsigned char buf[512], out[64];
    double y[4], r[2], motors[2];
    long answered = 0;
    uint32_t seq, last_seq = 0, reason = 0;
    int s, i, tries, started = 0;
    ssize_t n;

    if (argc > 2) {
        char *end = NULL;
        port = strtol(argv[2], &end, 10);
        if (end == argv[2] || *end != '\0' || port < 1 || port > 65535) {
            fprintf(stderr, "hil_client: bad port '%s' (expected 1..65535)\n", argv[2]);
            return 2;
        }
    }
    s = socket(AF_INET, SOCK_DGRAM, 0);
    if (s < 0) { perror("socket"); return 1; }
    memset(&server, 0, sizeof server);
    server.sin_family = AF_INET;
    server.sin_port = htons((unsigned short)port);
    if (inet_pton(AF_INET, host, &server.sin_addr) != 1) { fprintf(stderr, "hil_client: bad address %s\n", host); return 2; }
    if (connect(s, (struct sockaddr *)&server, sizeof server) < 0) { perror("connect"); return 1; }

    /* handshake: HELLO every 0.2 s until SETUP, for up to 30 s (the server may not be up yet: then
       the kernel reports the refused datagram at the next recv, which returns at once) */
    memset(out, 0, sizeof out);
    header(out, HELLO, 0);
    memcpy(out + HEADER_SIZE, HIL_CONTROLLER_NAME, sizeof HIL_CONTROLLER_NAME - 1);
    tv.tv_sec = 0;
    tv.tv_usec = 200000;
    setsockopt(s, SOL_SOCKET, SO_RCVTIMEO, &tv, sizeof tv);
    fprintf(stderr, "hil_client: waiting for SETUP from %s:%ld (HELLO every 0.2 s, for up to 30 s)\n", host, port);
    for (tries = 0; tries < 150; ++tries) {
        if (tries > 0 && tries % 25 == 0)
            fprintf(stderr, "hil_client: no SETUP yet after %d s\n", tries / 5);
        send(s, out, HELLO_SIZE, 0);
        n = recv(s, buf, sizeof buf, 0);
        if (n == SETUP_SIZE && memcmp(buf, "UVRG", 4) == 0 && buf[4] == VERSION && buf[5] == SETUP) break;
        if (n == BYE_SIZE && buf[5] == BYE) { fprintf(stderr, "refused by the server\n"); return 1; }
        if (n < 0) {
            struct timespec pause = {0, 200000000L};
            nanosleep(&pause, NULL);
        }
    }
    if (tries == 150) { fprintf(stderr, "no SETUP from %s:%ld within 30 s\n", host, port); return 1; }
    hil_controller_setup(get_f64(buf + HEADER_SIZE), get_f64(buf + HEADER_SIZE + 20)); /* Ts, a1 */
    tv.tv_sec = 10;
    tv.tv_usec = 0;
    setsockopt(s, SOL_SOCKET, SO_RCVTIMEO, &tv, sizeof tv);
    if (hil_controller_init() != 0) { fprintf(stderr, "the controller could not be set up (no memory)\n"); return 1; }

    for (;;) {
        n = recv(s, buf, sizeof buf, 0);
        if (n < 0) { fprintf(stderr, "no message for 10 s: giving up\n"); return 1; }
        if (n < HEADER_SIZE || memcmp(buf, "UVRG", 4) != 0 || buf[4] != VERSION || buf[6] || buf[7]) continue;
        if (buf[5] == BYE) {
            if (n == BYE_SIZE) reason = get_u32(buf + HEADER_SIZE);
            break;
        }
        if (buf[5] != MEASUREMENT || n != MEASUREMENT_SIZE) continue;
        seq = get_u32(buf + 8);
        if (started && seq <= last_seq) {
            if (seq == last_seq) send(s, out, COMMAND_SIZE, 0); /* sent again: the same answer */
            continue;                                            /* older: overtaken */
        }
        last_seq = seq;
        for (i = 0; i < 4; ++i) y[i] = get_f64(buf + HEADER_SIZE + 8 + 8 * i);
        for (i = 0; i < 2; ++i) r[i] = get_f64(buf + HEADER_SIZE + 40 + 8 * i);
        hil_controller_step(!started, y, r, motors);
        started = 1;
        header(out, COMMAND, seq);
        put_f64(out + HEADER_SIZE, motors[0]);
        put_f64(out + HEADER_SIZE + 8, motors[1]);
        send(s, out, COMMAND_SIZE, 0);
        ++answered;
    }
    fprintf(stderr, "answered %ld measurements (the server said BYE: %s)\n", answered, bye_text(reason));
    hil_controller_finish(answered);
    close(s);
    return 0;
}
