/* sin of a binary angle in the first quadrant, from the generated quarter-wave table
 * (build/gen/c/sin_table_gen.h, float32-rounded sin(2 pi k / HEADING_LSB_PER_TURN)). */
#pragma once
#include <stdint.h>

/** sin(2 pi k / HEADING_LSB_PER_TURN) for 0 <= k <= a quarter turn (k beyond reads as 1). */
float mh_quarter_sin(uint16_t k);
