/*
 * ipb_daq_fw - encoder DAQ and motor safety firmware for one Arduino Mega 2560.
 *
 * Replaces the thesis's two boards (app. F: DAQ Mega + controller Mega over
 * I2C): this board decodes both encoders, streams a 1 kHz telemetry frame at
 * 1 Mbaud, and drives the VNH5019 from host commands; the controller runs on
 * the PC (ipb_control).  Protocol: ../PROTOCOL.md and src/ipb_proto.h.
 *
 * Pins (encoder pins as in the thesis's DAQ code, app. F.2; the limit
 * switches move to the two remaining external-interrupt pins, since the
 * I2C link they displace is gone):
 *   D18 PD3 INT3  pendulum encoder A      D19 PD2 INT2  pendulum encoder B
 *   D3  PE5 INT5  cart encoder A          D2  PE4 INT4  cart encoder B
 *   D21 PD0 INT0  left (-x) limit switch  D20 PD1 INT1  right (+x) limit switch
 *   D7  PH4       VNH5019 M2INA           D8  PH5       VNH5019 M2INB
 *   D11 PB5 OC1A  VNH5019 M2PWM (20 kHz)  D12 PB6       VNH5019 M2EN/DIAG (low = fault)
 * Limit switches: normally-closed contacts to GND with the internal pull-up,
 * so a pressed switch or a broken wire reads HIGH = pressed (fail safe; the
 * thesis's code also treats HIGH as pressed).
 *
 * Timing: every ISR is one call.  Encoder ISRs are a table lookup (see
 * src/ipb_quad.h).  The 1 kHz sample copies the counts inside one short
 * ATOMIC_BLOCK, so a multi-byte count is never read half-updated.  The safety
 * state is shared with the limit-switch ISR only, so the main loop guards it
 * by masking INT0/INT1 (a switch edge meanwhile stays pending in EIFR and is
 * served on unmask), never by a global cli: encoder edges are never held off
 * for more than the count copy.
 */
#include <Arduino.h>
#include <util/atomic.h>

#include "src/ipb_proto.h"
#include "src/ipb_quad.h"
#include "src/ipb_safety.h"

static const uint32_t SAMPLE_PERIOD_US = 1000;  // 1 kHz telemetry
// 1 Mbaud: UBRR0 = 1 with U2X0, 16 MHz / (8 * (1 + 1)) exactly.
static const uint8_t UBRR_1MBAUD = 1;

static ipb_quad_t g_pend;
static ipb_quad_t g_cart;
static ipb_safety_t g_safety;  // shared with the limit ISR: touch inside ATOMIC_BLOCK
static ipb_rx_t g_rx;
static uint16_t g_rejected;    // valid frames with out-of-range arguments
static uint16_t g_seq;

/* USART0, driven here instead of through Arduino's Serial: its per-byte path
 * (write() plus the UDRE ISR) measured about 14 us per byte in simavr, 47 %
 * of the CPU at 33 kB/s; these one-line ISRs cost about 2-3 us per byte. */
static uint8_t g_tx[IPB_TELEMETRY_WIRE_LEN];
static volatile uint8_t g_tx_len;
static volatile uint8_t g_tx_pos;
static volatile uint8_t g_rx_ring[64];          // power of two
static volatile uint8_t g_rx_head;              // written by the RX ISR only
static uint8_t g_rx_tail;                       // read by the main loop only
static volatile uint16_t g_rx_dropped;          // ring full: the frame will fail its CRC
static uint16_t g_tx_skipped;                   // previous frame still going out
static uint32_t g_next_sample_us;

/* Channel state (B << 1) | A of each encoder, one port read each. */
static inline uint8_t pend_state(void)
{
    uint8_t p = PIND;                           // A = PD3, B = PD2
    return (uint8_t)(((p >> 3) & 1u) | ((p >> 1) & 2u));
}

static inline uint8_t cart_state(void)
{
    uint8_t p = PINE;                           // A = PE5, B = PE4
    return (uint8_t)(((p >> 5) & 1u) | ((p >> 3) & 2u));
}

/* IPB_LIMIT_LEFT = PD0, IPB_LIMIT_RIGHT = PD1; HIGH = pressed. */
static inline uint8_t limit_pins(void)
{
    return (uint8_t)(PIND & 3u);
}

static inline uint8_t driver_fault(void)
{
    return (PINB & (1u << PB6)) ? 0u : 1u;
}

