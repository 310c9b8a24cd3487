/* TFLController: the supervised TFL path-following controller as an FMU.
 *
 * The value references (enum ValueReference: vr_x, vr_k1, ...) are in variables.h, generated
 * from the variable table of harness/fmu/model.py, the one source of the model description
 * too, into the FMU's sources/ by harness/fmu/build.py (`tfl-harness fmu build`).
 */
#ifndef CONFIG_H
#define CONFIG_H

#include "tfl_core.h"
#include "variables.h"

#define MODEL_IDENTIFIER TFLController
#define MODEL_IDENTIFIER_STRING "TFLController"
#define INSTANTIATION_TOKEN "{612942ad-2f8d-4162-8a7c-14f59cdd3bc9}"

#define WP_MAX TFL_MAX_WAYPOINTS

typedef struct {
    double x, y, theta;                 /* inputs */
    TflParams params;
    int n_waypoints;
    double wp_x[WP_MAX], wp_y[WP_MAX];
    TflPath path;                       /* built at exitInitializationMode */
    TflSupervisor supervisor;
    TflOutput out;
} ModelData;

#endif /* CONFIG_H */
