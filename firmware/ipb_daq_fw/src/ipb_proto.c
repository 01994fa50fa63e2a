/* ipb_proto.c - COBS framing, CRC-16/CCITT-FALSE, telemetry and commands. */
#include "ipb_proto.h"

#ifdef __AVR__
#include <avr/pgmspace.h>
#define IPB_ROM PROGMEM
#define IPB_ROM_U16(p) pgm_read_word(p)
#else
#define IPB_ROM
#define IPB_ROM_U16(p) (*(p))
#endif

/* CRC_TABLE[i] = CRC of the byte i shifted through poly 0x1021 (MSB first).
 * Byte-wise table lookup: about 1 us per byte on the 16 MHz Mega (the bitwise
 * form measured 6.3 us per byte in simavr); 512 bytes of flash, no RAM. */
static const uint16_t CRC_TABLE[256] IPB_ROM = {
    0x0000, 0x1021, 0x2042, 0x3063, 0x4084, 0x50A5, 0x60C6, 0x70E7,
    0x8108, 0x9129, 0xA14A, 0xB16B, 0xC18C, 0xD1AD, 0xE1CE, 0xF1EF,
    0x1231, 0x0210, 0x3273, 0x2252, 0x52B5, 0x4294, 0x72F7, 0x62D6,
    0x9339, 0x8318, 0xB37B, 0xA35A, 0xD3BD, 0xC39C, 0xF3FF, 0xE3DE,
    0x2462, 0x3443, 0x0420, 0x1401, 0x64E6, 0x74C7, 0x44A4, 0x5485,
    0xA56A, 0xB54B, 0x8528, 0x9509, 0xE5EE, 0xF5CF, 0xC5AC, 0xD58D,
    0x3653, 0x2672, 0x1611, 0x0630, 0x76D7, 0x66F6, 0x5695, 0x46B4,
    0xB75B, 0xA77A, 0x9719, 0x8738, 0xF7DF, 0xE7FE, 0xD79D, 0xC7BC,
    0x48C4, 0x58E5, 0x6886, 0x78A7, 0x0840, 0x1861, 0x2802, 0x3823,
    0xC9CC, 0xD9ED, 0xE98E, 0xF9AF, 0x8948, 0x9969, 0xA90A, 0xB92B,
    0x5AF5, 0x4AD4, 0x7AB7, 0x6A96, 0x1A71, 0x0A50, 0x3A33, 0x2A12,
    0xDBFD, 0xCBDC, 0xFBBF, 0xEB9E, 0x9B79, 0x8B58, 0xBB3B, 0xAB1A,
    0x6CA6, 0x7C87, 0x4CE4, 0x5CC5, 0x2C22, 0x3C03, 0x0C60, 0x1C41,
    0xEDAE, 0xFD8F, 0xCDEC, 0xDDCD, 0xAD2A, 0xBD0B, 0x8D68, 0x9D49,
    0x7E97, 0x6EB6, 0x5ED5, 0x4EF4, 0x3E13, 0x2E32, 0x1E51, 0x0E70,
    0xFF9F, 0xEFBE, 0xDFDD, 0xCFFC, 0xBF1B, 0xAF3A, 0x9F59, 0x8F78,
    0x9188, 0x81A9, 0xB1CA, 0xA1EB, 0xD10C, 0xC12D, 0xF14E, 0xE16F,
    0x1080, 0x00A1, 0x30C2, 0x20E3, 0x5004, 0x4025, 0x7046, 0x6067,
    0x83B9, 0x9398, 0xA3FB, 0xB3DA, 0xC33D, 0xD31C, 0xE37F, 0xF35E,
    0x02B1, 0x1290, 0x22F3, 0x32D2, 0x4235, 0x5214, 0x6277, 0x7256,
    0xB5EA, 0xA5CB, 0x95A8, 0x8589, 0xF56E, 0xE54F, 0xD52C, 0xC50D,
    0x34E2, 0x24C3, 0x14A0, 0x0481, 0x7466, 0x6447, 0x5424, 0x4405,
    0xA7DB, 0xB7FA, 0x8799, 0x97B8, 0xE75F, 0xF77E, 0xC71D, 0xD73C,
    0x26D3, 0x36F2, 0x0691, 0x16B0, 0x6657, 0x7676, 0x4615, 0x5634,
    0xD94C, 0xC96D, 0xF90E, 0xE92F, 0x99C8, 0x89E9, 0xB98A, 0xA9AB,
    0x5844, 0x4865, 0x7806, 0x6827, 0x18C0, 0x08E1, 0x3882, 0x28A3,
    0xCB7D, 0xDB5C, 0xEB3F, 0xFB1E, 0x8BF9, 0x9BD8, 0xABBB, 0xBB9A,
    0x4A75, 0x5A54, 0x6A37, 0x7A16, 0x0AF1, 0x1AD0, 0x2AB3, 0x3A92,
    0xFD2E, 0xED0F, 0xDD6C, 0xCD4D, 0xBDAA, 0xAD8B, 0x9DE8, 0x8DC9,
    0x7C26, 0x6C07, 0x5C64, 0x4C45, 0x3CA2, 0x2C83, 0x1CE0, 0x0CC1,
    0xEF1F, 0xFF3E, 0xCF5D, 0xDF7C, 0xAF9B, 0xBFBA, 0x8FD9, 0x9FF8,
    0x6E17, 0x7E36, 0x4E55, 0x5E74, 0x2E93, 0x3EB2, 0x0ED1, 0x1EF0,
};

