/*
 * ipb_safety.h - what the motor output may do: command watchdog, limit
 * switch latch, homing helper and the voltage -> VNH5019 duty mapping.
 *
 * Plain C with no I/O: the sketch feeds it pin levels, commands and the
 * clock and applies the returned output; the host tests and the Python
 * emulator (ipb_daq.emulator) exercise the same rules.
 *
 * Rules
 *  - Watchdog: no valid command for IPB_WATCHDOG_US -> brake (full), flag
 *    set; the next valid command lifts it.  The firmware starts tripped.
 *  - Limit switch: a switch latches when it becomes pressed, unless the
 *    requested duty points away from it (contact bounce while driving off
 *    must not stop the cart again), and whenever it is pressed while the
 *    request drives into it.  A set latch brakes (full) at once - the switch
 *    ISR applies the output - until CLEAR_LATCH.  After CLEAR_LATCH on a
 *    still-pressed switch the cart may stand or leave; a request into the
 *    switch latches it again.  This is the thesis's sec. 4.3.5 behaviour
 *    (brake on contact) made sticky.  A homing routine therefore brakes at a
 *    switch, stops requesting motion into it, sends CLEAR_LATCH and drives
 *    away.
 *  - Homing helper: START_HOMING(duty) drives at `duty` until the switch in
 *    that direction latches; then HOMING_DONE is set and `limit_count` holds
 *    the cart count captured in the switch ISR.  The watchdog still applies
 *    (repeat START_HOMING to keep it fed); SET_VOLTAGE or BRAKE ends homing.
 *  - Driver fault (VNH5019 EN/DIAG low): reported and the output braked.
 *  - Sign: positive duty drives +x (towards the right switch).
 */
#ifndef IPB_SAFETY_H
#define IPB_SAFETY_H

#include <stdint.h>

#include "ipb_proto.h"

#ifdef __cplusplus
extern "C" {
#endif

#define IPB_WATCHDOG_US 50000ul  /**< command watchdog timeout [us] */
#define IPB_DUTY_MAX 400         /**< VNH5019 full scale (Pololu library units) */

#define IPB_LIMIT_LEFT 1u        /**< pressed/latch bit of the -x switch */
#define IPB_LIMIT_RIGHT 2u       /**< pressed/latch bit of the +x switch */

#define IPB_MODE_DRIVE 0u
#define IPB_MODE_BRAKE 1u
#define IPB_MODE_HOMING 2u

typedef struct {
    uint8_t mode;            /**< IPB_MODE_* requested by the host */
    int16_t duty_req;        /**< requested duty (DRIVE, HOMING) */
    uint16_t brake_req;      /**< requested brake duty (BRAKE) */
    uint8_t pressed;         /**< IPB_LIMIT_* bits pressed now */
    uint8_t latch;           /**< IPB_LIMIT_* bits latched */
    uint8_t watchdog;        /**< 1 while tripped */
    uint8_t fault;           /**< 1 while the driver reports a fault */
    uint8_t homing_done;     /**< 1 after homing reached its switch */
    uint32_t last_cmd_us;    /**< micros() of the last valid command */
    int32_t limit_count;     /**< cart count at the last latch event */
} ipb_safety_t;

/** Output to the driver: brake > 0 means INA = INB = 0 with PWM = brake. */
typedef struct {
    int16_t duty;            /**< -400..400, 0 when braking */
    uint16_t brake;          /**< 0..400 */
} ipb_output_t;

void ipb_safety_init(ipb_safety_t *s, uint32_t now_us);

/**
 * Duty for `voltage_mv` on a `supply_mv` supply, rounded half away from
 * zero and clamped to +-400.  Returns 0 for a zero supply.
 */
int16_t ipb_voltage_to_duty(int16_t voltage_mv, uint16_t supply_mv);

/**
 * Apply a valid command at `now_us`; `count_cart` is the cart count now (a
 * cleared latch on a pressed switch re-latches at once and captures it).  Returns 0 if its argument is out of
 * range (zero supply, brake > 400, homing duty 0 or > 400): such a command
 * is ignored and does not feed the watchdog.
 */
int ipb_safety_command(ipb_safety_t *s, const ipb_command_t *c, uint32_t now_us,
                       int32_t count_cart);

/** New switch levels (IPB_LIMIT_* bits) with the cart count at that moment. */
void ipb_safety_limits(ipb_safety_t *s, uint8_t pressed, int32_t count_cart);

/** Periodic update: watchdog and driver fault (1 = EN/DIAG low). */
void ipb_safety_tick(ipb_safety_t *s, uint32_t now_us, uint8_t driver_fault);

/** The output the rules allow now. */
ipb_output_t ipb_safety_output(const ipb_safety_t *s);

/** IPB_FLAG_* bits describing the state. */
uint16_t ipb_safety_flags(const ipb_safety_t *s);

#ifdef __cplusplus
}
#endif

#endif /* IPB_SAFETY_H */
