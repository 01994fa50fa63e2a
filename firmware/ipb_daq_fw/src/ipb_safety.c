/* ipb_safety.c - watchdog, limit latch, homing, duty mapping (see ipb_safety.h). */
#include "ipb_safety.h"

void ipb_safety_init(ipb_safety_t *s, uint32_t now_us)
{
    s->mode = IPB_MODE_BRAKE;
    s->duty_req = 0;
    s->brake_req = IPB_DUTY_MAX;
    s->pressed = 0;
    s->latch = 0;
    s->watchdog = 1;
    s->fault = 0;
    s->homing_done = 0;
    s->last_cmd_us = now_us;
    s->limit_count = 0;
}

int16_t ipb_voltage_to_duty(int16_t voltage_mv, uint16_t supply_mv)
{
    int32_t num, duty;
    if (supply_mv == 0) {
        return 0;
    }
    num = (int32_t)voltage_mv * IPB_DUTY_MAX;
    /* round half away from zero: (2|n| + d) / 2d */
    duty = (2 * (num < 0 ? -num : num) + (int32_t)supply_mv) / (2 * (int32_t)supply_mv);
    if (duty > IPB_DUTY_MAX) {
        duty = IPB_DUTY_MAX;
    }
    return (int16_t)(num < 0 ? -duty : duty);
}

/* Switch bits the requested motion points away from / towards. */
static int16_t requested_duty(const ipb_safety_t *s)
{
    return (s->mode == IPB_MODE_BRAKE) ? 0 : s->duty_req;
}

static uint8_t away_from(const ipb_safety_t *s)
{
    int16_t d = requested_duty(s);
    return d > 0 ? IPB_LIMIT_LEFT : d < 0 ? IPB_LIMIT_RIGHT : 0u;
}

static uint8_t towards(const ipb_safety_t *s)
{
    int16_t d = requested_duty(s);
    return d > 0 ? IPB_LIMIT_RIGHT : d < 0 ? IPB_LIMIT_LEFT : 0u;
}

/* Latch a switch that was just pressed (unless leaving it: contact bounce),
 * or one that is pressed while the request drives into it. */
static void update_latch(ipb_safety_t *s, uint8_t pressed_before, int32_t count_cart)
{
    uint8_t edge = (uint8_t)(s->pressed & (uint8_t)~pressed_before);
    uint8_t want = (uint8_t)((edge & (uint8_t)~away_from(s)) | (s->pressed & towards(s)));
    uint8_t newly = (uint8_t)(want & (uint8_t)~s->latch);
    if (newly == 0) {
        return;
    }
    s->latch |= newly;
    s->limit_count = count_cart;
    if (s->mode == IPB_MODE_HOMING) {
        uint8_t target = s->duty_req > 0 ? IPB_LIMIT_RIGHT : IPB_LIMIT_LEFT;
        if (newly & target) {
            s->homing_done = 1;
            s->mode = IPB_MODE_BRAKE;
            s->brake_req = IPB_DUTY_MAX;
        }
    }
}

int ipb_safety_command(ipb_safety_t *s, const ipb_command_t *c, uint32_t now_us,
                       int32_t count_cart)
{
    int16_t mag;
    switch (c->type) {
    case IPB_CMD_SET_VOLTAGE:
        if (c->supply_mv == 0) {
            return 0;
        }
        s->mode = IPB_MODE_DRIVE;
        s->duty_req = ipb_voltage_to_duty(c->voltage_mv, c->supply_mv);
        break;
    case IPB_CMD_BRAKE:
        if (c->brake > IPB_DUTY_MAX) {
            return 0;
        }
        s->mode = IPB_MODE_BRAKE;
        s->brake_req = c->brake;
        break;
    case IPB_CMD_CLEAR_LATCH:
        s->latch = 0;
        break;
    case IPB_CMD_START_HOMING:
        mag = c->duty < 0 ? (int16_t)-c->duty : c->duty;
        if (mag == 0 || mag > IPB_DUTY_MAX) {
            return 0;
        }
        if (s->mode != IPB_MODE_HOMING || s->duty_req != c->duty) {
            s->homing_done = 0;
        }
        s->mode = IPB_MODE_HOMING;
        s->duty_req = c->duty;
        break;
    default:
        return 0;
    }
    s->last_cmd_us = now_us;
    s->watchdog = 0;
    /* A request into a still-pressed switch latches it again at once. */
    update_latch(s, s->pressed, count_cart);
    return 1;
}

void ipb_safety_limits(ipb_safety_t *s, uint8_t pressed, int32_t count_cart)
{
    uint8_t before = s->pressed;
    s->pressed = (uint8_t)(pressed & (IPB_LIMIT_LEFT | IPB_LIMIT_RIGHT));
    update_latch(s, before, count_cart);
}

void ipb_safety_tick(ipb_safety_t *s, uint32_t now_us, uint8_t driver_fault)
{
    /* unsigned difference is right across the 2^32 us wrap of micros() */
    if ((uint32_t)(now_us - s->last_cmd_us) > IPB_WATCHDOG_US) {
        s->watchdog = 1;
    }
    s->fault = driver_fault ? 1u : 0u;
}

ipb_output_t ipb_safety_output(const ipb_safety_t *s)
{
    ipb_output_t out;
    out.duty = 0;
    out.brake = IPB_DUTY_MAX;
    if (s->latch || s->watchdog || s->fault) {
        return out;
    }
    if (s->mode == IPB_MODE_BRAKE) {
        out.brake = s->brake_req;
        return out;
    }
    out.duty = s->duty_req;
    out.brake = 0;
    return out;
}

uint16_t ipb_safety_flags(const ipb_safety_t *s)
{
    uint16_t f = 0;
    ipb_output_t out = ipb_safety_output(s);
    if (s->pressed & IPB_LIMIT_LEFT) f |= IPB_FLAG_LIMIT_LEFT;
    if (s->pressed & IPB_LIMIT_RIGHT) f |= IPB_FLAG_LIMIT_RIGHT;
    if (s->latch & IPB_LIMIT_LEFT) f |= IPB_FLAG_LATCH_LEFT;
    if (s->latch & IPB_LIMIT_RIGHT) f |= IPB_FLAG_LATCH_RIGHT;
    if (s->fault) f |= IPB_FLAG_DRIVER_FAULT;
    if (s->watchdog) f |= IPB_FLAG_WATCHDOG;
    if (out.brake > 0) f |= IPB_FLAG_BRAKING;
    if (s->mode == IPB_MODE_HOMING) f |= IPB_FLAG_HOMING;
    if (s->homing_done) f |= IPB_FLAG_HOMING_DONE;
    return f;
}