uint16_t ipb_crc16(uint16_t crc, const uint8_t *data, size_t len)
{
    size_t i;
    for (i = 0; i < len; i++) {
        crc = (uint16_t)((crc << 8) ^ IPB_ROM_U16(&CRC_TABLE[(uint8_t)((crc >> 8) ^ data[i])]));
    }
    return crc;
}

size_t ipb_cobs_encode(const uint8_t *in, size_t len, uint8_t *out)
{
    size_t read = 0, write = 1, code_at = 0;
    uint8_t code = 1;
    while (read < len) {
        if (in[read] == 0) {
            out[code_at] = code;
            code_at = write++;
            code = 1;
        } else {
            out[write++] = in[read];
            code++;
            /* A full 254-byte block ends; open the next only if input remains. */
            if (code == 0xFF && read + 1 < len) {
                out[code_at] = code;
                code_at = write++;
                code = 1;
            }
        }
        read++;
    }
    out[code_at] = code;
    return write;
}

int ipb_cobs_decode(const uint8_t *in, size_t len, uint8_t *out)
{
    size_t read = 0, write = 0;
    while (read < len) {
        uint8_t code = in[read];
        uint8_t i;
        if (code == 0 || read + code > len) {
            return -1;
        }
        read++;
        for (i = 1; i < code; i++) {
            if (in[read] == 0) {
                return -1;
            }
            out[write++] = in[read++];
        }
        /* A block shorter than 255 stands for a zero, unless it ends the frame. */
        if (code != 0xFF && read < len) {
            out[write++] = 0;
        }
    }
    return (int)write;
}

size_t ipb_frame(const uint8_t *payload, size_t len, uint8_t *out)
{
    /* Payloads here are at most 29 bytes; 64 leaves room for any of them. */
    uint8_t tmp[64];
    size_t i, n;
    uint16_t crc;
    if (len + IPB_CRC_LEN > sizeof tmp) {
        return 0;
    }
    for (i = 0; i < len; i++) {
        tmp[i] = payload[i];
    }
    crc = ipb_crc16(0xFFFFu, payload, len);
    tmp[len] = (uint8_t)(crc >> 8);
    tmp[len + 1] = (uint8_t)(crc & 0xFFu);
    n = ipb_cobs_encode(tmp, len + IPB_CRC_LEN, out);
    out[n] = 0;
    return n + 1;
}

static uint8_t *put_u16(uint8_t *p, uint16_t v)
{
    p[0] = (uint8_t)(v & 0xFFu);
    p[1] = (uint8_t)(v >> 8);
    return p + 2;
}

static uint8_t *put_u32(uint8_t *p, uint32_t v)
{
    p[0] = (uint8_t)(v & 0xFFu);
    p[1] = (uint8_t)((v >> 8) & 0xFFu);
    p[2] = (uint8_t)((v >> 16) & 0xFFu);
    p[3] = (uint8_t)(v >> 24);
    return p + 4;
}

static uint16_t get_u16(const uint8_t *p)
{
    return (uint16_t)(p[0] | ((uint16_t)p[1] << 8));
}

