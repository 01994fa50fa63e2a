/* ipb_quad.c - the quadrature transition table (see ipb_quad.h). */
#include "ipb_quad.h"

#define X IPB_QUAD_ILLEGAL

const int8_t IPB_QUAD_TABLE[16] = {
    /* old 00 -> new 00 01 10 11 */  0, +1, -1,  X,
    /* old 01 -> new 00 01 10 11 */ -1,  0,  X, +1,
    /* old 10 -> new 00 01 10 11 */ +1,  X,  0, -1,
    /* old 11 -> new 00 01 10 11 */  X, -1, +1,  0,
};

#undef X

void ipb_quad_init(ipb_quad_t *q, uint8_t state)
{
    q->count = 0;
    q->errors = 0;
    q->state = (uint8_t)(state & 3u);
}

/* Out-of-line copy of ipb_quad_update for callers that cannot inline it
 * (the host tests load this file as a shared library). */
void ipb_quad_step(ipb_quad_t *q, uint8_t new_state)
{
    ipb_quad_update(q, new_state);
}