/* Drive the VNH5019: brake = both low-side on with PWM = brake duty. */
static void apply_output(ipb_output_t o)
{
    PORTH &= (uint8_t)~((1u << PH4) | (1u << PH5));
    if (o.brake > 0 || o.duty == 0) {
        OCR1A = o.brake;
    } else if (o.duty > 0) {
        OCR1A = (uint16_t)o.duty;
        PORTH |= (1u << PH4);
    } else {
        OCR1A = (uint16_t)(-o.duty);
        PORTH |= (1u << PH5);
    }
}

/* Hold the limit ISR off while the main loop touches g_safety. */
static inline void safety_lock(void) { EIMSK &= (uint8_t)~((1u << INT0) | (1u << INT1)); }

static inline int32_t cart_count(void)
{
    int32_t c = 0;
    ATOMIC_BLOCK(ATOMIC_RESTORESTATE) { c = g_cart.count; }
    return c;
}

/* Called from the limit ISR (interrupts off): latch and brake at once. */
static inline void on_limit_edge(void)
{
    ipb_safety_limits(&g_safety, limit_pins(), g_cart.count);
    apply_output(ipb_safety_output(&g_safety));
}

static inline void uart_tx_next(void)
{
    UDR0 = g_tx[g_tx_pos++];
    if (g_tx_pos >= g_tx_len) {
        UCSR0B &= (uint8_t)~(1u << UDRIE0);
    }
}

static inline void uart_rx_push(void)
{
    uint8_t b = UDR0;
    uint8_t next = (uint8_t)((g_rx_head + 1u) & 63u);
    if (next != g_rx_tail) {
        g_rx_ring[g_rx_head] = b;
        g_rx_head = next;
    } else {
        g_rx_dropped++;
    }
}

static void uart_init(void)
{
    UBRR0 = UBRR_1MBAUD;
    UCSR0A = (1u << U2X0);
    UCSR0C = (1u << UCSZ01) | (1u << UCSZ00);   // 8N1
    UCSR0B = (1u << RXEN0) | (1u << TXEN0) | (1u << RXCIE0);
}

static inline uint8_t uart_tx_busy(void)
{
    return (UCSR0B & (1u << UDRIE0)) != 0;
}

/* Start sending `n` bytes (n <= sizeof g_tx); the UDRE ISR does the rest. */
static void uart_send(const uint8_t *p, uint8_t n)
{
    uint8_t i;
    for (i = 0; i < n; i++) {
        g_tx[i] = p[i];
    }
    g_tx_pos = 0;
    g_tx_len = n;
    UCSR0B |= (1u << UDRIE0);
}

ISR(USART0_UDRE_vect) { uart_tx_next(); }
ISR(USART0_RX_vect) { uart_rx_push(); }
/* Unmask the limit ISR.  A switch edge while masked left its flag in EIFR;
 * serve it here with interrupts off, so the brake does not wait for the ISR
 * to be taken after the unmask (simavr does not model that at all). */
static void safety_unlock(void)
{
    uint8_t sreg = SREG;
    cli();
    EIMSK |= (uint8_t)((1u << INT0) | (1u << INT1));
    if (EIFR & ((1u << INTF0) | (1u << INTF1))) {
        EIFR = (uint8_t)((1u << INTF0) | (1u << INTF1));  // write 1 to clear
        on_limit_edge();
    }
    SREG = sreg;
}

ISR(INT3_vect) { ipb_quad_update(&g_pend, pend_state()); }
ISR(INT2_vect, ISR_ALIASOF(INT3_vect));
ISR(INT5_vect) { ipb_quad_update(&g_cart, cart_state()); }
ISR(INT4_vect, ISR_ALIASOF(INT5_vect));
ISR(INT0_vect) { on_limit_edge(); }
ISR(INT1_vect, ISR_ALIASOF(INT0_vect));

static void setup_pwm(void)
{
    // Timer1 phase- and frequency-correct PWM, TOP = ICR1 = 400, no prescaler:
    // 16 MHz / (2 * 400) = 20 kHz, and duty counts are the Pololu library's +-400.
    TCCR1A = (1u << COM1A1);
    TCCR1B = (1u << WGM13) | (1u << CS10);
    ICR1 = IPB_DUTY_MAX;
    OCR1A = IPB_DUTY_MAX;
    DDRB |= (1u << PB5);
}

