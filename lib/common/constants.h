/* Numbers every layer uses, spelled once. */
#ifndef FM_CONSTANTS_H
#define FM_CONSTANTS_H

#define FM_PI 3.14159265358979323846
#define FM_PI_F 3.14159265358979323846f

#endif
