/*
 * ipb_quad.h - x4 quadrature decoding by a 16-entry state table.
 *
 * Shared by the Mega 2560 sketch and the host tests (plain C99, no AVR
 * headers).  The channel state of one encoder is s = (B << 1) | A.  The
 * table is indexed by  idx = (old_state << 2) | new_state  and gives the
 * count change of that transition.  This is the layout PaulStoffregen's
 * Encoder library documents (his table lists new bits above old bits; the
 * transitions are the same), except that the four transitions in which both
 * channels changed at once are not guessed as +-2 here: a quadrature signal
 * changes one channel per edge, so such a transition means an edge was lost
 * (noise, or an interrupt that came too late).  They leave the count alone
 * and are counted in `errors` - the thesis's encoder drift (sec. 5.3.1),
 * made visible instead of silently integrated.
 *
 * Positive direction: A leads B, i.e. (A,B) = 00 -> 10 -> 11 -> 01 -> 00,
 * states 0 -> 1 -> 3 -> 2 -> 0.
 *
 *   old new | idx | step        old new | idx | step
 *   BA  BA  |     |             BA  BA  |     |
 *   00  00  |  0  |  0          10  00  |  8  | +1
 *   00  01  |  1  | +1          10  01  |  9  | illegal
 *   00  10  |  2  | -1          10  10  | 10  |  0
 *   00  11  |  3  | illegal     10  11  | 11  | -1
 *   01  00  |  4  | -1          11  00  | 12  | illegal
 *   01  01  |  5  |  0          11  01  | 13  | -1
 *   01  10  |  6  | illegal     11  10  | 14  | +1
 *   01  11  |  7  | +1          11  11  | 15  |  0
 */
#ifndef IPB_QUAD_H
#define IPB_QUAD_H

#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

/** Table value of a transition in which both channels changed. */
#define IPB_QUAD_ILLEGAL ((int8_t)2)

/** Count change per transition, index (old_state << 2) | new_state. */
extern const int8_t IPB_QUAD_TABLE[16];

/** One decoder.  Written only by its pin-change ISR (or the host test). */
typedef struct {
    volatile int32_t count;    /**< x4 counts since power-on [counts] */
    volatile uint16_t errors;  /**< illegal transitions, wraps at 2^16 */
    volatile uint8_t state;    /**< last channel state (B << 1) | A */
} ipb_quad_t;

/** Out-of-line ipb_quad_update (host tests). */
void ipb_quad_step(ipb_quad_t *q, uint8_t new_state);

/** Reset `q` to count 0 with the current channel state `state` (0..3). */
void ipb_quad_init(ipb_quad_t *q, uint8_t state);

/**
 * Apply a newly sampled channel state (0..3).  Inline so that an ISR is
 * one call that compiles to a table load and an add.
 */
static inline void ipb_quad_update(ipb_quad_t *q, uint8_t new_state)
{
    int8_t step = IPB_QUAD_TABLE[(uint8_t)((q->state << 2) | new_state)];
    q->state = new_state;
    if (step == IPB_QUAD_ILLEGAL) {
        q->errors++;
    } else {
        q->count += step;
    }
}

#ifdef __cplusplus
}
#endif

#endif /* IPB_QUAD_H */
