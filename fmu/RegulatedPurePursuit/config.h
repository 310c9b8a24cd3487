/* RegulatedPurePursuit: Nav2's Regulated Pure Pursuit with rotate-to-heading as a path follower FMU of the controller contract.
 *
 * The value references (enum ValueReference) are in variables.h and the RppParams fields' code in
 * parameters.h, generated from the variable table of harness/fmu/model.py into the FMU's
 * sources/ by harness/fmu/build.py. The adapter shared with the other pursuit FMU is
 * pursuit_fmu.c; this model's law is named in model.c.
 */
#ifndef CONFIG_H
#define CONFIG_H

#include "pursuit_core.h"
#include "variables.h"

#define MODEL_IDENTIFIER RegulatedPurePursuit
#define MODEL_IDENTIFIER_STRING "RegulatedPurePursuit"
#define INSTANTIATION_TOKEN "{e649d9f8-60e1-4070-8e3f-a6f7f5b62e34}"

#define WP_MAX PURSUIT_MAX_WAYPOINTS

/* The law's parameters: a struct of pursuit_core.h. */
typedef RppParams LawParams;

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
