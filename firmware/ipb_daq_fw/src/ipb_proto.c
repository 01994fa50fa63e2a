/* ipb_proto.c - COBS framing, CRC-16/CCITT-FALSE, telemetry and commands. */
#include "ipb_proto.h"

uint16_t ipb_crc16(uint16_t crc, const uint8_t *data, size_t len)
{
    /* Bitwise, MSB first: 8 shifts per byte is ~2.5 us per byte on the
     * 16 MHz Mega, 80 us per telemetry frame - well inside the 1 ms period,
     * and it saves the 512-byte table. */
    size_t i;
    for (i = 0; i < len; i++) {
        uint8_t bit;
        crc ^= (uint16_t)((uint16_t)data[i] << 8);
        for (bit = 0; bit < 8; bit++) {
            crc = (crc & 0x8000u) ? (uint16_t)((crc << 1) ^ 0x1021u) : (uint16_t)(crc << 1);
        }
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
