/* The library's ABI version, which every loader compares with the header it was written against. */
#include "uvms_core.h"

int uvms_core_abi(void) { return UVMS_CORE_ABI; }