size_t ipb_pack_telemetry(const ipb_telemetry_t *t, uint8_t *out)
{
    uint8_t payload[IPB_TELEMETRY_PAYLOAD_LEN];
    uint8_t *p = payload;
    *p++ = IPB_MSG_TELEMETRY;
    p = put_u16(p, t->seq);
    p = put_u32(p, t->t_us);
    p = put_u32(p, (uint32_t)t->count_cart);
    p = put_u32(p, (uint32_t)t->count_pend);
    p = put_u32(p, (uint32_t)t->limit_count);
    p = put_u16(p, (uint16_t)t->duty);
    p = put_u16(p, t->flags);
    p = put_u16(p, t->err_cart);
    p = put_u16(p, t->err_pend);
    p = put_u16(p, t->rx_bad);
    return ipb_frame(payload, IPB_TELEMETRY_PAYLOAD_LEN, out);
}

size_t ipb_pack_command(const ipb_command_t *c, uint8_t *out)
{
    uint8_t payload[IPB_CMD_MAX_PAYLOAD_LEN];
    uint8_t *p = payload;
    *p++ = c->type;
    switch (c->type) {
    case IPB_CMD_SET_VOLTAGE:
        p = put_u16(p, (uint16_t)c->voltage_mv);
        p = put_u16(p, c->supply_mv);
        break;
    case IPB_CMD_BRAKE:
        p = put_u16(p, c->brake);
        break;
    case IPB_CMD_START_HOMING:
        p = put_u16(p, (uint16_t)c->duty);
        break;
    default: /* CLEAR_LATCH and unknown types carry no arguments */
        break;
    }
    return ipb_frame(payload, (size_t)(p - payload), out);
}

/* Payload length (without CRC) of each command type; 0 = unknown type. */
static size_t command_payload_len(uint8_t type)
{
    switch (type) {
    case IPB_CMD_SET_VOLTAGE: return 5;
    case IPB_CMD_BRAKE: return 3;
    case IPB_CMD_CLEAR_LATCH: return 1;
    case IPB_CMD_START_HOMING: return 3;
    default: return 0;
    }
}

int ipb_parse_command(const uint8_t *buf, size_t len, ipb_command_t *c)
{
    size_t plen;
    uint16_t crc;
    if (len < 1 + IPB_CRC_LEN) {
        return 0;
    }
    plen = command_payload_len(buf[0]);
    if (plen == 0 || len != plen + IPB_CRC_LEN) {
        return 0;
    }
    crc = ipb_crc16(0xFFFFu, buf, plen);
    if (buf[plen] != (uint8_t)(crc >> 8) || buf[plen + 1] != (uint8_t)(crc & 0xFFu)) {
        return 0;
    }
    c->type = buf[0];
    c->voltage_mv = 0;
    c->supply_mv = 0;
    c->brake = 0;
    c->duty = 0;
    switch (c->type) {
    case IPB_CMD_SET_VOLTAGE:
        c->voltage_mv = (int16_t)get_u16(buf + 1);
        c->supply_mv = get_u16(buf + 3);
        break;
    case IPB_CMD_BRAKE:
        c->brake = get_u16(buf + 1);
        break;
    case IPB_CMD_START_HOMING:
        c->duty = (int16_t)get_u16(buf + 1);
        break;
    default:
        break;
    }
    return 1;
}

void ipb_rx_init(ipb_rx_t *rx)
{
    rx->len = 0;
    rx->overflow = 0;
    rx->bad = 0;
}

int ipb_rx_feed(ipb_rx_t *rx, uint8_t byte, ipb_command_t *c)
{
    uint8_t decoded[IPB_CMD_MAX_WIRE_LEN];
    int n, ok;
    if (byte != 0) {
        if (rx->len < sizeof rx->buf) {
            rx->buf[rx->len++] = byte;
        } else {
            rx->overflow = 1;
        }
        return 0;
    }
    /* Delimiter: judge the frame collected since the last one. */
    if (rx->len == 0 && !rx->overflow) {
        return 0; /* an empty frame (back-to-back delimiters) is padding */
    }
    ok = 0;
    if (!rx->overflow) {
        n = ipb_cobs_decode(rx->buf, rx->len, decoded);
        ok = n > 0 && ipb_parse_command(decoded, (size_t)n, c);
    }
    if (!ok) {
        rx->bad++;
    }
    rx->len = 0;
    rx->overflow = 0;
    return ok;
}