void setup()
{
    DDRH |= (1u << PH4) | (1u << PH5);
    PORTH &= (uint8_t)~((1u << PH4) | (1u << PH5));
    setup_pwm();
    pinMode(12, INPUT_PULLUP);                  // EN/DIAG (the shield pulls it up too)
    pinMode(18, INPUT_PULLUP);
    pinMode(19, INPUT_PULLUP);
    pinMode(2, INPUT_PULLUP);
    pinMode(3, INPUT_PULLUP);
    pinMode(20, INPUT_PULLUP);
    pinMode(21, INPUT_PULLUP);

    ipb_safety_init(&g_safety, micros());       // starts braked (watchdog tripped)
    ipb_rx_init(&g_rx);
    ipb_quad_init(&g_pend, pend_state());
    ipb_quad_init(&g_cart, cart_state());
    apply_output(ipb_safety_output(&g_safety));

    // Any logical change on INT0..INT5 (ISCn1:0 = 01).
    EICRA = (1u << ISC00) | (1u << ISC10) | (1u << ISC20) | (1u << ISC30);
    EICRB = (1u << ISC40) | (1u << ISC50);
    EIFR = 0x3Fu;
    EIMSK = 0x3Fu;

    uart_init();
    static const uint8_t delimiter = 0;
    uart_send(&delimiter, 1);                   // the host syncs at once
    g_next_sample_us = micros() + SAMPLE_PERIOD_US;
}

static void handle_commands(void)
{
    ipb_command_t cmd;
    while (g_rx_tail != g_rx_head) {
        uint8_t b = g_rx_ring[g_rx_tail];
        g_rx_tail = (uint8_t)((g_rx_tail + 1u) & 63u);
        if (!ipb_rx_feed(&g_rx, b, &cmd)) {
            continue;
        }
        safety_lock();
        if (!ipb_safety_command(&g_safety, &cmd, micros(), cart_count())) {
            g_rejected++;
        }
        apply_output(ipb_safety_output(&g_safety));
        safety_unlock();
    }
}

static void send_sample(void)
{
    ipb_telemetry_t t;
    uint8_t wire[IPB_TELEMETRY_WIRE_LEN];
    size_t n;
    ipb_output_t out;
    ATOMIC_BLOCK(ATOMIC_RESTORESTATE) {          // the sample: counts and time together
        t.t_us = micros();
        t.count_cart = g_cart.count;
        t.count_pend = g_pend.count;
        t.err_cart = g_cart.errors;
        t.err_pend = g_pend.errors;
    }
    // The limit ISR is held off only for the update itself; a switch edge in
    // that window sets its EIFR flag and the ISR runs at the unmask.  The
    // switches are read last, so the window after the read is a few microseconds.
    ipb_safety_t snap;
    safety_lock();
    ipb_safety_tick(&g_safety, t.t_us, driver_fault());
    // Poll the switches too: an edge shorter than the ISR latency is caught here.
    ipb_safety_limits(&g_safety, limit_pins(), t.count_cart);
    out = ipb_safety_output(&g_safety);
    apply_output(out);
    snap = g_safety;
    safety_unlock();
    t.limit_count = snap.limit_count;
    t.duty = out.duty;
    t.flags = ipb_safety_flags(&snap);
    t.seq = g_seq++;
    t.rx_bad = (uint16_t)(g_rx.bad + g_rejected + g_rx_dropped);
    n = ipb_pack_telemetry(&t, wire);
    // The previous frame needs 330 us of line time; under heavy encoder-ISR load
    // it may still be going out.  Wait for it (bounded) rather than drop this one.
    uint32_t start = micros();
    while (uart_tx_busy()) {
        if ((uint32_t)(micros() - start) > SAMPLE_PERIOD_US) {
            g_tx_skipped++;                     // the host sees a sequence gap
            return;
        }
    }
    uart_send(wire, (uint8_t)n);
}

void loop()
{
    handle_commands();
    uint32_t now = micros();
    if ((int32_t)(now - g_next_sample_us) >= 0) {
        g_next_sample_us += SAMPLE_PERIOD_US;
        // Slots the loop could not serve are skipped in `seq`, so the host counts them lost.
        while ((int32_t)(now - g_next_sample_us) >= 0) {
            g_next_sample_us += SAMPLE_PERIOD_US;
            g_seq++;
        }
        send_sample();
    }
}
