/*
 * fw_sim.c - run the built firmware (ipb_daq_fw.elf) in simavr and drive its
 * pins from a script, for tests/test_firmware_simavr.py.
 *
 *   gcc -O2 -I/usr/include/simavr -o fw_sim fw_sim.c -lsimavr -l:libelf.so.1
 *   fw_sim FIRMWARE.elf TELEMETRY.bin < script
 *
 * Every byte the firmware sends on UART0 is appended to TELEMETRY.bin (the
 * test decodes it with ipb_daq.protocol).  Script lines (times in us):
 *   run US                      simulate US microseconds
 *   pin PORT BIT LEVEL          drive an input pin (e.g. "pin D 0 1")
 *   quad PORT BIT_A BIT_B N US  N quadrature edges (sign = direction, A leads B
 *                               for N > 0), one every US microseconds
 *   jump PORT BIT_A BIT_B       flip A and B together (an illegal transition)
 *   send HEX                    bytes into UART0's receiver
 *   peek ADDR                   print "peek ADDR VALUE" (data-space address, hex)
 *   cycles                      print "cycles N"
 *   profile                     print "prof PC CYCLES" for every program address that
 *                               used cycles since the start (PC = byte address)
 */
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <avr_ioport.h>
#include <avr_uart.h>
#include <sim_avr.h>
#include <sim_elf.h>

static FILE *g_out;
static uint64_t g_prof[128 * 1024];  /* cycles spent at each flash word address */
static uint8_t g_level[12][8];  /* what the harness drives, ports A..L */

static void uart_out(struct avr_irq_t *irq, uint32_t value, void *param)
{
    (void)irq;
    (void)param;
    fputc((int)(value & 0xFF), g_out);
}

static void run_us(avr_t *avr, double us)
{
    avr_cycle_count_t end = avr->cycle + (avr_cycle_count_t)(us * 16.0);
    while (avr->cycle < end) {
        avr_cycle_count_t before = avr->cycle;
        uint32_t pc = avr->pc;
        int state = avr_run(avr);
        g_prof[(pc >> 1) & (128 * 1024 - 1)] += avr->cycle - before;
        if (state == cpu_Done || state == cpu_Crashed) {
            fprintf(stderr, "fw_sim: cpu stopped (state %d)\n", state);
            exit(3);
        }
    }
}

static void drive(avr_t *avr, char port, int bit, int level)
{
    g_level[port - 'A'][bit] = (uint8_t)level;
    avr_raise_irq(avr_io_getirq(avr, AVR_IOCTL_IOPORT_GETIRQ(port), bit), (uint32_t)level);
}

/* One quadrature step from the driven levels: states 0 -> 1 -> 3 -> 2 (A leads B) is +1. */
static void quad_step(avr_t *avr, char port, int a, int b, int dir)
{
    static const uint8_t next_up[4] = {1, 3, 0, 2};   /* state (B<<1)|A -> next for +1 */
    static const uint8_t next_down[4] = {2, 0, 3, 1};
    uint8_t s = (uint8_t)(g_level[port - 'A'][a] | (g_level[port - 'A'][b] << 1));
    uint8_t n = dir > 0 ? next_up[s] : next_down[s];
    if ((n & 1u) != (s & 1u)) {
        drive(avr, port, a, n & 1u);
    } else {
        drive(avr, port, b, (n >> 1) & 1u);
    }
}

int main(int argc, char **argv)
{
    elf_firmware_t fw;
    avr_t *avr;
    uint32_t flags = 0;
    char line[512];

    if (argc != 3) {
        fprintf(stderr, "usage: fw_sim FIRMWARE.elf TELEMETRY.bin < script\n");
        return 2;
    }
    memset(&fw, 0, sizeof fw);
    if (elf_read_firmware(argv[1], &fw) != 0) {
        fprintf(stderr, "fw_sim: cannot read %s\n", argv[1]);
        return 2;
    }
    avr = avr_make_mcu_by_name("atmega2560");
    if (avr == NULL) {
        fprintf(stderr, "fw_sim: simavr has no atmega2560\n");
        return 2;
    }
    avr_init(avr);
    fw.frequency = 16000000;
    avr_load_firmware(avr, &fw);
    avr->frequency = 16000000;
    avr->log = 0;

    g_out = fopen(argv[2], "wb");
    if (g_out == NULL) {
        perror(argv[2]);
        return 2;
    }
    avr_ioctl(avr, AVR_IOCTL_UART_GET_FLAGS('0'), &flags);
    flags &= ~AVR_UART_FLAG_STDIO;
    avr_ioctl(avr, AVR_IOCTL_UART_SET_FLAGS('0'), &flags);
    avr_irq_register_notify(avr_io_getirq(avr, AVR_IOCTL_UART_GETIRQ('0'), UART_IRQ_OUTPUT),
                            uart_out, NULL);

    while (fgets(line, sizeof line, stdin) != NULL) {
        char port, hex[400];
        int bit, level, a, b, n;
        double us;
        unsigned addr;
        if (sscanf(line, "run %lf", &us) == 1) {
            run_us(avr, us);
        } else if (sscanf(line, "pin %c %d %d", &port, &bit, &level) == 3) {
            drive(avr, port, bit, level);
        } else if (sscanf(line, "quad %c %d %d %d %lf", &port, &a, &b, &n, &us) == 5) {
            int k;
            for (k = 0; k < abs(n); k++) {
                quad_step(avr, port, a, b, n > 0 ? 1 : -1);
                run_us(avr, us);
            }
        } else if (sscanf(line, "jump %c %d %d", &port, &a, &b) == 3) {
            /* both channels at once: the ISR sees a two-step jump */
            g_level[port - 'A'][a] ^= 1u;
            g_level[port - 'A'][b] ^= 1u;
            avr_raise_irq(avr_io_getirq(avr, AVR_IOCTL_IOPORT_GETIRQ(port), a), g_level[port - 'A'][a]);
            avr_raise_irq(avr_io_getirq(avr, AVR_IOCTL_IOPORT_GETIRQ(port), b), g_level[port - 'A'][b]);
        } else if (sscanf(line, "send %399s", hex) == 1) {
            size_t i;
            for (i = 0; hex[i] && hex[i + 1]; i += 2) {
                unsigned v;
                sscanf(hex + i, "%2x", &v);
                avr_raise_irq(avr_io_getirq(avr, AVR_IOCTL_UART_GETIRQ('0'), UART_IRQ_INPUT), v);
            }
        } else if (sscanf(line, "peek %x", &addr) == 1) {
            printf("peek %x %u\n", addr, avr->data[addr]);
        } else if (strncmp(line, "profile", 7) == 0) {
            size_t i;
            for (i = 0; i < 128 * 1024; i++) {
                if (g_prof[i]) {
                    printf("prof %zx %llu\n", i * 2, (unsigned long long)g_prof[i]);
                }
            }
        } else if (strncmp(line, "cycles", 6) == 0) {
            printf("cycles %llu\n", (unsigned long long)avr->cycle);
        }
        fflush(stdout);
    }
    fclose(g_out);
    return 0;
}
