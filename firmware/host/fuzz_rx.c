/*
 * fuzz_rx.c - feed stdin to the firmware's command receiver and COBS decoder
 * under AddressSanitizer/UBSan (tests/test_firmware_fuzz.py builds it with
 * -fsanitize=address,undefined).  On the Mega a stray write corrupts RAM
 * silently; here it aborts.  Prints "accepted N rejected M".
 */
#include <stdio.h>
#include <stdlib.h>

#include "../ipb_daq_fw/src/ipb_proto.h"
#include "../ipb_daq_fw/src/ipb_safety.h"

int main(void)
{
    static uint8_t data[1 << 20];
    uint8_t out[1 << 10];
    size_t n = fread(data, 1, sizeof data, stdin), i, start = 0;
    ipb_rx_t rx;
    ipb_safety_t s;
    ipb_command_t cmd;
    unsigned accepted = 0;
    uint32_t now = 0;

    ipb_rx_init(&rx);
    ipb_safety_init(&s, 0);
    for (i = 0; i < n; i++) {
        if (ipb_rx_feed(&rx, data[i], &cmd)) {
            accepted++;
            ipb_safety_command(&s, &cmd, now, (int32_t)i);
        }
        now += 10;
        ipb_safety_limits(&s, (uint8_t)(data[i] & 3u), (int32_t)i);
        ipb_safety_tick(&s, now, (uint8_t)(data[i] >> 7));
        (void)ipb_safety_output(&s);
        if (data[i] == 0) {
            /* every delimited chunk (up to 1 kB) also through the raw decoder */
            size_t len = i - start;
            if (len <= sizeof out) {
                (void)ipb_cobs_decode(data + start, len, out);
            }
            start = i + 1;
        }
    }
    printf("accepted %u rejected %u\n", accepted, (unsigned)rx.bad);
    return 0;
}
