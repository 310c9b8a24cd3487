/* The MuJoCo Kobuki's field model: see kobuki_field.h. (Stub: the implementation follows.) */
#include "kobuki_field.h"
