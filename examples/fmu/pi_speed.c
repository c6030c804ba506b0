/* A PI speed controller with clamping anti-windup as an FMI 2.0 co-simulation unit.
 *
 *   e = w* - w,   u = kp e + I,   T* = min(max(u, lower), limit)
 *   I <- I + (ki h) e   unless u is beyond a limit and e would drive it further
 *
 * (h: the communication step, the rig's control tick). The same law as the rig's `pi` speed
 * controller (ev_controllers.speed.SpeedPi), written independently in C against the standard
 * FMI 2.0 headers, so a test can compare the two. `fail_at_s` >= 0 makes fmi2DoStep fail from
 * that time on (a test of how the rig reports a failing unit). */
enum { VR_REF, VR_W, VR_TORQUE, VR_KP, VR_KI, VR_LIMIT, VR_LOWER, VR_FAIL_AT, N_VR };
#define N_STATE 1           /* the integral I (N m) */

#include "fmi2Functions.h"

static void unit_defaults(fmi2Real v[], fmi2Real s[]) {
    for (int i = 0; i < N_VR; i++) v[i] = 0.0;
    v[VR_KP] = 1.0;
    v[VR_LIMIT] = 1.0;
    v[VR_LOWER] = -1.0;
    v[VR_FAIL_AT] = -1.0;
    s[0] = 0.0;
}

static int unit_is_output(fmi2ValueReference vr) { return vr == VR_TORQUE; }

static fmi2Status unit_step(fmi2Real v[], fmi2Real s[], fmi2Real t, fmi2Real h) {
    if (v[VR_FAIL_AT] >= 0.0 && t >= v[VR_FAIL_AT]) return fmi2Error;
    fmi2Real e = v[VR_REF] - v[VR_W];
    fmi2Real u = v[VR_KP] * e + s[0];
    fmi2Real limit = v[VR_LIMIT], lower = v[VR_LOWER];
    if (!((u >= limit && e > 0.0) || (u <= lower && e < 0.0)))
        s[0] += v[VR_KI] * h * e;
    u = lower > u ? lower : u;        /* max(u, lower), then min(., limit), as Python's */
    v[VR_TORQUE] = limit < u ? limit : u;
    return fmi2OK;
}

#include "fmi2_unit.h"
