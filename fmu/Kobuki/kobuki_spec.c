/* The Kobuki's model edits (kobuki_spec.h): harness/plants/kobuki_model.py's edit_spec in C. */
#include <stdio.h>
#include <string.h>
#include "kobuki_spec.h"

#define IDEAL_KV 2.0
#define IDEAL_WHEEL_FRICTION 10.0
#define WHEEL_AXLE_Z 0.025

static const char *const wheel_motors[2] = {"wheel_left_motor", "wheel_right_motor"};
static const char *const wheel_geoms[2] = {"wheel_left_collision", "wheel_right_collision"};
static const char *const caster_geoms[2] = {"caster_front", "caster_back"};

static mjsGeom *geom(mjSpec *spec, const char *name, char *error, size_t size) {
    mjsElement *e = mjs_findElement(spec, mjOBJ_GEOM, name);
    mjsGeom *g = e ? mjs_asGeom(e) : NULL;
    if (!g) snprintf(error, size, "the model has no geom %s", name);
    return g;
}

static mjsActuator *actuator(mjSpec *spec, const char *name, char *error, size_t size) {
    mjsElement *e = mjs_findElement(spec, mjOBJ_ACTUATOR, name);
    mjsActuator *a = e ? mjs_asActuator(e) : NULL;
    if (!a) snprintf(error, size, "the model has no actuator %s", name);
    return a;
}

static mjsBody *body(mjSpec *spec, const char *name, char *error, size_t size) {
    mjsBody *b = mjs_findBody(spec, name);
    if (!b) snprintf(error, size, "the model has no body %s", name);
    return b;
}

/* Applies `o` to `spec`; 1, or 0 with the reason in error. */
static int edit_spec(mjSpec *spec, const KobukiModelOptions *o, char *error, size_t size) {
    int i;
    if (o->ideal) {
        for (i = 0; i < 2; i++) {
            mjsActuator *a = actuator(spec, wheel_motors[i], error, size);
            const char *why;
            if (!a) return 0;
            why = mjs_setToVelocity(a, IDEAL_KV);
            if (why && *why) {
                snprintf(error, size, "%s: %s", wheel_motors[i], why);
                return 0;
            }
            a->ctrllimited = mjLIMITED_FALSE;
            a->forcelimited = mjLIMITED_FALSE;
        }
        for (i = 0; i < 2; i++) {
            mjsGeom *g = geom(spec, wheel_geoms[i], error, size);
            if (!g) return 0;
            g->friction[0] = IDEAL_WHEEL_FRICTION;
        }
        for (i = 0; i < 2; i++) {
            mjsGeom *g = geom(spec, caster_geoms[i], error, size);
            if (!g) return 0;
            g->condim = 1; /* frictionless, as in the Gazebo model */
        }
    }
    if (o->friction > 0.0) {
        for (i = 0; i < 2; i++) {
            mjsGeom *g = geom(spec, wheel_geoms[i], error, size);
            if (!g) return 0;
            g->friction[0] = o->friction;
        }
    }
    if (o->payload > 0.0) {
        /* A box of the payload's mass on the top plate, 0.2 x 0.2 x 0.05 m, centred on the axle. */
        mjsBody *base = body(spec, "base", error, size), *load;
        mjsGeom *box;
        if (!base) return 0;
        load = mjs_addBody(base, NULL);
        if (!load || mjs_setName(load->element, "payload") != 0) {
            snprintf(error, size, "cannot add the payload body");
            return 0;
        }
        load->pos[0] = 0.0;
        load->pos[1] = 0.0;
        load->pos[2] = 0.1206 + 0.025;
        box = mjs_addGeom(load, NULL);
        if (!box || mjs_setName(box->element, "payload_box") != 0) {
            snprintf(error, size, "cannot add the payload geom");
            return 0;
        }
        box->type = mjGEOM_BOX;
        box->size[0] = 0.1;
        box->size[1] = 0.1;
        box->size[2] = 0.025;
        box->mass = o->payload;
        box->rgba[0] = 0.55f;
        box->rgba[1] = 0.42f;
        box->rgba[2] = 0.25f;
        box->rgba[3] = 1.0f;
        box->group = 1;
    }
    if (o->wheel_radius_left != KOBUKI_WHEEL_RADIUS || o->wheel_radius_right != KOBUKI_WHEEL_RADIUS) {
        static const char *const sides[2] = {"left", "right"};
        const double radii[2] = {o->wheel_radius_left, o->wheel_radius_right};
        for (i = 0; i < 2; i++) {
            char name[64];
            mjsGeom *g;
            mjsBody *b;
            snprintf(name, sizeof name, "wheel_%s_collision", sides[i]);
            if (!(g = geom(spec, name, error, size))) return 0;
            g->size[0] = radii[i];
            snprintf(name, sizeof name, "wheel_%s_tyre_visual", sides[i]);
            if (!(g = geom(spec, name, error, size))) return 0;
            g->size[0] = radii[i];
            snprintf(name, sizeof name, "wheel_%s", sides[i]);
            if (!(b = body(spec, name, error, size))) return 0;
            /* the axle moves with the radius: the base keeps its height, only the distance per turn changes */
            b->pos[2] = WHEEL_AXLE_Z + (radii[i] - KOBUKI_WHEEL_RADIUS);
        }
    }
    if (o->wheel_lag > 0.0) {
        for (i = 0; i < 2; i++) {
            mjsActuator *a = actuator(spec, wheel_motors[i], error, size);
            if (!a) return 0;
            a->dyntype = mjDYN_FILTEREXACT;
            a->dynprm[0] = o->wheel_lag;
            a->actearly = 1;
        }
    }
    return 1;
}

mjModel *kobuki_build_model(const char *path, const KobukiModelOptions *options, char *error, size_t error_size) {
    char parse_error[1000] = "";
    mjSpec *spec = mj_parseXML(path, NULL, parse_error, (int)sizeof parse_error);
    mjModel *model;
    if (!spec) {
        snprintf(error, error_size, "cannot read %s: %s", path, parse_error);
        return NULL;
    }
    if (!edit_spec(spec, options, error, error_size)) {
        mj_deleteSpec(spec);
        return NULL;
    }
    model = mj_compile(spec, NULL);
    if (!model) {
        const char *why = mjs_getError(spec);
        snprintf(error, error_size, "cannot compile %s: %s", path, why && *why ? why : "unknown error");
    }
    mj_deleteSpec(spec);
    return model;
}
