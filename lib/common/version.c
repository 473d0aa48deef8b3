#include "facemuscle/facemuscle.h"

uint32_t fm_version_number(void) { return FM_VERSION_NUMBER; }

const char *fm_version_string(void) { return FM_VERSION_STRING; }
