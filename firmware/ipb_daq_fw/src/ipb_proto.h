/*
 * ipb_proto.h - the serial protocol between the Mega 2560 DAQ firmware and
 * the host (ipb_daq.protocol is the Python twin; firmware/PROTOCOL.md is the
 * prose specification).
 *
 * Every message on the wire is  COBS(payload || crc16_be(payload)) || 0x00 .
 *  - COBS: consistent overhead byte stuffing (Cheshire & Baker 1999), so 0x00
 *    only ever appears as the frame delimiter and a receiver resynchronises
 *    at the next 0x00 after any corruption.
 *  - CRC: CRC-16/CCITT-FALSE (poly 0x1021, init 0xFFFF, not reflected, no
 *    final xor; check("123456789") = 0x29B1), over the payload, appended
 *    high byte first.  Python's binascii.crc_hqx(data, 0xFFFF) is the same.
 *  - Multi-byte fields little-endian.  payload[0] is the message type.
 */
#ifndef IPB_PROTO_H
#define IPB_PROTO_H

#include <stddef.h>
#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

#define IPB_PROTO_VERSION 1u

/* ---- message types ---- */
#define IPB_MSG_TELEMETRY     0xA1u /* firmware -> host, one per sample   */
#define IPB_CMD_SET_VOLTAGE   0x01u /* i16 voltage [mV], u16 supply [mV]  */
#define IPB_CMD_BRAKE         0x02u /* u16 brake duty 0..400              */
#define IPB_CMD_CLEAR_LATCH   0x03u /* no arguments                       */
#define IPB_CMD_START_HOMING  0x04u /* i16 duty -400..400, sign = way     */

/* ---- telemetry flag bits ---- */
#define IPB_FLAG_LIMIT_LEFT    (1u << 0) /* left switch pressed now          */
#define IPB_FLAG_LIMIT_RIGHT   (1u << 1) /* right switch pressed now         */
#define IPB_FLAG_LATCH_LEFT    (1u << 2) /* left latch set (braked)          */
#define IPB_FLAG_LATCH_RIGHT   (1u << 3) /* right latch set (braked)         */
#define IPB_FLAG_DRIVER_FAULT  (1u << 4) /* VNH5019 EN/DIAG pulled low       */
#define IPB_FLAG_WATCHDOG      (1u << 5) /* no valid command for 50 ms       */
#define IPB_FLAG_BRAKING       (1u << 6) /* output is braking (any reason)   */
#define IPB_FLAG_HOMING        (1u << 7) /* homing helper running            */
#define IPB_FLAG_HOMING_DONE   (1u << 8) /* homing reached its switch        */

/* ---- sizes [bytes] ---- */
#define IPB_TELEMETRY_PAYLOAD_LEN 29u
#define IPB_CRC_LEN 2u
/* COBS adds one byte per started 254-byte block, plus the 0x00 delimiter. */
#define IPB_WIRE_LEN(payload_len) ((payload_len) + IPB_CRC_LEN + 1u + ((payload_len) + IPB_CRC_LEN) / 254u + 1u)
#define IPB_TELEMETRY_WIRE_LEN IPB_WIRE_LEN(IPB_TELEMETRY_PAYLOAD_LEN)
#define IPB_CMD_MAX_PAYLOAD_LEN 5u
#define IPB_CMD_MAX_WIRE_LEN IPB_WIRE_LEN(IPB_CMD_MAX_PAYLOAD_LEN)

/** One telemetry sample, taken atomically. */
typedef struct {
    uint16_t seq;          /**< sample number, wraps at 2^16 */
    uint32_t t_us;         /**< micros() at the sample [us], wraps at 2^32 */
    int32_t count_cart;    /**< cart (free pulley) encoder, x4 [counts] */
    int32_t count_pend;    /**< pendulum encoder, x4 [counts] */
    int32_t limit_count;   /**< count_cart captured at the last latch [counts] */
    int16_t duty;          /**< applied VNH5019 duty -400..400 (0 when braking) */
    uint16_t flags;        /**< IPB_FLAG_* bits */
    uint16_t err_cart;     /**< illegal cart transitions, wraps */
    uint16_t err_pend;     /**< illegal pendulum transitions, wraps */
    uint16_t rx_bad;       /**< rejected command frames, wraps */
} ipb_telemetry_t;

/** A decoded command. */
typedef struct {
    uint8_t type;          /**< IPB_CMD_* */
    int16_t voltage_mv;    /**< SET_VOLTAGE: armature voltage [mV] */
    uint16_t supply_mv;    /**< SET_VOLTAGE: driver supply voltage [mV] */
    uint16_t brake;        /**< BRAKE: brake duty 0..400 */
    int16_t duty;          /**< START_HOMING: duty -400..400 */
} ipb_command_t;

/** CRC-16/CCITT-FALSE of `len` bytes, continuing from `crc` (start 0xFFFF). */
uint16_t ipb_crc16(uint16_t crc, const uint8_t *data, size_t len);

/**
 * COBS-encode `len` bytes into `out` (room for len + len/254 + 1 bytes);
 * returns the encoded length (no delimiter written).
 */
size_t ipb_cobs_encode(const uint8_t *in, size_t len, uint8_t *out);

/**
 * COBS-decode `len` bytes (no delimiter) into `out` (room for len bytes).
 * Returns the decoded length, or -1 if a code byte runs past the end or a
 * 0x00 is found inside (the frame is truncated or corrupt).
 */
int ipb_cobs_decode(const uint8_t *in, size_t len, uint8_t *out);

/** Frame `payload` as payload||crc, COBS, 0x00 into `out`; returns wire length. */
size_t ipb_frame(const uint8_t *payload, size_t len, uint8_t *out);

/** Serialise a telemetry sample to a complete wire frame (IPB_TELEMETRY_WIRE_LEN bytes). */
size_t ipb_pack_telemetry(const ipb_telemetry_t *t, uint8_t *out);

/** Command frame builders (host side and tests); return the wire length. */
size_t ipb_pack_command(const ipb_command_t *c, uint8_t *out);

/**
 * Parse one decoded frame (payload||crc, already un-COBSed).  Returns 1 and
 * fills `c` when the CRC, type and length are right, else 0.
 */
int ipb_parse_command(const uint8_t *buf, size_t len, ipb_command_t *c);

/** Receiver of the command stream, fed one byte at a time. */
typedef struct {
    uint8_t buf[IPB_CMD_MAX_WIRE_LEN];
    uint8_t len;
    uint8_t overflow;      /**< discarding until the next delimiter */
    uint16_t bad;          /**< rejected frames (CRC, length, type, overflow) */
} ipb_rx_t;

void ipb_rx_init(ipb_rx_t *rx);

/**
 * Feed one received byte.  Returns 1 and fills `c` when it completed a valid
 * command, else 0.  Never reads or writes out of bounds on any input.
 */
int ipb_rx_feed(ipb_rx_t *rx, uint8_t byte, ipb_command_t *c);

#ifdef __cplusplus
}
#endif

#endif /* IPB_PROTO_H */
