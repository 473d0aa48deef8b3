/* What the face layer needs of an idle motion generator (idle.c) to mix its values. */
#ifndef FM_IDLE_H
#define FM_IDLE_H

#include "facemuscle/facemuscle.h"

/* The rig whose action units the generator's values are over (fm_idle_create's rig). */
const fm_rig *fm__idle_rig(const fm_idle *idle);

/* 1 when the generator drives action unit `unit` with its blinks (AU45, or AU45L and AU45R on
 * a rig without AU45; none under FM_IDLE_NO_BLINKS): a lid closer, which the face mixes with
 * the caller's value by maximum instead of by sum. 0 for every other unit, an index out of
 * range or a NULL idle. */
int fm__idle_is_blink_unit(const fm_idle *idle, uint32_t unit);

#endif
