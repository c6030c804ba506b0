/* A PI speed controller with clamping anti-windup as an FMI 2.0 co-simulation unit.
 *
 *   e = w* - w,   u = kp e + I,   T* = min(max(u, lower), limit)
 *   I <- I + (ki h) e   unless u is beyond a limit and e would drive it further
 *
 * (h: the communication step, the rig's control tick). The same law as the rig's `pi` speed
 * controller (ev_controllers.speed.SpeedPi), written independently in C against the standard
 * FMI 2.0 headers, so a test can compare the two. `fail_at_s` >= 0 makes fmi2DoStep fail from
 * that time on (a test of how the rig reports a failing FMU). */
#include <stdlib.h>
#include <string.h>

#include "fmi2Functions.h"

enum { VR_REF, VR_W, VR_TORQUE, VR_KP, VR_KI, VR_LIMIT, VR_LOWER, VR_FAIL_AT, N_VR };

typedef struct {
    fmi2Real v[N_VR];
    fmi2Real integral;
    fmi2CallbackFunctions cb;
    fmi2String name;
} Instance;

static void defaults(Instance *x) {
    memset(x->v, 0, sizeof x->v);
    x->v[VR_KP] = 1.0;
    x->v[VR_LIMIT] = 1.0;
    x->v[VR_LOWER] = -1.0;
    x->v[VR_FAIL_AT] = -1.0;
    x->integral = 0.0;
}

const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
const char *fmi2GetVersion(void) { return fmi2Version; }

fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean on, size_t n,
                               const fmi2String categories[]) {
    (void)c; (void)on; (void)n; (void)categories;
    return fmi2OK;
}

fmi2Component fmi2Instantiate(fmi2String name, fmi2Type type, fmi2String guid,
                              fmi2String resources, const fmi2CallbackFunctions *cb,
                              fmi2Boolean visible, fmi2Boolean logging) {
    (void)guid; (void)resources; (void)visible; (void)logging;
    if (type != fmi2CoSimulation) return NULL;
    Instance *x = calloc(1, sizeof *x);
    if (!x) return NULL;
    x->cb = *cb;
    x->name = name;
    defaults(x);
    return x;
}

void fmi2FreeInstance(fmi2Component c) { free(c); }

fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean tol_defined, fmi2Real tol,
                               fmi2Real start, fmi2Boolean stop_defined, fmi2Real stop) {
    (void)c; (void)tol_defined; (void)tol; (void)start; (void)stop_defined; (void)stop;
    return fmi2OK;
}

fmi2Status fmi2EnterInitializationMode(fmi2Component c) { (void)c; return fmi2OK; }
fmi2Status fmi2ExitInitializationMode(fmi2Component c) { (void)c; return fmi2OK; }
fmi2Status fmi2Terminate(fmi2Component c) { (void)c; return fmi2OK; }

fmi2Status fmi2Reset(fmi2Component c) {
    defaults((Instance *)c);
    return fmi2OK;
}

fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                       fmi2Real value[]) {
    Instance *x = c;
    for (size_t i = 0; i < n; i++) {
        if (vr[i] >= N_VR) return fmi2Error;
        value[i] = x->v[vr[i]];
    }
    return fmi2OK;
}

fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                       const fmi2Real value[]) {
    Instance *x = c;
    for (size_t i = 0; i < n; i++) {
        if (vr[i] >= N_VR || vr[i] == VR_TORQUE) return fmi2Error;
        x->v[vr[i]] = value[i];
    }
    return fmi2OK;
}

fmi2Status fmi2DoStep(fmi2Component c, fmi2Real t, fmi2Real h, fmi2Boolean no_set_prior) {
    (void)no_set_prior;
    Instance *x = c;
    if (x->v[VR_FAIL_AT] >= 0.0 && t >= x->v[VR_FAIL_AT]) return fmi2Error;
    fmi2Real e = x->v[VR_REF] - x->v[VR_W];
    fmi2Real u = x->v[VR_KP] * e + x->integral;
    fmi2Real limit = x->v[VR_LIMIT], lower = x->v[VR_LOWER];
    if (!((u >= limit && e > 0.0) || (u <= lower && e < 0.0)))
        x->integral += x->v[VR_KI] * h * e;
    u = lower > u ? lower : u;        /* max(u, lower), then min(., limit), as Python's */
    x->v[VR_TORQUE] = limit < u ? limit : u;
    return fmi2OK;
}

/* What the unit does not offer: integers, booleans, strings, states, derivatives. */
#define UNSUPPORTED(sig) sig { return fmi2Error; }
UNSUPPORTED(fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[],
                                      size_t n, fmi2Integer v[]))
UNSUPPORTED(fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[],
                                      size_t n, fmi2Boolean v[]))
UNSUPPORTED(fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[],
                                     size_t n, fmi2String v[]))
UNSUPPORTED(fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[],
                                      size_t n, const fmi2Integer v[]))
UNSUPPORTED(fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[],
                                      size_t n, const fmi2Boolean v[]))
UNSUPPORTED(fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[],
                                     size_t n, const fmi2String v[]))
UNSUPPORTED(fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *s))
UNSUPPORTED(fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate s))
UNSUPPORTED(fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *s))
UNSUPPORTED(fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate s, size_t *n))
UNSUPPORTED(fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate s, fmi2Byte b[],
                                             size_t n))
UNSUPPORTED(fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte b[], size_t n,
                                               fmi2FMUstate *s))
UNSUPPORTED(fmi2Status fmi2GetDirectionalDerivative(
    fmi2Component c, const fmi2ValueReference u[], size_t nu, const fmi2ValueReference z[],
    size_t nz, const fmi2Real dv[], fmi2Real dz[]))
UNSUPPORTED(fmi2Status fmi2SetRealInputDerivatives(fmi2Component c,
                                                   const fmi2ValueReference vr[], size_t n,
                                                   const fmi2Integer order[],
                                                   const fmi2Real v[]))
UNSUPPORTED(fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c,
                                                    const fmi2ValueReference vr[], size_t n,
                                                    const fmi2Integer order[], fmi2Real v[]))
UNSUPPORTED(fmi2Status fmi2CancelStep(fmi2Component c))
UNSUPPORTED(fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind k, fmi2Status *v))
UNSUPPORTED(fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind k,
                                         fmi2Real *v))
UNSUPPORTED(fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind k,
                                            fmi2Integer *v))
UNSUPPORTED(fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind k,
                                            fmi2Boolean *v))
UNSUPPORTED(fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind k,
                                           fmi2String *v))
