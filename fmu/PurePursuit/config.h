/* PurePursuit: pure pursuit (Coulter 1992) as a path follower FMU of the controller contract.
 *
 * The value references (enum ValueReference) are in variables.h and the PpParams fields' code in
 * parameters.h, generated from the variable table of harness/fmu/model.py into the FMU's
 * sources/ by harness/fmu/build.py. The adapter shared with the other pursuit FMU is
 * pursuit_fmu.c; this model's law is named in model.c.
 */
#ifndef CONFIG_H
#define CONFIG_H

#include "pursuit_core.h"
#include "variables.h"

#define MODEL_IDENTIFIER PurePursuit
#define MODEL_IDENTIFIER_STRING "PurePursuit"
#define INSTANTIATION_TOKEN "{4c564d95-5218-4ddd-b0f8-42bf0861b277}"

#define WP_MAX PURSUIT_MAX_WAYPOINTS

/* The law's parameters: a struct of pursuit_core.h. */
typedef PpParams LawParams;

typedef struct {
    double x, y, theta;                 /* inputs */
    LawParams params;
    int n_waypoints;
    double wp_x[WP_MAX], wp_y[WP_MAX];
    PursuitPath path;                   /* built at exitInitializationMode */
    PursuitState state;
    PursuitOutput out;
} ModelData;

#endif /* CONFIG_H */
