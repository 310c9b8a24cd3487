/* The adapter of the pursuit path follower FMUs (pursuit_fmu.c: every model_* function of
 * model.h), shared by PurePursuit and RegulatedPurePursuit; each model's model.c gives its law
 * through these three functions, its config.h the LawParams struct. */
#ifndef PURSUIT_FMU_H
#define PURSUIT_FMU_H

#include "model.h"

/* PURSUIT_OK or the code of the first invalid parameter (pursuit_error_string names it). */
FMU_INTERNAL int law_check(const LawParams *params);
/* One step of the law, h seconds after the previous one. */
FMU_INTERNAL void law_step(const PursuitPath *path, const LawParams *params, PursuitState *state, double x, double y,
                           double theta, double h, PursuitOutput *out);
/* 1 when the law may report reason 2 (rotating in place, v = 0) with these parameters. */
FMU_INTERNAL int law_turns_in_place(const LawParams *params);

#endif /* PURSUIT_FMU_H */
