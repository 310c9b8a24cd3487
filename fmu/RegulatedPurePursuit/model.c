/* RegulatedPurePursuit's law for the shared adapter pursuit_fmu.c: rpp_step of pursuit_core.c. */
#include "model.h"
#include "pursuit_fmu.h"

int law_check(const LawParams *params) { return rpp_params_check(params); }

void law_step(const PursuitPath *path, const LawParams *params, PursuitState *state, double x, double y, double theta,
              double h, PursuitOutput *out) {
    /* h: the time since the previous step, the rotation's acceleration limit's */
    rpp_step(path, params, state, x, y, theta, h, out);
}

int law_turns_in_place(const LawParams *params) { return params->use_rotate_to_heading; }
