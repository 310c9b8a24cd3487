/* PurePursuit's law for the shared adapter pursuit_fmu.c: pp_step of pursuit_core.c. */
#include "model.h"
#include "pursuit_fmu.h"

int law_check(const LawParams *params) { return pp_params_check(params); }

void law_step(const PursuitPath *path, const LawParams *params, PursuitState *state, double x, double y, double theta,
              double h, PursuitOutput *out) {
    (void)h; /* pure pursuit remembers no command: the step's length does not matter */
    pp_step(path, params, state, x, y, theta, out);
}

int law_turns_in_place(const LawParams *params) {
    (void)params;
    return 0;
}
